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
longhaul_add_cli_test(test_uncertainty_cli longhaul_prediction)
