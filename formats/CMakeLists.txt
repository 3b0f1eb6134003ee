# Every file format: the readers, which validate and name the file, line and column of what they
# refuse, and the writers (measurement logs, roads in three formats, truck and powertrain JSON,
# driver files, VECTO traces and sums), atomic writes and the located errors. May include models.
add_library(longhaul_formats
  atomic_file.cc
  driver_file.cc
  errors.cc
  json_text.cc
  measurement_log.cc
  powertrain_file.cc
  road.cc
  truck_file.cc
  vecto_trace.cc
)
target_link_libraries(longhaul_formats PUBLIC longhaul_models nlohmann_json::nlohmann_json)
target_compile_options(longhaul_formats PRIVATE ${LONGHAUL_WARNINGS})
