# One GoogleTest executable per tests/test_*.cpp, every test registered with ctest.
include(GoogleTest)
file(GLOB SYNTHREG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${SYNTHREG_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${name} PRIVATE synthreg_generator synthreg_core GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SYNTHREG_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    SYNTHREG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SYNTHREG_BUILD_SCENE_DIR="${PROJECT_BINARY_DIR}/scenes"
    SYNTHREG_SYNTHGEN="$<TARGET_FILE:synthgen>")
  add_dependencies(${name} synthgen synthreg_scenes)
  synthreg_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
