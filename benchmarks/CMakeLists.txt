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
