# What is solved, without solving it: formats, validation, constructed data, the reference plant,
# problem definitions. May include models.
add_library(longhaul_problems
  atomic_file.cc
  constructed.cc
  errors.cc
  measurement_log.cc
  road.cc
  truck_file.cc
)
target_link_libraries(longhaul_problems PUBLIC longhaul_models nlohmann_json::nlohmann_json)
target_compile_options(longhaul_problems PRIVATE ${LONGHAUL_WARNINGS})
