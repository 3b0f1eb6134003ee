# Road plan, model integrators, uncertainty (issues 6 and 8). May include models, formats and
# problems.
add_library(longhaul_prediction
  drive_comparison.cc
  fast_integrator.cc
  first_order.cc
  monte_carlo.cc
  monte_carlo3.cc
  prediction.cc
  road_plan.cc
  thesis_integrator.cc
  driver3_integrator.cc
  drive_evaluation.cc
  uncertainty.cc
)
target_link_libraries(longhaul_prediction PUBLIC longhaul_problems)
# ceres/jet.h for the first-order propagation's autodiff of the models.
target_link_libraries(longhaul_prediction PRIVATE Ceres::ceres)
target_compile_options(longhaul_prediction PRIVATE ${LONGHAUL_WARNINGS})
# The Monte Carlo's result must not depend on the instruction set its clone was built for: no
# fused multiply-add contraction (the clones would round differently).
# -fno-math-errno lets the square root of the normal draws vectorize (its argument is never
# negative), and changes no value.
set_source_files_properties(monte_carlo.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno")
set_source_files_properties(monte_carlo3.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# The same for the fast integrator's dense output (its AVX-512 clone contracted to FMA before).
set_source_files_properties(fast_integrator.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
