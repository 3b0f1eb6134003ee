longhaul_add_test(test_prediction
  SOURCES ../support/allocation_counter.cc test_road_plan.cc test_thesis_integrator.cc
          test_fast_integrator.cc
  LIBS longhaul_prediction)
longhaul_add_test(test_drive_comparison
  SOURCES test_drive_comparison.cc
  LIBS longhaul_prediction)
longhaul_add_test(test_uncertainty
  SOURCES ../support/allocation_counter.cc test_uncertainty.cc
  LIBS longhaul_prediction)
longhaul_add_test(test_driver3
  SOURCES ../support/allocation_counter.cc test_driver3.cc
  LIBS longhaul_prediction)
longhaul_add_test(test_monte_carlo3
  SOURCES ../support/allocation_counter.cc test_monte_carlo3.cc
  LIBS longhaul_prediction)
