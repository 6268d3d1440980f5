file(GLOB ESSGRAPH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${ESSGRAPH_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE essgraph::core benchmark::benchmark OpenMeshCore essgraph_warnings)
  target_compile_definitions(${name} PRIVATE ESSGRAPH_SHARED_DATA_DEFAULT="${ESSGRAPH_SHARED_DATA}"
                             ESSGRAPH_TEST_DATA_DEFAULT="${CMAKE_BINARY_DIR}/testdata"
                             ESSGRAPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# codec_bench measures the Draco frame codec of proto/ (essgraph::codec).
if(TARGET codec_bench AND TARGET essgraph::codec)
  target_link_libraries(codec_bench PRIVATE essgraph::codec)
endif()
# synthesis_bench's larger dataset: 24 Bandai BVH clips (3,020 frames) skinned on the generated body.
# The manifest names the clips in ESSGRAPH_SHARED_DATA; its graph is built once by hand (BENCHMARKS.md,
# "Synthesis (issue 4)") into the same folder and reused by every run.
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/bandai3000.json.in ${CMAKE_BINARY_DIR}/testdata/bandai3000.json @ONLY)
# stream_codec_bench runs the server's SynthSession (essgraph::server) on docs/examples/walk_then_run.json.
if(TARGET stream_codec_bench AND TARGET essgraph::server)
  target_link_libraries(stream_codec_bench PRIVATE essgraph::server essgraph::codec)
endif()
