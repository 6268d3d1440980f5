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
option(ESSGRAPH_BUILD_WEB "The preview page and essgraph-web (needs web/node_modules: scripts/setup.sh runs npm ci)" ON)
option(ESSGRAPH_WERROR "Treat the project's warnings as errors (CI turns this on)" OFF)
# The sanitizer tree (scripts/build_san.sh, build-san/): clang 14, every target compiled with ASan + UBSan
# (fatal: a report fails the run) and libFuzzer's coverage instrumentation, so that one compile of core
# serves both the sanitized tests and the libFuzzer harnesses of fuzz/. It builds core, the codec, the
# essgraph tool, their test suites and the harnesses; not the server, the clients or the benchmarks.
option(ESSGRAPH_SANITIZE "clang ASan + UBSan + libFuzzer tree: core, codec, cli, their tests, fuzz/" OFF)
if(ESSGRAPH_SANITIZE)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ESSGRAPH_SANITIZE needs clang (CMAKE_CXX_COMPILER=clang++); see scripts/build_san.sh")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Code that allows for a slow build (the search's wall-clock backstop, synth/plan.h) asks for this.
  add_compile_definitions(ESSGRAPH_SANITIZED)
  # Line tables for the reports; assertions on (no NDEBUG): Eigen's index checks and core's asserts are
  # part of what this tree checks.
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -gline-tables-only")
  set(ESSGRAPH_BUILD_BENCH OFF CACHE BOOL "" FORCE)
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
if(NOT ESSGRAPH_SANITIZE)
  add_subdirectory(server)
  if(ESSGRAPH_BUILD_WEB)
    add_subdirectory(web)  # before client/: essgraph-web serves what web/ copies (ESSGRAPH_WEB_OUT)
  endif()
endif()
# client/ in the sanitizer tree: essgraph_glb only (the glTF writer the offline essgraph links).
add_subdirectory(client)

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

if(ESSGRAPH_SANITIZE)
  add_subdirectory(fuzz)
  # The generated Protobuf + gRPC code is built only where a target needs it (none here).
  set_target_properties(essgraph_proto PROPERTIES EXCLUDE_FROM_ALL ON)
  # Every program of the tree carries fuzz/sanitizer_defaults.cpp (UBSan stack traces, LeakSanitizer's
  # suppressions of third-party leaks), so it behaves the same under ctest, scripts/fuzz.sh or by hand.
  function(essgraph_add_sanitizer_defaults dir)
    get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
    foreach(t IN LISTS targets)
      get_target_property(type ${t} TYPE)
      if(type STREQUAL "EXECUTABLE")
        target_sources(${t} PRIVATE ${PROJECT_SOURCE_DIR}/fuzz/sanitizer_defaults.cpp)
      endif()
    endforeach()
    get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
    foreach(d IN LISTS subdirs)
      essgraph_add_sanitizer_defaults(${d})
    endforeach()
  endfunction()
  essgraph_add_sanitizer_defaults(${PROJECT_SOURCE_DIR})
endif()
