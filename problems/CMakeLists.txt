# What is solved, without solving it: formats, validation, constructed data, the reference plant,
# problem definitions. May include models.
add_library(longhaul_problems
  atomic_file.cc
  constructed.cc
  default_road.cc
  driver_data.cc
  driver_mhe_window.cc
  errors.cc
  measurement_log.cc
  plant.cc
  powertrain_file.cc
  mhe_window.cc
  road.cc
  truck_file.cc
  json_text.cc
  truck_parameters.cc
  vecto_trace.cc
)
target_link_libraries(longhaul_problems PUBLIC longhaul_models nlohmann_json::nlohmann_json)
# ceres/jet.h for the automatic differentiation of the models.
target_link_libraries(longhaul_problems PRIVATE Ceres::ceres)
target_compile_options(longhaul_problems PRIVATE ${LONGHAUL_WARNINGS})
