# Benchmarks (SYNTHREG_BUILD_BENCHMARKS=ON). Numbers go in notes and docs, never in tests.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE synthreg_generator synthreg_core benchmark::benchmark)
target_compile_definitions(bench_render PRIVATE SYNTHREG_BUILD_SCENE_DIR="${PROJECT_BINARY_DIR}/scenes")
synthreg_warnings(bench_render)

add_executable(bench_sensors bench_sensors.cpp)
target_link_libraries(bench_sensors PRIVATE synthreg_generator synthreg_noise synthreg_core benchmark::benchmark)
target_compile_definitions(bench_sensors PRIVATE SYNTHREG_BUILD_SCENE_DIR="${PROJECT_BINARY_DIR}/scenes")
synthreg_warnings(bench_sensors)

# Registration core vs Open3D: bench/open3d_registration.py runs this and Open3D on the same
# clouds and prints the runtime ratios.
add_executable(bench_registration bench_registration.cpp)
target_include_directories(bench_registration PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_registration PRIVATE synthreg_registration synthreg_core benchmark::benchmark)
synthreg_warnings(bench_registration)
