# Road plan, model integrators, uncertainty (issues 6 and 8). May include models and problems.
# Nothing is compiled here yet.
add_library(longhaul_prediction INTERFACE)
target_link_libraries(longhaul_prediction INTERFACE longhaul_problems)
