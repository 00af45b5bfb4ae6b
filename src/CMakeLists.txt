# synthreg_core: geometry, cameras, images, RNG, errors, scene loading, the Embree ray caster,
# file formats. Embree, libpng, OpenEXR, assimp and tinygltf stay private: public headers never
# include them. OpenImageIO is not linked: it is the image plugin below, loaded on first use.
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
  PRIVATE TinyGLTF::TinyGLTF embree PNG::PNG OpenEXR::OpenEXR assimp::assimp nanoflann::nanoflann
          OpenSSL::Crypto Threads::Threads ${CMAKE_DL_LIBS})
# Where the image plugin lies relative to a program (bin/ or the build tree's tool folders, both
# one level below lib/synthreg), and in the install tree.
set(SYNTHREG_PLUGIN_SUBDIR "${CMAKE_INSTALL_LIBDIR}/synthreg")
file(RELATIVE_PATH _plugin_relative "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${SYNTHREG_PLUGIN_SUBDIR}")
target_compile_definitions(synthreg_core PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}"
  SYNTHREG_PLUGIN_RELATIVE_DIR="${_plugin_relative}"
  SYNTHREG_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/synthreg")
synthreg_warnings(synthreg_core)
install(TARGETS synthreg_core EXPORT synthregTargets)
install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# The image plugin (src/image_plugin_abi.h): OpenImageIO's readers for the textures of assimp
# scenes. A module in <build>/<libdir>/synthreg, so a program in any folder one level below the
# build tree finds it as an installed one does.
add_library(synthreg_oiio_images MODULE plugins/oiio_images.cpp)
target_link_libraries(synthreg_oiio_images PRIVATE OpenImageIO::OpenImageIO)
set_target_properties(synthreg_oiio_images PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${SYNTHREG_PLUGIN_SUBDIR}")
synthreg_warnings(synthreg_oiio_images)
add_dependencies(synthreg_core synthreg_oiio_images)
install(TARGETS synthreg_oiio_images LIBRARY DESTINATION ${SYNTHREG_PLUGIN_SUBDIR})
