# synthreg_registration: the ICP family, GICP, colored ICP, IKCP pose and depth refinement,
# multi-view merging; and the regrun tool. Depends on the core library only (DESIGN.md).
file(GLOB SYNTHREG_REGISTRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SYNTHREG_REGISTRATION_SOURCES EXCLUDE REGEX "regrun_main\\.cpp$")
add_library(synthreg_registration ${SYNTHREG_REGISTRATION_SOURCES})
add_library(synthreg::registration ALIAS synthreg_registration)
target_include_directories(synthreg_registration PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(synthreg_registration PUBLIC synthreg_core PRIVATE TBB::tbb nanoflann::nanoflann)
target_compile_definitions(synthreg_registration PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}")
synthreg_warnings(synthreg_registration)
install(TARGETS synthreg_registration EXPORT synthregTargets)
install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regrun_main.cpp)
  add_executable(regrun regrun_main.cpp)
  target_link_libraries(regrun PRIVATE synthreg_registration CLI11::CLI11 TBB::tbb)
  target_compile_definitions(regrun PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}")
  synthreg_warnings(regrun)
  install(TARGETS regrun EXPORT synthregTargets)
endif()
