# What is solved, without solving it: constructed data, the reference plant, the MHE window and
# driver-fit definitions. May include models and formats.
add_library(longhaul_problems
  constructed.cc
  default_road.cc
  driver_data.cc
  driver_mhe_window.cc
  plant.cc
  mhe_window.cc
  model_sampling.cc
  truck_parameters.cc
  vecto_comparison.cc
)
target_link_libraries(longhaul_problems PUBLIC longhaul_models longhaul_formats)
# ceres/jet.h for the automatic differentiation of the models.
target_link_libraries(longhaul_problems PRIVATE Ceres::ceres)
target_compile_options(longhaul_problems PRIVATE ${LONGHAUL_WARNINGS})
