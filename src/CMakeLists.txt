# synthreg_core: geometry, cameras, images, RNG, errors, scene loading, the Embree ray caster,
# file formats. Embree, OIIO, assimp and tinygltf stay private: public headers never include them.
file(GLOB SYNTHREG_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(synthreg_core ${SYNTHREG_CORE_SOURCES})
add_library(synthreg::core ALIAS synthreg_core)
target_include_directories(synthreg_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# TinyGLTF must come before assimp: libassimp pulls in libdraco, which carries an incompatible
# copy of tinygltf's symbols that would otherwise win at load time.
target_link_libraries(synthreg_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json TBB::tbb
  PRIVATE TinyGLTF::TinyGLTF embree OpenImageIO::OpenImageIO assimp::assimp nanoflann::nanoflann
          OpenSSL::Crypto Threads::Threads)
target_compile_definitions(synthreg_core PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}")
synthreg_warnings(synthreg_core)
install(TARGETS synthreg_core EXPORT synthregTargets)
install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
