# The `longhaul` command line: parse, call the library, write files; no numerics.
add_executable(longhaul
  main.cc
  construct_command.cc
  demo_command.cc
  demo_mhe.cc
  demo_driver.cc
  demo_driver_mhe.cc
  fit_driver_command.cc
  demo_plant.cc
  demo_prediction.cc
  demo_solvers.cc
  demo_uncertainty.cc
  driver_mhe_command.cc
  mhe_command.cc
  option_checks.cc
  outputs.cc
  plot.cc
  predict_command.cc
  prediction_options.cc
  simulate_command.cc
  size_limits.cc
  uncertainty_command.cc
  evaluate_command.cc
  study_command.cc
  demo_drive_evaluation.cc
)
target_link_libraries(longhaul PRIVATE longhaul_prediction longhaul_estimation longhaul_problems)
if(TARGET CLI11::CLI11)
  target_link_libraries(longhaul PRIVATE CLI11::CLI11)
else()
  target_include_directories(longhaul PRIVATE ${CLI11_INCLUDE_DIR})
endif()
target_compile_options(longhaul PRIVATE ${LONGHAUL_WARNINGS})
# The demo's plant section reads the project's truck sets and VECTO's reference outputs.
target_compile_definitions(longhaul PRIVATE
  LONGHAUL_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  LONGHAUL_VECTO_DIR="${PROJECT_SOURCE_DIR}/../shared/data/vecto")

# The study under MPI: built in when OpenMPI (libopenmpi-dev) is found, threads only otherwise.
# Only study_mpi.cc sees MPI (its own library), so the other sources keep their flags.
add_library(longhaul_study_mpi STATIC study_mpi.cc)
target_link_libraries(longhaul_study_mpi PRIVATE longhaul_estimation)
target_compile_options(longhaul_study_mpi PRIVATE ${LONGHAUL_WARNINGS})
target_include_directories(longhaul_study_mpi PRIVATE ${PROJECT_SOURCE_DIR})
find_package(MPI QUIET COMPONENTS CXX)
if(MPI_CXX_FOUND)
  message(STATUS "longhaul study: MPI found, built with MPI")
  target_link_libraries(longhaul_study_mpi PRIVATE MPI::MPI_CXX)
  target_compile_definitions(longhaul_study_mpi PRIVATE LONGHAUL_WITH_MPI)
  set(LONGHAUL_WITH_MPI ON CACHE INTERNAL "longhaul is built with MPI")
  find_program(LONGHAUL_MPIEXEC NAMES mpirun mpiexec)
else()
  message(STATUS "longhaul study: MPI not found, threads only")
  set(LONGHAUL_WITH_MPI OFF CACHE INTERNAL "longhaul is built with MPI")
endif()
target_link_libraries(longhaul PRIVATE longhaul_study_mpi)
