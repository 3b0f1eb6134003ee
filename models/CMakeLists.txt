# The physics, header-only, templated on the scalar type. Depends on nothing of the project.
add_library(longhaul_models INTERFACE)
target_include_directories(longhaul_models INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(longhaul_models INTERFACE Eigen3::Eigen)
target_compile_features(longhaul_models INTERFACE cxx_std_20)
