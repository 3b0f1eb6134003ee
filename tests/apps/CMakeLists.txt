longhaul_add_test(test_cli
  SOURCES test_cli.cc
  LIBS longhaul_problems)
target_compile_definitions(test_cli PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
add_dependencies(test_cli longhaul)

longhaul_add_test(test_mhe_cli
  SOURCES test_mhe_cli.cc
  LIBS longhaul_problems)
target_compile_definitions(test_mhe_cli PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
add_dependencies(test_mhe_cli longhaul)

longhaul_add_test(test_simulate_cli
  SOURCES test_simulate_cli.cc
  LIBS longhaul_problems)
target_compile_definitions(test_simulate_cli PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
add_dependencies(test_simulate_cli longhaul)

longhaul_add_test(test_fit_driver_cli
  SOURCES test_fit_driver_cli.cc
  LIBS longhaul_problems)
target_compile_definitions(test_fit_driver_cli PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
add_dependencies(test_fit_driver_cli longhaul)

longhaul_add_test(test_predict_cli
  SOURCES test_predict_cli.cc
  LIBS longhaul_prediction)
target_compile_definitions(test_predict_cli PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
add_dependencies(test_predict_cli longhaul)

longhaul_add_test(test_compare_cli
  SOURCES test_compare_cli.cc
  LIBS longhaul_problems)
target_compile_definitions(test_compare_cli PRIVATE LONGHAUL_CLI="$<TARGET_FILE:longhaul>")
add_dependencies(test_compare_cli longhaul)
