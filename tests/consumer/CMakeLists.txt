# An outside project's test suite using SynthReg's fixture library from an installed package
# (docs/fixtures.md). Built against an install prefix by scripts/test-consumer:
#   cmake -S tests/consumer -B BUILD -DCMAKE_PREFIX_PATH=PREFIX && cmake --build BUILD && ctest --test-dir BUILD
cmake_minimum_required(VERSION 3.22)
project(synthreg_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(synthreg 0.1 REQUIRED)
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(consumer_test consumer_test.cpp)
target_link_libraries(consumer_test PRIVATE synthreg::synthreg_fixture GTest::gtest_main)
target_compile_options(consumer_test PRIVATE -Wall -Wextra -Wpedantic -Wconversion)

enable_testing()
gtest_discover_tests(consumer_test DISCOVERY_TIMEOUT 60)
