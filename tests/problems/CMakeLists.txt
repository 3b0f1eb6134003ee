longhaul_add_test(test_constructed
  SOURCES test_constructed.cc
  LIBS longhaul_problems)
longhaul_add_test(test_default_road
  SOURCES test_default_road.cc
  LIBS longhaul_problems)
longhaul_add_test(test_plant
  SOURCES test_plant.cc test_plant_vecto.cc
  LIBS longhaul_problems)
