# synthreg_evaluator: regeval's metrics, statistics, result readers and reports; and the regeval
# tool. Depends on the core library only (docs/architecture.md).
file(GLOB SYNTHREG_EVALUATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SYNTHREG_EVALUATOR_SOURCES EXCLUDE REGEX "regeval_main\\.cpp$")
if(SYNTHREG_EVALUATOR_SOURCES)
  add_library(synthreg_evaluator ${SYNTHREG_EVALUATOR_SOURCES})
  target_include_directories(synthreg_evaluator PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(synthreg_evaluator PUBLIC synthreg_core PRIVATE TBB::tbb nanoflann::nanoflann)
  synthreg_warnings(synthreg_evaluator)
  install(DIRECTORY include/synthreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
else()
  add_library(synthreg_evaluator INTERFACE)
  target_link_libraries(synthreg_evaluator INTERFACE synthreg_core)
endif()
add_library(synthreg::evaluator ALIAS synthreg_evaluator)
install(TARGETS synthreg_evaluator EXPORT synthregTargets)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regeval_main.cpp)
  add_executable(regeval regeval_main.cpp)
  target_link_libraries(regeval PRIVATE synthreg_evaluator CLI11::CLI11 TBB::tbb)
  target_compile_definitions(regeval PRIVATE SYNTHREG_VERSION="${PROJECT_VERSION}")
  synthreg_warnings(regeval)
  install(TARGETS regeval EXPORT synthregTargets)
endif()

# The point loops: sqrt never sees a negative argument, so errno handling only blocks SIMD.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/metrics_cloud.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
# GCC 12 reports -Wrestrict false positives for std::string operator+ chains at -O3 (GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/report_csv.cpp ${CMAKE_CURRENT_SOURCE_DIR}/report_write.cpp
                              PROPERTIES COMPILE_OPTIONS "-Wno-restrict")
endif()
