# Road plan, model integrators, uncertainty (issues 6 and 8). May include models and problems.
add_library(longhaul_prediction
  drive_comparison.cc
  fast_integrator.cc
  prediction.cc
  road_plan.cc
  thesis_integrator.cc
)
target_link_libraries(longhaul_prediction PUBLIC longhaul_problems)
target_compile_options(longhaul_prediction PRIVATE ${LONGHAUL_WARNINGS})
