cmake_minimum_required(VERSION 3.22)
project(synthreg VERSION 0.1.0 LANGUAGES CXX)

# No forced build type: a bare `cmake -S . -B build` builds what the user asks for.
option(SYNTHREG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SYNTHREG_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SYNTHREG_BUILD_BENCHMARKS "Build the Google Benchmark programs in bench/" OFF)
option(SYNTHREG_BUILD_FUZZERS "Build the libFuzzer programs in fuzz/ (clang; ASan + UBSan; scripts/fuzz)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(SynthregWarnings)
# The same bits on every build: no product and sum fused into an FMA, whatever CPU the build
# targets (-march=native, x86-64-v3), so the SIMD kernels that promise a scalar reference's exact
# sums (registration/descriptor_tree.cpp, evaluator/metrics_cloud.cpp) and every determinism
# claim hold there too. The x86-64 baseline has no FMA: there this changes no instruction.
add_compile_options($<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)

# Every dependency is a Debian 12 package (scripts/install-deps lists them).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(OpenImageIO REQUIRED)  # only the image plugin links it (src/CMakeLists.txt)
# Debian 12's OpenImageIO config lists /usr/include/opencv4 even when OpenCV is not installed;
# drop include paths that do not exist so the imported target is usable without libopencv-dev.
get_target_property(_oiio_includes OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
if(_oiio_includes)
  set(_oiio_existing "")
  foreach(_dir IN LISTS _oiio_includes)
    if(EXISTS "${_dir}" OR _dir MATCHES "^\\$<")
      list(APPEND _oiio_existing "${_dir}")
    endif()
  endforeach()
  set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_existing}")
endif()
find_package(assimp REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nanoflann REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)

if(SYNTHREG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SYNTHREG_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SYNTHREG_BUILD_FUZZERS needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage instrumentation for libFuzzer in every library; the fuzz_* programs add -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(src)
add_subdirectory(noise_models)
add_subdirectory(generator)
add_subdirectory(registration)
add_subdirectory(evaluator)
add_subdirectory(fixture)
add_subdirectory(scenes)
if(SYNTHREG_BUILD_TESTS OR SYNTHREG_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(SYNTHREG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(SYNTHREG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Install: libraries, headers, tools, the bundled scenes and a CMake package for find_package(synthreg).
include(CMakePackageConfigHelpers)
install(EXPORT synthregTargets NAMESPACE synthreg:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/synthreg)
configure_package_config_file(cmake/synthregConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/synthregConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/synthreg)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/synthregConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/synthregConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/synthregConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/synthreg)
