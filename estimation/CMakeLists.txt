# How it is solved: SQP/RTI and its KKT solvers (dense, sparse, Riccati), covariance, arrival
# cost, the moving-horizon runner. May include models and problems.
add_library(longhaul_estimation
  arrival.cc
  batch_estimator.cc
  ceres/ceres_window_solver.cc
  ceres/window_residuals.cc
  driver_fit.cc
  driver_riccati.cc
  driver_mhe.cc
  information_check.cc
  innovation_check.cc
  ipopt/ipopt_window_solver.cc
  ipopt/window_nlp.cc
  kalman_filters.cc
  kkt.cc
  kkt_dense.cc
  kkt_layout.cc
  kkt_riccati.cc
  kkt_sparse.cc
  mhe_runner.cc
  rls.cc
  solver_summary.cc
  stage_riccati.cc
  study.cc
  sqp.cc
  window_solver.cc
)
find_library(UMFPACK_LIBRARY umfpack)
longhaul_require(UMFPACK_LIBRARY libsuitesparse-dev "SuiteSparse UMFPACK")
target_include_directories(longhaul_estimation PRIVATE ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(longhaul_estimation
  PUBLIC longhaul_problems
  PRIVATE Ceres::ceres PkgConfig::IPOPT ${UMFPACK_LIBRARY})
target_compile_options(longhaul_estimation PRIVATE ${LONGHAUL_WARNINGS})
