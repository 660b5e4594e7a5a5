cmake_minimum_required(VERSION 3.22)
project(ugvreg VERSION 0.1.0 LANGUAGES CXX)

# ugvreg: UGV registration in UAV maps without GPS (the localizer) and the
# simulation-in-the-loop testbed that produces its datasets (the simulator).
# The two libraries meet only through a dataset on disk (docs/DATASET.md).

option(UGVREG_BUILD_TESTS "Build the Catch2 tests" ON)
option(UGVREG_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(UGVREG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(UgvregWarnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs ml calib3d)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(embree 3 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

if(UGVREG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Fuzzing (docs/RELIABILITY.md "Fuzzing"): UGVREG_FUZZ builds the tests/fuzz targets as libFuzzer
# programs with ASan and UBSan and instruments every library for coverage (clang only; configured
# by scripts/fuzz.sh in build-fuzz/ with the tests off). Without it the same targets are built with
# a replay driver and run by `ctest -L fuzz` (tests/CMakeLists.txt).
option(UGVREG_FUZZ "Build tests/fuzz as libFuzzer targets with ASan+UBSan (clang; scripts/fuzz.sh)" OFF)
if(UGVREG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "UGVREG_FUZZ needs clang++ (scripts/fuzz.sh configures it)")
  endif()
  add_compile_options(-fsanitize=address,undefined -fsanitize=fuzzer-no-link -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  if(NOT UGVREG_BUILD_TESTS)
    add_subdirectory(tests/fuzz)
  endif()
endif()

add_subdirectory(common)
add_subdirectory(localizer)
add_subdirectory(sim)
add_subdirectory(tools)

if(UGVREG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UGVREG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
