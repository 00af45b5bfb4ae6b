# synthreg_generator: rigs, the capture loop, overlap, dataset writing; and the synthgen tool.
file(GLOB SYNTHREG_GENERATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SYNTHREG_GENERATOR_SOURCES EXCLUDE REGEX "synthgen_main\\.cpp$")
add_library(synthreg_generator ${SYNTHREG_GENERATOR_SOURCES})
add_library(synthreg::generator ALIAS synthreg_generator)
target_include_directories(synthreg_generator PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(synthreg_generator PUBLIC synthreg_core synthreg_noise PRIVATE TBB::tbb nanoflann::nanoflann)
target_compile_definitions(synthreg_generator PRIVATE
  SYNTHREG_VERSION="${PROJECT_VERSION}"
  SYNTHREG_BUILD_SCENE_DIR="${PROJECT_BINARY_DIR}/scenes"
  SYNTHREG_INSTALL_SCENE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/synthreg/scenes")
synthreg_warnings(synthreg_generator)

add_executable(synthgen synthgen_main.cpp)
target_link_libraries(synthgen PRIVATE synthreg_generator CLI11::CLI11)
target_compile_definitions(synthgen PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}")
synthreg_warnings(synthgen)
add_dependencies(synthgen synthreg_scenes)
install(TARGETS synthreg_generator synthgen EXPORT synthregTargets)
install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
