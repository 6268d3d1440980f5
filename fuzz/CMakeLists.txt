# libFuzzer harnesses, built in the sanitizer tree (ESSGRAPH_SANITIZE: every target is compiled with coverage
# instrumentation and ASan + UBSan, so the fuzzer sees inside core and the codec). scripts/fuzz.sh runs one
# for as long as asked; ctest runs each for a short time (label fuzz).
set(ESSGRAPH_FUZZ_TARGETS mesh_reader manifest dataset_decode graph_decode bvh_text constraint_json frame_decode)
set(ESSGRAPH_FUZZ_SMOKE_SECONDS 15 CACHE STRING "How long ctest runs each fuzz harness (label fuzz)")
foreach(name IN LISTS ESSGRAPH_FUZZ_TARGETS)
  add_executable(essgraph_fuzz_${name} ${name}_fuzz.cpp)
  # The frame decoder is the codec's (the thin clients' library); every other harness reads through core.
  if(name STREQUAL "frame_decode")
    target_link_libraries(essgraph_fuzz_${name} PRIVATE essgraph::codec essgraph_warnings)
  else()
    target_link_libraries(essgraph_fuzz_${name} PRIVATE essgraph::core essgraph_warnings)
  endif()
  target_link_options(essgraph_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  # From the seeds in fuzz/corpus, into the tree's corpus/NAME; a crash, a sanitizer report, a leak, an
  # allocation over 1 GB or an input slower than 10 s fails the test and leaves the input in findings/.
  if(ESSGRAPH_BUILD_TESTS)
    add_test(NAME fuzz_${name}
             COMMAND ${CMAKE_COMMAND} -E env SAN_BUILD_DIR=${CMAKE_BINARY_DIR}
                     ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh --no-build ${name} ${ESSGRAPH_FUZZ_SMOKE_SECONDS})
    set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
endforeach()
target_link_libraries(essgraph_fuzz_manifest PRIVATE nlohmann_json::nlohmann_json)
