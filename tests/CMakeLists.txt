include(GoogleTest)

# Shared test helpers (the Jacobian checker, paths to shared data).
add_library(longhaul_test_support INTERFACE)
target_include_directories(longhaul_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(longhaul_test_support INTERFACE Ceres::ceres GTest::gtest)
target_compile_definitions(longhaul_test_support INTERFACE
  LONGHAUL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  LONGHAUL_VECTO_DIR="${PROJECT_SOURCE_DIR}/../shared/data/vecto")

function(longhaul_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} longhaul_test_support GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${LONGHAUL_WARNINGS})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(models)
add_subdirectory(formats)
add_subdirectory(problems)
add_subdirectory(estimation)
add_subdirectory(prediction)
add_subdirectory(apps)
add_subdirectory(hardening)
if(LONGHAUL_WITH_PYTHON)
  add_subdirectory(python)
endif()
