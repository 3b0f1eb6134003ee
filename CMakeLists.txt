cmake_minimum_required(VERSION 3.22)
project(longhaul VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the benchmarks and the tests on long logs need optimized code.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LONGHAUL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LONGHAUL_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(LONGHAUL_FUZZ "Build the libFuzzer targets under fuzz/ (clang; `make fuzz`)" OFF)
option(LONGHAUL_PYTHON
  "Build the longhaul Python module (python/, pybind11) and its tests when Python 3 and pybind11 are found (off in the sanitizer and fuzz builds: an extension under ASan needs libasan preloaded into python)"
  ON)

# A missing dependency stops the configure step with the Debian package that provides it.
# scripts/install-deps installs all of them.
macro(longhaul_require found debian_package what)
  if(NOT ${found})
    message(FATAL_ERROR
      "longhaul: ${what} not found. Install the Debian package '${debian_package}' "
      "(scripts/install-deps installs every dependency).")
  endif()
endmacro()

find_package(Eigen3 3.4 QUIET NO_MODULE)
longhaul_require(Eigen3_FOUND libeigen3-dev "Eigen 3.4")
find_package(Ceres QUIET)
longhaul_require(Ceres_FOUND libceres-dev "Ceres Solver")
find_package(nlohmann_json 3 QUIET)
longhaul_require(nlohmann_json_FOUND nlohmann-json3-dev "nlohmann-json")
find_package(CLI11 QUIET CONFIG)
if(NOT CLI11_FOUND)
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp)
  longhaul_require(CLI11_INCLUDE_DIR libcli11-dev "CLI11")
endif()
find_package(PkgConfig QUIET)
longhaul_require(PkgConfig_FOUND pkg-config "pkg-config")
pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
longhaul_require(IPOPT_FOUND coinor-libipopt-dev "Ipopt (pkg-config module 'ipopt')")
find_path(SUITESPARSE_INCLUDE_DIR suitesparse/cholmod.h)
find_library(CHOLMOD_LIBRARY cholmod)
longhaul_require(SUITESPARSE_INCLUDE_DIR libsuitesparse-dev "SuiteSparse headers")
longhaul_require(CHOLMOD_LIBRARY libsuitesparse-dev "SuiteSparse CHOLMOD")

find_program(GNUPLOT_EXECUTABLE gnuplot)
if(NOT GNUPLOT_EXECUTABLE)
  message(WARNING "longhaul: gnuplot not found (Debian package 'gnuplot-nox'); the demo cannot draw figures.")
endif()

# -Wno-restrict: GCC 12 reports false positives on std::string concatenation (GCC bug 105329).
set(LONGHAUL_WARNINGS -Wall -Wextra -Wpedantic -Wno-restrict)

# Optional instruction set of the whole build (issue 14), e.g. -DLONGHAUL_MARCH=x86-64-v3 (AVX2 +
# FMA) or native. Empty (the default): the compiler's baseline, x86-64 with SSE2.
set(LONGHAUL_MARCH "" CACHE STRING "Value of -march for every target (empty: compiler default)")
if(LONGHAUL_MARCH)
  add_compile_options(-march=${LONGHAUL_MARCH})
endif()

# The Python module: Debian's /usr/bin/python3, whose packages python3-pybind11, python3-numpy,
# python3-pandas, python3-pytest and python3-matplotlib scripts/install-deps installs (a python3
# found first on the PATH, e.g. a pyenv shim, lacks them). -DPython3_EXECUTABLE=... picks another.
set(LONGHAUL_WITH_PYTHON OFF)
if(LONGHAUL_PYTHON AND "${CMAKE_CXX_FLAGS}" MATCHES "-fsanitize")
  message(STATUS "longhaul: the Python module is not built under -fsanitize (it would need libasan preloaded into python)")
elseif(LONGHAUL_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python of the longhaul module")
  endif()
  find_package(Python3 QUIET COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    message(STATUS "longhaul: the Python module is built for ${Python3_EXECUTABLE} (pybind11 ${pybind11_VERSION})")
    set(LONGHAUL_WITH_PYTHON ON)
  else()
    message(WARNING "longhaul: Python 3 with its headers (python3-dev) or pybind11 (pybind11-dev, python3-pybind11) not found: the Python module is not built (scripts/install-deps installs them)")
  endif()
endif()

add_subdirectory(models)
add_subdirectory(formats)
add_subdirectory(problems)
add_subdirectory(estimation)
add_subdirectory(prediction)
add_subdirectory(apps)
if(LONGHAUL_WITH_PYTHON)
  add_subdirectory(python)
endif()

if(LONGHAUL_BUILD_TESTS)
  find_package(GTest QUIET)
  longhaul_require(GTest_FOUND libgtest-dev "GoogleTest")
  enable_testing()
  add_subdirectory(tests)
endif()

if(LONGHAUL_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  longhaul_require(benchmark_FOUND libbenchmark-dev "Google Benchmark")
  add_subdirectory(benchmarks)
endif()

# Fuzz targets: libFuzzer executables with LONGHAUL_FUZZ, corpus replays among the tests otherwise.
add_subdirectory(fuzz)
