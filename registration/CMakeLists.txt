# synthreg_registration: the ICP family, GICP, colored ICP, IKCP pose and depth refinement,
# multi-view merging; and the regrun tool. Depends on the core library only (docs/architecture.md).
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

# Peer backend: PCL's registration (libpcl-dev 1.13: GICP, GICP6D, NDT) as the pcl_* methods
# (registration/peers/pcl_backend.cpp, docs/registration.md "Peer backends"). AUTO: built when PCL
# is found (re-checked at every configure); ON: required; OFF: never.
set(SYNTHREG_PCL AUTO CACHE STRING "Build the pcl_* regrun methods: AUTO, ON or OFF (needs libpcl-dev)")
set_property(CACHE SYNTHREG_PCL PROPERTY STRINGS AUTO ON OFF)
set(SYNTHREG_WITH_PCL OFF)
# Not in the sanitizer and fuzzer builds unless asked for (ON): under -fsanitize=address Eigen
# stops trusting malloc's alignment (__SANITIZE_ADDRESS__ turns EIGEN_MALLOC_ALREADY_ALIGNED off)
# and allocates dynamic matrices with its handmade aligned allocator, while Debian's libpcl, built
# without ASan, frees them with plain free(): Eigen's template functions are shared between our
# binary and libpcl (symbol interposition), so a matrix allocated by one and freed by the other is
# a bad free that exists only in the sanitized build (ASan reported it in GICP6D).
set(_synthreg_pcl_mode "${SYNTHREG_PCL}")
if((SYNTHREG_SANITIZE OR SYNTHREG_BUILD_FUZZERS) AND SYNTHREG_PCL STREQUAL "AUTO")
  set(_synthreg_pcl_mode OFF)
  message(STATUS "synthreg: sanitizer build: the PCL backend is left out (SYNTHREG_PCL=ON forces it; see registration/CMakeLists.txt)")
endif()
if(NOT _synthreg_pcl_mode STREQUAL "OFF")
  # Only the components the backend uses. PCL's config reaches VTK through registration ->
  # features -> 2d, whose VTK dependency is optional; Debian 12's VTK config then wants
  # find_package(MPI) with C enabled first, and would put ~40 VTK libraries into our link for
  # headers we never include. So VTK is not looked for (this folder's scope only; PCL adds
  # DISABLE_VTK to its targets' definitions, which none of the headers we use reads).
  # GLOBAL: the tests and tools link synthreg_registration (static, so its private
  # dependencies travel with it) from other folders.
  set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
  if(SYNTHREG_PCL STREQUAL "ON")
    find_package(PCL 1.13 REQUIRED QUIET COMPONENTS common kdtree search registration GLOBAL)
  else()
    find_package(PCL 1.13 QUIET COMPONENTS common kdtree search registration GLOBAL)
  endif()
  # gicp6d.h compiles KdTreeFLANN's implementation into our object, and FLANN's headers call LZ4
  # (index serialisation) directly: FLANN and LZ4 go on our link line, which PCL's targets omit.
  find_library(SYNTHREG_LZ4_LIBRARY lz4)
  if(PCL_FOUND AND TARGET pcl_registration AND TARGET FLANN::FLANN AND SYNTHREG_LZ4_LIBRARY)
    set(SYNTHREG_WITH_PCL ON)
  elseif(SYNTHREG_PCL STREQUAL "ON")
    message(FATAL_ERROR "SYNTHREG_PCL=ON: need PCL >= 1.13 with common, kdtree, search and registration, FLANN and LZ4")
  endif()
endif()
set(SYNTHREG_WITH_PCL ${SYNTHREG_WITH_PCL} PARENT_SCOPE)
if(SYNTHREG_WITH_PCL)
  # The one source that includes PCL is its own object library, so PCL's include directories and
  # definitions reach only it (never the rest of synthreg_registration), and its objects go into
  # synthreg_registration as any other source.
  add_library(synthreg_pcl_backend OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/peers/pcl_backend.cpp)
  target_include_directories(synthreg_pcl_backend PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(synthreg_pcl_backend PRIVATE synthreg_core pcl_common pcl_kdtree pcl_search pcl_registration FLANN::FLANN)
  target_compile_definitions(synthreg_pcl_backend PRIVATE SYNTHREG_WITH_PCL=1)
  synthreg_warnings(synthreg_pcl_backend)
  # GCC 12 at -O3 reports these inside Eigen / PCL code inlined from NDT's and GICP's .hpp files
  # (JacobiSVD members, an SSE load of a Vector3f); none points at our code.
  target_compile_options(synthreg_pcl_backend PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized -Wno-array-bounds>)
  target_sources(synthreg_registration PRIVATE $<TARGET_OBJECTS:synthreg_pcl_backend>)
  target_link_libraries(synthreg_registration PRIVATE pcl_common pcl_kdtree pcl_search pcl_registration FLANN::FLANN
                                                      ${SYNTHREG_LZ4_LIBRARY})
  target_compile_definitions(synthreg_registration PRIVATE SYNTHREG_WITH_PCL=1)
  message(STATUS "synthreg: PCL ${PCL_VERSION} peer backend (pcl_* methods)")
else()
  target_compile_definitions(synthreg_registration PRIVATE SYNTHREG_WITH_PCL=0)
  message(STATUS "synthreg: no PCL package: the pcl_* methods report 'not built'")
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
