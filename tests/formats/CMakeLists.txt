longhaul_add_test(test_formats
  SOURCES test_measurement_log.cc test_road.cc test_truck_file.cc
  LIBS longhaul_formats)
longhaul_add_test(test_powertrain_file
  SOURCES test_powertrain_file.cc
  LIBS longhaul_formats)
