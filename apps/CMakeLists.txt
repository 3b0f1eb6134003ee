# The `longhaul` command line: parse, call the library, write files; no numerics.
add_executable(longhaul
  main.cc
  construct_command.cc
  demo_command.cc
  demo_mhe.cc
  mhe_command.cc
  plot.cc
  simulate_command.cc
)
target_link_libraries(longhaul PRIVATE longhaul_prediction longhaul_estimation longhaul_problems)
if(TARGET CLI11::CLI11)
  target_link_libraries(longhaul PRIVATE CLI11::CLI11)
else()
  target_include_directories(longhaul PRIVATE ${CLI11_INCLUDE_DIR})
endif()
target_compile_options(longhaul PRIVATE ${LONGHAUL_WARNINGS})
