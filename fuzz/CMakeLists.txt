# libFuzzer harnesses (clang only; scripts/fuzz.sh configures a build tree for them). Every target in the
# tree is compiled with coverage instrumentation and ASan + UBSan, so the fuzzer sees inside core.
set(ESSGRAPH_FUZZ_TARGETS mesh_reader dataset_decode graph_decode bvh_text constraint_json)
foreach(name IN LISTS ESSGRAPH_FUZZ_TARGETS)
  add_executable(essgraph_fuzz_${name} ${name}_fuzz.cpp)
  target_link_libraries(essgraph_fuzz_${name} PRIVATE essgraph::core essgraph_warnings)
  target_link_options(essgraph_fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
