# Google Benchmark executables; each compares against a baseline in the same binary.
add_executable(bench_models bench_models.cc)
target_link_libraries(bench_models PRIVATE longhaul_problems benchmark::benchmark)

add_executable(bench_mhe bench_mhe.cc)
target_link_libraries(bench_mhe PRIVATE longhaul_estimation benchmark::benchmark)

add_executable(bench_window_solvers bench_window_solvers.cc)
target_link_libraries(bench_window_solvers PRIVATE longhaul_estimation benchmark::benchmark)

add_executable(bench_prediction bench_prediction.cc)
target_link_libraries(bench_prediction PRIVATE longhaul_prediction benchmark::benchmark)

add_executable(bench_driver_mhe bench_driver_mhe.cc)
target_link_libraries(bench_driver_mhe PRIVATE longhaul_estimation benchmark::benchmark)

add_executable(bench_uncertainty bench_uncertainty.cc)
target_link_libraries(bench_uncertainty PRIVATE longhaul_prediction benchmark::benchmark)

add_executable(bench_estimators bench_estimators.cc)
target_link_libraries(bench_estimators PRIVATE longhaul_estimation benchmark::benchmark)

# Every table names its machine (benchmarks/machine_context.cc: CPU model, SIMD, the dispatched
# clones).
foreach(bench bench_models bench_mhe bench_window_solvers bench_prediction bench_driver_mhe
        bench_uncertainty bench_estimators)
  target_sources(${bench} PRIVATE machine_context.cc)
endforeach()
# longhaul beside HPIPM (issue 14): built only when asked for (-DLONGHAUL_PEER_HPIPM=ON) or when
# HPIPM_ROOT (a cache or environment variable: the install prefix of BLASFEO and HPIPM, see
# ../shared/peers/SOURCES.md) is given. The project's build and tests never need it.
option(LONGHAUL_PEER_HPIPM "Build bench_hpipm against an installed HPIPM and BLASFEO" OFF)
set(HPIPM_ROOT "$ENV{HPIPM_ROOT}" CACHE PATH "Install prefix of HPIPM and BLASFEO")
if(LONGHAUL_PEER_HPIPM OR HPIPM_ROOT)
  find_path(HPIPM_INCLUDE_DIR hpipm_d_ocp_qp.h HINTS ${HPIPM_ROOT}/include)
  find_path(BLASFEO_INCLUDE_DIR blasfeo_common.h HINTS ${HPIPM_ROOT}/include)
  find_library(HPIPM_LIBRARY hpipm HINTS ${HPIPM_ROOT}/lib)
  find_library(BLASFEO_LIBRARY blasfeo HINTS ${HPIPM_ROOT}/lib)
  if(HPIPM_INCLUDE_DIR AND BLASFEO_INCLUDE_DIR AND HPIPM_LIBRARY AND BLASFEO_LIBRARY)
    add_executable(bench_hpipm bench_hpipm.cc)
    target_include_directories(bench_hpipm PRIVATE ${HPIPM_INCLUDE_DIR} ${BLASFEO_INCLUDE_DIR})
    target_link_libraries(bench_hpipm PRIVATE longhaul_estimation benchmark::benchmark
                          ${HPIPM_LIBRARY} ${BLASFEO_LIBRARY} m)
    target_sources(bench_hpipm PRIVATE machine_context.cc)
  elseif(LONGHAUL_PEER_HPIPM)
    message(FATAL_ERROR "longhaul: LONGHAUL_PEER_HPIPM=ON but HPIPM/BLASFEO not found under "
                        "HPIPM_ROOT='${HPIPM_ROOT}' (build them as ../shared/peers/SOURCES.md says)")
  else()
    message(STATUS "longhaul: HPIPM not found under HPIPM_ROOT='${HPIPM_ROOT}'; no bench_hpipm")
  endif()
endif()
