# The pytest suite of the Python module (python/), one ctest per file so that ctest -j spreads
# them. Each runs /usr/bin/python3 -m pytest with PYTHONPATH at the build tree's package, and
# knows the CLI (LONGHAUL_CLI) and the sources (LONGHAUL_SOURCE_DIR). pytest exits 5 when it
# collects no test: that fails the ctest, as it should.
set(LONGHAUL_PYTEST_FILES
  test_formats.py
  test_problems.py
  test_estimation.py
  test_study.py
  test_prediction.py
  test_example.py
)
foreach(file ${LONGHAUL_PYTEST_FILES})
  get_filename_component(name ${file} NAME_WE)
  add_test(NAME python.${name}
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
            ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  set_tests_properties(python.${name} PROPERTIES
    TIMEOUT 900
    LABELS python
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;LONGHAUL_CLI=$<TARGET_FILE:longhaul>;LONGHAUL_SOURCE_DIR=${PROJECT_SOURCE_DIR};LONGHAUL_VECTO_DIR=${PROJECT_SOURCE_DIR}/../shared/data/vecto;PYTHONDONTWRITEBYTECODE=1")
endforeach()
