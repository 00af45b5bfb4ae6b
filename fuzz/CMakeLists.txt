# The fuzz targets (docs/fuzzing.md). synthreg_fuzz_targets holds one entry function per parser;
# tests/test_fuzz_regressions.cpp links it in every build, and with SYNTHREG_BUILD_FUZZERS (clang)
# each target also becomes a libFuzzer program fuzz_<name> (scripts/fuzz builds and runs them).
# Of the generator and evaluator only the two parsers are compiled in (the rig and the result
# readers), not their whole libraries: the fuzz build then needs synthreg_core alone, which keeps
# the clang + sanitizer build in CI short.
add_library(synthreg_fuzz_targets STATIC targets.cpp
  ${PROJECT_SOURCE_DIR}/generator/rig.cpp ${PROJECT_SOURCE_DIR}/evaluator/results_readers.cpp)
target_include_directories(synthreg_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${PROJECT_SOURCE_DIR}/generator/include ${PROJECT_SOURCE_DIR}/evaluator/include)
target_link_libraries(synthreg_fuzz_targets PUBLIC synthreg_core)
synthreg_warnings(synthreg_fuzz_targets)

if(SYNTHREG_BUILD_FUZZERS)
  set(SYNTHREG_FUZZ_TARGETS dataset_json pose_tum pose_log trajectory estimates_csv pairwise_log fontana_results
                            problems_csv pairs_csv ply scan_ply rig_file scene_gltf scene_obj scene_ply)
  foreach(target ${SYNTHREG_FUZZ_TARGETS})
    add_executable(fuzz_${target} fuzz_main.cpp)
    target_compile_definitions(fuzz_${target} PRIVATE SYNTHREG_FUZZ_ENTRY=fuzz_${target})
    target_link_libraries(fuzz_${target} PRIVATE synthreg_fuzz_targets)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    synthreg_warnings(fuzz_${target})
  endforeach()
  add_custom_target(synthreg_fuzzers)
  list(TRANSFORM SYNTHREG_FUZZ_TARGETS PREPEND fuzz_ OUTPUT_VARIABLE _fuzz_programs)
  add_dependencies(synthreg_fuzzers ${_fuzz_programs})
endif()
