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

# Peer backend: Open3D's own registration (libopen3d-dev 0.16) as the open3d_* methods
# (registration/peers/, docs/registration.md "Peer backends"). AUTO: built when Open3D is found
# (re-checked at every configure); ON: required; OFF: never.
set(SYNTHREG_OPEN3D AUTO CACHE STRING "Build the open3d_* regrun methods: AUTO, ON or OFF (needs libopen3d-dev)")
set_property(CACHE SYNTHREG_OPEN3D PROPERTY STRINGS AUTO ON OFF)
set(SYNTHREG_WITH_OPEN3D OFF)
if(NOT SYNTHREG_OPEN3D STREQUAL "OFF")
  # Open3D's package version file accepts only its exact version, so none is requested here.
  # GLOBAL: the tests and tools link synthreg_registration from other folders.
  if(SYNTHREG_OPEN3D STREQUAL "ON")
    find_package(Open3D REQUIRED CONFIG GLOBAL)
  else()
    find_package(Open3D QUIET CONFIG GLOBAL)
  endif()
  find_package(OpenMP COMPONENTS CXX GLOBAL)
  if(Open3D_FOUND AND Open3D_VERSION VERSION_GREATER_EQUAL 0.16 AND OpenMP_CXX_FOUND)
    set(SYNTHREG_WITH_OPEN3D ON)
  elseif(SYNTHREG_OPEN3D STREQUAL "ON")
    message(FATAL_ERROR "SYNTHREG_OPEN3D=ON: need Open3D >= 0.16 (found '${Open3D_VERSION}') and OpenMP")
  endif()
endif()
set(SYNTHREG_WITH_OPEN3D ${SYNTHREG_WITH_OPEN3D} PARENT_SCOPE)
if(SYNTHREG_WITH_OPEN3D)
  target_sources(synthreg_registration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/peers/open3d_backend.cpp)
  target_link_libraries(synthreg_registration PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)
  target_compile_definitions(synthreg_registration PRIVATE SYNTHREG_WITH_OPEN3D=1)
  message(STATUS "synthreg: Open3D ${Open3D_VERSION} peer backend (open3d_* methods)")
else()
  target_compile_definitions(synthreg_registration PRIVATE SYNTHREG_WITH_OPEN3D=0)
  message(STATUS "synthreg: no Open3D C++ package: the open3d_* methods report 'not built'")
endif()
install(TARGETS synthreg_registration EXPORT synthregTargets)
install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regrun_main.cpp)
  add_executable(regrun regrun_main.cpp)
  target_link_libraries(regrun PRIVATE synthreg_registration CLI11::CLI11 TBB::tbb)
  target_compile_definitions(regrun PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}")
  synthreg_warnings(regrun)
  install(TARGETS regrun EXPORT synthregTargets)
endif()
