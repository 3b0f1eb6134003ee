# The `longhaul` Python module (pybind11): bindings only, no numerics (architecture.md). Built
# into ${CMAKE_BINARY_DIR}/python/longhaul (the native part _longhaul and the package's
# __init__.py), so that PYTHONPATH=${CMAKE_BINARY_DIR}/python imports it from the build tree;
# the tests (tests/python) run with that PYTHONPATH.
# The libraries are linked into the module, a shared object: position-independent code (the
# executables that link them do not mind).
set_target_properties(longhaul_formats longhaul_problems longhaul_estimation longhaul_prediction
  PROPERTIES POSITION_INDEPENDENT_CODE ON)
pybind11_add_module(_longhaul MODULE NO_EXTRAS
  module.cc
  common.cc
  formats_py.cc
  problems_py.cc
  estimation_py.cc
  prediction_py.cc
)
target_include_directories(_longhaul PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(_longhaul PRIVATE longhaul_prediction longhaul_estimation longhaul_problems
  longhaul_formats)
target_compile_options(_longhaul PRIVATE ${LONGHAUL_WARNINGS})
set(LONGHAUL_PYTHON_PACKAGE ${CMAKE_BINARY_DIR}/python/longhaul)
set_target_properties(_longhaul PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${LONGHAUL_PYTHON_PACKAGE})
# The pure-Python part, copied beside the native module at every build where it changed.
add_custom_command(
  OUTPUT ${LONGHAUL_PYTHON_PACKAGE}/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/longhaul/__init__.py
          ${LONGHAUL_PYTHON_PACKAGE}/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/longhaul/__init__.py)
add_custom_target(longhaul_python_package ALL DEPENDS ${LONGHAUL_PYTHON_PACKAGE}/__init__.py)
add_dependencies(_longhaul longhaul_python_package)
