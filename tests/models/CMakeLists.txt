longhaul_add_test(test_models
  SOURCES test_jacobian_check.cc test_truck.cc test_driver.cc test_closed_loop.cc test_integrators.cc test_powertrain.cc
          test_slope_trig.cc
  LIBS longhaul_models)
