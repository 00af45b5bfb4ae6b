# One GoogleTest executable per tests/test_*.cpp, every test registered with ctest.
include(GoogleTest)
file(GLOB SYNTHREG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# The fuzz regressions need only the parsers (fuzz/targets.cpp), not the tools: built on its own below.
list(FILTER SYNTHREG_TEST_SOURCES EXCLUDE REGEX "test_fuzz_regressions\\.cpp$")
foreach(source ${SYNTHREG_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${name} PRIVATE synthreg_fixture synthreg_generator synthreg_registration synthreg_evaluator synthreg_core
                                        GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    SYNTHREG_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    SYNTHREG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SYNTHREG_BUILD_SCENE_DIR="${PROJECT_BINARY_DIR}/scenes"
    SYNTHREG_SYNTHGEN="$<TARGET_FILE:synthgen>"
    SYNTHREG_PYTHON="/usr/bin/python3")
  add_dependencies(${name} synthgen synthreg_scenes)
  # The other command-line tools, once their folders build them.
  foreach(tool regrun regeval)
    if(TARGET ${tool})
      string(TOUPPER ${tool} upper)
      target_compile_definitions(${name} PRIVATE SYNTHREG_${upper}="$<TARGET_FILE:${tool}>")
      add_dependencies(${name} ${tool})
    endif()
  endforeach()
  synthreg_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# Every committed fuzz input (fuzz/corpus/, fuzz/regressions/) through the fuzzers' entry functions.
add_executable(test_fuzz_regressions ${CMAKE_CURRENT_SOURCE_DIR}/test_fuzz_regressions.cpp)
target_link_libraries(test_fuzz_regressions PRIVATE synthreg_fuzz_targets GTest::gtest_main)
target_compile_definitions(test_fuzz_regressions PRIVATE SYNTHREG_FUZZ_DIR="${PROJECT_SOURCE_DIR}/fuzz")
synthreg_warnings(test_fuzz_regressions)
# The suppressions name a leak inside libassimp that one regression input triggers (fuzz/lsan.supp).
gtest_discover_tests(test_fuzz_regressions DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
                     ENVIRONMENT "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/fuzz/lsan.supp:print_suppressions=0")
