# synthreg_noise: sensor models behind one interface, one file per model.
file(GLOB SYNTHREG_NOISE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(synthreg_noise ${SYNTHREG_NOISE_SOURCES})
add_library(synthreg::noise ALIAS synthreg_noise)
target_include_directories(synthreg_noise PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(synthreg_noise PUBLIC synthreg_core)
synthreg_warnings(synthreg_noise)
install(TARGETS synthreg_noise EXPORT synthregTargets)
install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
