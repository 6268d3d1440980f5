foreach(name pose_distance_bench essential_graph_bench interpolation_bench synthesis_bench codec_bench
             stream_codec_bench load_bench)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE essgraph::core benchmark::benchmark OpenMeshCore essgraph_warnings)
  target_compile_definitions(${name} PRIVATE ESSGRAPH_SHARED_DATA_DEFAULT="${ESSGRAPH_SHARED_DATA}"
                             ESSGRAPH_TEST_DATA_DEFAULT="${CMAKE_BINARY_DIR}/testdata"
                             ESSGRAPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# codec_bench measures the Draco frame codec of proto/ (essgraph::codec).
if(TARGET codec_bench AND TARGET essgraph::codec)
  target_link_libraries(codec_bench PRIVATE essgraph::codec)
endif()
# synthesis_bench's larger dataset: 24 Bandai BVH clips (3,020 frames) of ESSGRAPH_SHARED_DATA, read in
# place and skinned on the generated body. Only the manifest is written here (into the build tree,
# testdata/bandai3000.json); its graph is built once by hand (BENCHMARKS.md, "Synthesis (issue 4)") into
# the same folder and reused by every run. Clips: (name prefix, file stem, labels, take numbers).
set(_bandai_dir ${ESSGRAPH_SHARED_DATA}/mocap/bandai)
set(_bandai_clips "")
set(_bandai1000_clips "")
foreach(group "walk|walk_normal|\"walk\"|1 2 3 4"
              "run|run_normal|\"run\"|1 2 3 4 5 6 7 8 9 10 11 12"
              "left|walk-turn-left_normal|\"walk\", \"turn_left\"|1 2 3 4"
              "right|walk-turn-right_normal|\"walk\", \"turn_right\"|1 2 3 5")
  string(REPLACE "|" ";" fields "${group}")
  list(GET fields 0 prefix)
  list(GET fields 1 stem)
  list(GET fields 2 labels)
  list(GET fields 3 takes)
  string(REPLACE " " ";" takes "${takes}")
  foreach(k ${takes})
    string(LENGTH "${k}" len)
    set(k2 "${k}")
    set(k3 "${k}")
    if(len EQUAL 1)
      set(k2 "0${k}")
      set(k3 "00${k}")
    else()
      set(k3 "0${k}")
    endif()
    set(_clip "    {\"name\": \"${prefix}${k2}\", \"bvh\": \"${_bandai_dir}/dataset-2_${stem}_${k3}.bvh\", \"labels\": [${labels}]}")
    list(APPEND _bandai_clips "${_clip}")
    # bandai1000 (the precompute benchmark's 1,028 frames): walks 1-2, runs 1-4, one turn each way.
    if("${prefix}${k2}" MATCHES "^(walk0[12]|run0[1-4]|left01|right01)$")
      list(APPEND _bandai1000_clips "${_clip}")
    endif()
  endforeach()
endforeach()
list(JOIN _bandai_clips ",\n" _bandai_clips)
list(JOIN _bandai1000_clips ",\n" _bandai1000_clips)
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/testdata/bandai3000.json
     CONTENT "{\n  \"name\": \"bandai3000\",\n  \"units\": \"cm\",\n  \"fps\": 30,\n  \"template\": \"generated\",\n  \"clips\": [\n${_bandai_clips}\n  ]\n}\n")
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/testdata/bandai1000.json
     CONTENT "{\n  \"name\": \"bandai1000\",\n  \"units\": \"cm\",\n  \"fps\": 30,\n  \"template\": \"generated\",\n  \"clips\": [\n${_bandai1000_clips}\n  ]\n}\n")
# stream_codec_bench runs the server's SynthSession (essgraph::server) on docs/examples/walk_then_run.json.
if(TARGET stream_codec_bench AND TARGET essgraph::server)
  target_link_libraries(stream_codec_bench PRIVATE essgraph::server essgraph::codec)
endif()
