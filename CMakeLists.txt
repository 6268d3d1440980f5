cmake_minimum_required(VERSION 3.25)
project(essgraph VERSION 0.1.0 LANGUAGES CXX)

# Portable by default: no host-specific instruction sets and no fast-math. Flags are set per target, never globally.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ESSGRAPH_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ESSGRAPH_BUILD_BENCH "Build the Google Benchmark suites" ON)
option(ESSGRAPH_WERROR "Treat the project's warnings as errors (CI turns this on)" OFF)
option(ESSGRAPH_FUZZ "libFuzzer harnesses in fuzz/ (clang only; every target built with ASan + UBSan)" OFF)
if(ESSGRAPH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ESSGRAPH_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++); see scripts/fuzz.sh")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
set(ESSGRAPH_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Third-party test data, read in place (never copied into the repository)")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(OpenMesh REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(spdlog REQUIRED CONFIG)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)

add_library(essgraph_warnings INTERFACE)
target_compile_options(essgraph_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-deprecated-copy
                       $<$<BOOL:${ESSGRAPH_WERROR}>:-Werror>)
# GCC 12 at -O3 reports false positives inside libraries' headers: -Wrestrict in libstdc++'s string
# concatenation (GCC bug 105329) and -Wmaybe-uninitialized in Eigen's fixed-size JacobiSVD; they stay warnings.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(essgraph_warnings INTERFACE
                         $<$<BOOL:${ESSGRAPH_WERROR}>:-Wno-error=restrict -Wno-error=maybe-uninitialized>)
endif()

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(cli)
add_subdirectory(server)
add_subdirectory(client)
if(ESSGRAPH_FUZZ)
  add_subdirectory(fuzz)
endif()

if(ESSGRAPH_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED CONFIG)
  add_subdirectory(tests)
endif()
if(ESSGRAPH_BUILD_BENCH)
  find_package(benchmark CONFIG)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
