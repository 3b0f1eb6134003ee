# Tests that run the `longhaul` binary: each knows its path as LONGHAUL_CLI and is built after it.
function(longhaul_add_cli_test name library)
  longhaul_add_test(${name} SOURCES ${name}.cc LIBS ${library})
  target_compile_definitions(${name} PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
  add_dependencies(${name} longhaul)
endfunction()

longhaul_add_cli_test(test_cli longhaul_problems)
longhaul_add_cli_test(test_mhe_cli longhaul_problems)
longhaul_add_cli_test(test_simulate_cli longhaul_problems)
longhaul_add_cli_test(test_fit_driver_cli longhaul_problems)
longhaul_add_cli_test(test_predict_cli longhaul_prediction)
longhaul_add_cli_test(test_compare_cli longhaul_problems)
longhaul_add_cli_test(test_driver_mhe_cli longhaul_problems)
longhaul_add_cli_test(test_uncertainty_cli longhaul_prediction)
longhaul_add_cli_test(test_evaluate_cli longhaul_prediction)
longhaul_add_cli_test(test_estimate_cli longhaul_problems)
longhaul_add_cli_test(test_mass_cli longhaul_problems)
longhaul_add_cli_test(test_study_cli longhaul_problems)
if(LONGHAUL_WITH_MPI AND LONGHAUL_MPIEXEC)
  target_compile_definitions(test_study_cli PRIVATE LONGHAUL_MPIEXEC="${LONGHAUL_MPIEXEC}")
endif()
longhaul_add_cli_test(test_size_limits_cli longhaul_problems)

# Issue 25: the gnuplot escaping of apps/plot.cc, tested on its own (and run by gnuplot).
longhaul_add_test(test_plot SOURCES test_plot.cc ${PROJECT_SOURCE_DIR}/apps/plot.cc
  LIBS longhaul_formats)
# Issue 25: the README's promises under abuse (outputs, sizes, wrong answers, bad usage).
longhaul_add_cli_test(test_abuse_cli longhaul_formats)
