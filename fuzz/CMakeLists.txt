# Fuzz targets (fuzz/README.md, docs/testing.md). One source per reader; each is built
#  - with LONGHAUL_FUZZ=ON (clang, `make fuzz`): against libFuzzer, as fuzz_<name>;
#  - otherwise, with the tests: against fuzz/replay_main.cc, as replay_<name>, registered as the
#    ctest test fuzz_replay.<name> that replays the checked-in corpus fuzz/corpus/<name>/.
set(LONGHAUL_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(longhaul_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;DEFINITIONS" ${ARGN})
  if(LONGHAUL_FUZZ)
    set(target fuzz_${name})
    add_executable(${target} ${ARG_SOURCES})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    add_dependencies(longhaul_fuzzers ${target})
  elseif(LONGHAUL_BUILD_TESTS)
    set(target replay_${name})
    add_executable(${target} ${ARG_SOURCES} replay_main.cc)
    add_test(NAME fuzz_replay.${name} COMMAND ${target} ${LONGHAUL_FUZZ_CORPUS}/${name})
    set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 120 LABELS fuzz-replay)
  else()
    return()
  endif()
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS})
  target_compile_definitions(${target} PRIVATE ${ARG_DEFINITIONS})
  target_compile_options(${target} PRIVATE ${LONGHAUL_WARNINGS})
endfunction()

if(LONGHAUL_FUZZ)
  add_custom_target(longhaul_fuzzers)
endif()

longhaul_add_fuzz_target(measurement_log SOURCES fuzz_measurement_log.cc LIBS longhaul_formats)
longhaul_add_fuzz_target(road_csv SOURCES fuzz_road.cc LIBS longhaul_formats
  DEFINITIONS "LONGHAUL_FUZZ_ROAD_PREFIX=\"s,vlim,alt,stop\\n\"")
longhaul_add_fuzz_target(road_matrix SOURCES fuzz_road.cc LIBS longhaul_formats
  DEFINITIONS "LONGHAUL_FUZZ_ROAD_PREFIX=\"Road_Matrix = [\\n\"")
longhaul_add_fuzz_target(road_vdri SOURCES fuzz_road.cc LIBS longhaul_formats
  DEFINITIONS "LONGHAUL_FUZZ_ROAD_PREFIX=\"<s>,<v>,<grad>,<stop>\\n\"")
longhaul_add_fuzz_target(road_plan SOURCES fuzz_road_plan.cc LIBS longhaul_prediction)
longhaul_add_fuzz_target(truck SOURCES fuzz_truck.cc LIBS longhaul_formats)
longhaul_add_fuzz_target(powertrain SOURCES fuzz_truck.cc LIBS longhaul_formats
  DEFINITIONS LONGHAUL_FUZZ_POWERTRAIN)
longhaul_add_fuzz_target(vecto_trace SOURCES fuzz_vecto_trace.cc LIBS longhaul_formats)
longhaul_add_fuzz_target(driver_file SOURCES fuzz_driver_file.cc LIBS longhaul_formats)
longhaul_add_fuzz_target(study_spec SOURCES fuzz_study_spec.cc LIBS longhaul_estimation)
