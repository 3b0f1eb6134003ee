# How it is solved: SQP/RTI and its KKT solvers, the Ceres and Ipopt back ends (issues 3 and 4).
# May include models and problems. Nothing is compiled here yet.
add_library(longhaul_estimation INTERFACE)
target_link_libraries(longhaul_estimation INTERFACE longhaul_problems)
