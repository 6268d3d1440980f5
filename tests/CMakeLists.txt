include(GoogleTest)

# essgraph_gtests(TARGET SHARDS N [FILTER PATTERN] PROPERTIES ...): registers a GoogleTest program of the
# core suites. Main tree: one ctest test per test case. Sanitizer tree: the program run whole, in N shards
# (GTEST_TOTAL_SHARDS: one process each, so what a process builds once, the built-in character and its
# graph, is built N times and not once per test case, which under ASan + UBSan costs 10 s or more), with
# FILTER as its --gtest_filter.
function(essgraph_gtests target)
  cmake_parse_arguments(arg "" "SHARDS;FILTER" "PROPERTIES" ${ARGN})
  if(NOT ESSGRAPH_SANITIZE)
    gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST PROPERTIES ${arg_PROPERTIES})
    return()
  endif()
  if(NOT arg_FILTER)
    set(arg_FILTER "*")
  endif()
  math(EXPR last "${arg_SHARDS} - 1")
  foreach(shard RANGE ${last})
    add_test(NAME ${target}_shard${shard} COMMAND ${target} --gtest_filter=${arg_FILTER})
    set_tests_properties(${target}_shard${shard} PROPERTIES
                         ENVIRONMENT "GTEST_TOTAL_SHARDS=${arg_SHARDS};GTEST_SHARD_INDEX=${shard}" ${arg_PROPERTIES})
  endforeach()
endfunction()

# Real third-party data is read in place from ESSGRAPH_SHARED_DATA; archives are extracted once into
# the build tree by a ctest fixture. Tests that need data they cannot find report themselves skipped.
set(ESSGRAPH_TEST_DATA_DIR ${CMAKE_BINARY_DIR}/testdata)
add_test(NAME extract_shared_data
         COMMAND ${CMAKE_COMMAND} -DSHARED=${ESSGRAPH_SHARED_DATA} -DOUT=${ESSGRAPH_TEST_DATA_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/extract_data.cmake)
set_tests_properties(extract_shared_data PROPERTIES FIXTURES_SETUP shared_data)
# The built-in character's graph with default parameters, built once for every test that needs it
# (tests reuse it only while it matches the dataset and parameters; otherwise they rebuild it).
add_test(NAME build_builtin_graph
         COMMAND essgraph graph build builtin --reuse --out ${ESSGRAPH_TEST_DATA_DIR}/builtin_default.esg)
set_tests_properties(build_builtin_graph PROPERTIES FIXTURES_SETUP shared_data)

add_executable(essgraph_unit_tests
  unit/status_test.cpp
  unit/mesh_io_test.cpp
  unit/bvh_test.cpp
  unit/bvh_dataset_test.cpp
  unit/retarget_test.cpp
  unit/body_test.cpp
  unit/builtin_test.cpp
  unit/pose_distance_test.cpp
  unit/pose_kernel_test.cpp
  unit/distance_matrix_test.cpp
  unit/distance_shards_test.cpp
  unit/essential_graph_test.cpp
  unit/verify_graph_test.cpp
  unit/graph_file_test.cpp
  unit/hostile_input_test.cpp
  unit/file_golden_test.cpp
  unit/graph_real_data_test.cpp
  unit/interpolation_test.cpp
  unit/synthesis_test.cpp)
target_link_libraries(essgraph_unit_tests PRIVATE essgraph::core GTest::gmock GTest::gtest GTest::gtest_main
                      nlohmann_json::nlohmann_json essgraph_warnings)
target_include_directories(essgraph_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit ${CMAKE_CURRENT_SOURCE_DIR}/common)
# Defaults for where data lives; the environment variables of the same names override them.
target_compile_definitions(essgraph_unit_tests PRIVATE
  ESSGRAPH_SHARED_DATA_DEFAULT="${ESSGRAPH_SHARED_DATA}"
  ESSGRAPH_TEST_DATA_DEFAULT="${ESSGRAPH_TEST_DATA_DIR}"
  ESSGRAPH_CLI_DEFAULT="$<TARGET_FILE:essgraph>"
  ESSGRAPH_UNIT_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/unit/golden")
add_dependencies(essgraph_unit_tests essgraph)
# Left out of the sanitizer tree's run (the main tree runs them), for their time under ASan + UBSan
# (20 s to 100 s each on 2 cores, a quarter of the whole run):
# - Synthesis.BranchAndBoundFindsTheOptimumThatFullEnumerationFinds enumerates every plan of a request;
# - the largest real data: every Bandai clip skinned onto a body (BvhDataset.AnyBvhFileBecomesADataset,
#   BvhDataset.BandaiClipsOnMakeHumanAreOneDataset, MakeHumanSkin.BandaiWalkAndRun) and the 10,002-vertex
#   crane's distances, graph and interpolation (*RealCrane*, GraphRealData.GraphIsInvariantToMovingAClipOnTheFloor,
#   InterpolationTest.CraneFrames). The same readers, skinning, distances and graph code run under the
#   sanitizers in the tests kept, on the smaller real files (a Bandai and a CMU clip, the horse) and on the
#   built-in character.
set(ESSGRAPH_SAN_UNIT_FILTER "*:-Synthesis.BranchAndBoundFindsTheOptimumThatFullEnumerationFinds\
:BvhDataset.AnyBvhFileBecomesADataset:BvhDataset.BandaiClipsOnMakeHumanAreOneDataset:MakeHumanSkin.BandaiWalkAndRun\
:*RealCrane*:GraphRealData.GraphIsInvariantToMovingAClipOnTheFloor:InterpolationTest.CraneFrames")
essgraph_gtests(essgraph_unit_tests SHARDS 2 FILTER "${ESSGRAPH_SAN_UNIT_FILTER}"
  PROPERTIES
    FIXTURES_REQUIRED shared_data
    LABELS unit)

# White-box tests of core's private headers (core/src): the only test program that includes them.
add_executable(essgraph_internal_tests internal/geodesic_kernel_test.cpp internal/parallel_test.cpp)
target_link_libraries(essgraph_internal_tests PRIVATE essgraph::core GTest::gtest GTest::gtest_main essgraph_warnings)
target_include_directories(essgraph_internal_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
essgraph_gtests(essgraph_internal_tests SHARDS 1
  PROPERTIES
    LABELS unit)

if(NOT ESSGRAPH_SANITIZE)
  # The server's plain parts (caches, plan pool, status mapping) without a network.
  add_executable(essgraph_server_tests server/server_parts_test.cpp)
  target_link_libraries(essgraph_server_tests PRIVATE essgraph::server GTest::gtest GTest::gtest_main essgraph_warnings)
  gtest_discover_tests(essgraph_server_tests
    DISCOVERY_MODE PRE_TEST
    PROPERTIES
      LABELS unit)
endif()

# The constraint-file parser alone (core/constraint_json): linked without core, as the thin clients link it.
add_executable(essgraph_constraint_json_tests constraint_json/constraint_json_test.cpp)
target_link_libraries(essgraph_constraint_json_tests PRIVATE essgraph::constraint_json GTest::gtest GTest::gtest_main
                      essgraph_warnings)
essgraph_gtests(essgraph_constraint_json_tests SHARDS 1
  PROPERTIES
    LABELS unit)

# The wire contract and the Draco frame codec (proto/). Golden files live in tests/codec/golden and are
# regenerated by running the test binary with ESSGRAPH_REGENERATE_GOLDEN=1 (see tests/codec/codec_test.cpp).
# The sanitizer tree builds the codec's tests only (the generated Protobuf code is not ours to check).
if(ESSGRAPH_SANITIZE)
  add_executable(essgraph_codec_tests codec/codec_test.cpp)
  target_link_libraries(essgraph_codec_tests PRIVATE essgraph::codec GTest::gmock GTest::gtest GTest::gtest_main
                        essgraph_warnings)
else()
  add_executable(essgraph_codec_tests codec/codec_test.cpp codec/proto_test.cpp)
  target_link_libraries(essgraph_codec_tests PRIVATE essgraph::codec essgraph::proto GTest::gmock GTest::gtest
                        GTest::gtest_main essgraph_warnings)
endif()
target_include_directories(essgraph_codec_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_definitions(essgraph_codec_tests PRIVATE
  ESSGRAPH_CODEC_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/codec/golden")
essgraph_gtests(essgraph_codec_tests SHARDS 1
  PROPERTIES
    LABELS codec)

# The glTF writer (client/glb_writer.h) alone, on tiny meshes read back with tinygltf: linked as
# the clients link it, never core.
add_executable(essgraph_glb_tests glb/glb_writer_test.cpp)
target_link_libraries(essgraph_glb_tests PRIVATE essgraph_glb GTest::gtest GTest::gtest_main
                      essgraph_warnings)
essgraph_gtests(essgraph_glb_tests SHARDS 1
  PROPERTIES
    LABELS unit)

# gcc and clang compute the same (tests/compilers/compare_compilers.py): the built-in character, its graph
# and a plan made by the main tree's essgraph (gcc, ESSGRAPH_GCC_BUILD) and by this tree's (clang), compared
# bit for bit. Skipped when the main tree has no essgraph.
find_program(ESSGRAPH_PYTHON3 python3)
if(NOT ESSGRAPH_PYTHON3)
  set(ESSGRAPH_PYTHON3 python3)  # fails visibly: scripts/setup.sh installs python3
endif()
if(ESSGRAPH_SANITIZE)
  set(ESSGRAPH_GCC_BUILD "${PROJECT_SOURCE_DIR}/build" CACHE PATH
      "The main (gcc) build tree whose essgraph compilers_agree compares with this tree's")
  add_test(NAME compilers_agree
           COMMAND ${ESSGRAPH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/compilers/compare_compilers.py
                   --gcc ${ESSGRAPH_GCC_BUILD}/cli/essgraph --clang $<TARGET_FILE:essgraph>
                   --gcc-graph ${ESSGRAPH_GCC_BUILD}/testdata/builtin_default.esg
                   --clang-graph ${ESSGRAPH_TEST_DATA_DIR}/builtin_default.esg
                   --path ${PROJECT_SOURCE_DIR}/docs/examples/walk_then_run.json
                   --work ${ESSGRAPH_TEST_DATA_DIR}/compilers)
  set_tests_properties(compilers_agree PROPERTIES LABELS unit FIXTURES_REQUIRED shared_data SKIP_RETURN_CODE 77)
endif()

# The sanitizer tree (ESSGRAPH_SANITIZE, scripts/build_san.sh) stops here: the suites above, under ASan +
# UBSan, and the fuzz runs of fuzz/CMakeLists.txt. The server, the clients and their suites, the deployment
# checks and the format check are the main tree's.
if(ESSGRAPH_SANITIZE)
  return()
endif()

# Where the binaries and the example constraint files are, for tests that run them (tests/common/subprocess.h).
set(ESSGRAPH_PROCESS_TEST_DEFINITIONS
  ESSGRAPH_SERVER_BIN="$<TARGET_FILE:essgraph-server>"
  ESSGRAPH_CLIENT_BIN="$<TARGET_FILE:essgraph-client>"
  ESSGRAPH_CLI_BIN="$<TARGET_FILE:essgraph>"
  ESSGRAPH_EXAMPLES_DIR="${CMAKE_SOURCE_DIR}/docs/examples")

# End to end (tests/e2e): a real server in-process on a free loopback port, and essgraph-server /
# essgraph-client / essgraph subprocesses on loopback (helpers in tests/common). Golden wire messages live
# in tests/e2e/golden and are regenerated with ESSGRAPH_REGENERATE_GOLDEN=1 (see tests/e2e/wire_golden_test.cpp).
add_executable(essgraph_e2e_tests
  e2e/server_e2e_test.cpp
  e2e/cache_test.cpp
  e2e/drive_client_test.cpp
  e2e/live_stream_test.cpp
  e2e/metrics_test.cpp
  e2e/process_test.cpp
  e2e/reflection_test.cpp
  e2e/security_test.cpp
  e2e/shutdown_test.cpp
  e2e/slow_reader_test.cpp
  e2e/wire_golden_test.cpp)
target_link_libraries(essgraph_e2e_tests PRIVATE essgraph::server essgraph::codec essgraph_client_health essgraph_client_common GTest::gmock GTest::gtest
                      GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(essgraph_e2e_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_definitions(essgraph_e2e_tests PRIVATE ${ESSGRAPH_PROCESS_TEST_DEFINITIONS}
  ESSGRAPH_E2E_CACHE_DIR="${ESSGRAPH_TEST_DATA_DIR}/server-cache"
  ESSGRAPH_E2E_WORK_DIR="${ESSGRAPH_TEST_DATA_DIR}/e2e-process"
  ESSGRAPH_E2E_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/e2e/golden"
  ESSGRAPH_TEST_CERT_DIR="${CMAKE_CURRENT_BINARY_DIR}/certs")
# Throwaway certificates for the TLS tests (a CA, a server certificate for localhost, client certificates).
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/certs/server.pem
                   COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/make_test_certs.sh ${CMAKE_CURRENT_BINARY_DIR}/certs
                   DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/make_test_certs.sh
                   COMMENT "test certificates (openssl)")
add_custom_target(essgraph_test_certs DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/certs/server.pem)
add_dependencies(essgraph_e2e_tests essgraph-server essgraph-client essgraph essgraph_test_certs)
gtest_discover_tests(essgraph_e2e_tests
  DISCOVERY_MODE PRE_TEST
  PROPERTIES
    FIXTURES_REQUIRED shared_data
    LABELS e2e)

# Load generator (issue 6): essgraph-load against essgraph-server subprocesses on free loopback ports,
# small scale (bounded request counts, seconds). The servers' graph cache is seeded from the fixture's
# builtin_default.esg; the full-scale runs are scripts/load_test.sh (BENCHMARKS.md).
add_executable(essgraph_load_tests ${CMAKE_CURRENT_SOURCE_DIR}/load/load_test.cpp)
target_link_libraries(essgraph_load_tests PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json essgraph_warnings)
target_include_directories(essgraph_load_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_definitions(essgraph_load_tests PRIVATE ${ESSGRAPH_PROCESS_TEST_DEFINITIONS}
  ESSGRAPH_LOAD_BIN="$<TARGET_FILE:essgraph-load>"
  ESSGRAPH_LOAD_TEST_DIR="${ESSGRAPH_TEST_DATA_DIR}/load-test"
  ESSGRAPH_LOAD_SEED_GRAPH="${ESSGRAPH_TEST_DATA_DIR}/builtin_default.esg")
add_dependencies(essgraph_load_tests essgraph-server essgraph-load essgraph-client essgraph)
gtest_discover_tests(essgraph_load_tests
  DISCOVERY_MODE PRE_TEST
  PROPERTIES
    FIXTURES_REQUIRED shared_data
    LABELS load)

# The plain parts of the thin clients (client/: drive scripts, steering geometry, essgraph-load's
# options, plan updates, continuity), linked as the clients are: never core.
add_executable(essgraph_client_tests client/client_parts_test.cpp ${PROJECT_SOURCE_DIR}/client/load_options.cpp)
target_link_libraries(essgraph_client_tests PRIVATE essgraph_client_common essgraph::constraint_json GTest::gtest
                      GTest::gtest_main essgraph_warnings)
gtest_discover_tests(essgraph_client_tests
  DISCOVERY_MODE PRE_TEST
  PROPERTIES
    LABELS unit)

# The sharded precompute with real processes (tests/e2e/sharded_build_test.sh): 4 shards of the built-in
# character as an Indexed Job would run them, one killed mid-shard and rerun, one damaged and recomputed,
# the assembled graph against the single build (content hash). Four processes at once: RUN_SERIAL, like
# the other tests that load both cores.
add_test(NAME sharded_build COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/sharded_build_test.sh $<TARGET_FILE:essgraph>
                                    ${ESSGRAPH_TEST_DATA_DIR}/sharded-build)
set_tests_properties(sharded_build PROPERTIES LABELS e2e RUN_SERIAL TRUE)

# glTF export end to end (issue 15): the demo clip as clip.glb from essgraph-client (against an
# essgraph-server subprocess) and from essgraph synth, through the Khronos glTF-Validator and three.js's
# GLTFLoader: Node.js runs tests/gltf/validate.mjs and three_load.mjs with the npm packages gltf-validator,
# three and draco3d of web/package-lock.json (installed into web/node_modules by scripts/setup.sh with
# npm ci, as for the preview page). Nothing is fetched while the test runs.
find_program(ESSGRAPH_NODE node)
if(NOT ESSGRAPH_NODE)
  set(ESSGRAPH_NODE node)  # fails visibly in the test: scripts/setup.sh installs Node.js and npm when missing
endif()
add_executable(essgraph_glb_e2e_tests e2e/glb_export_test.cpp)
target_link_libraries(essgraph_glb_e2e_tests PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json
                      essgraph_warnings)
target_include_directories(essgraph_glb_e2e_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_definitions(essgraph_glb_e2e_tests PRIVATE ${ESSGRAPH_PROCESS_TEST_DEFINITIONS}
  ESSGRAPH_NODE_BIN="${ESSGRAPH_NODE}"
  ESSGRAPH_GLTF_VALIDATOR="${CMAKE_CURRENT_SOURCE_DIR}/gltf/validate.mjs"
  ESSGRAPH_NODE_MODULES="${PROJECT_SOURCE_DIR}/web/node_modules"
  ESSGRAPH_GLB_WORK_DIR="${ESSGRAPH_TEST_DATA_DIR}/glb-export"
  ESSGRAPH_GLB_SEED_GRAPH="${ESSGRAPH_TEST_DATA_DIR}/builtin_default.esg")
add_dependencies(essgraph_glb_e2e_tests essgraph-server essgraph-client essgraph)
# One test, added whole so that it carries two labels (ctest -L gltf runs it alone).
add_test(NAME glb_export COMMAND essgraph_glb_e2e_tests)
# RUN_SERIAL: a server, the client and Node at once; alongside the tests that load the machine on
# purpose (LiveStreamTest's busy-machine determinism) it would push their searches to the backstop.
set_tests_properties(glb_export PROPERTIES FIXTURES_REQUIRED shared_data LABELS "e2e;gltf" RUN_SERIAL TRUE)

# Container image and Kubernetes deployment (docker/, deploy/; issue 7): what can be checked without a
# container engine or a cluster (tests/deploy/check_deploy.py, Python 3 + PyYAML from packages.txt).
# A part that cannot run here (no kubectl; no jq) exits 77 and is reported skipped, with the reason.
set(ESSGRAPH_DEPLOY_CHECK ${CMAKE_CURRENT_SOURCE_DIR}/deploy/check_deploy.py)
add_test(NAME deploy_manifests
         COMMAND ${ESSGRAPH_PYTHON3} ${ESSGRAPH_DEPLOY_CHECK} --repo ${CMAKE_SOURCE_DIR}
                 --binary $<TARGET_FILE:essgraph-server> --binary $<TARGET_FILE:essgraph-client>
                 --binary $<TARGET_FILE:essgraph> --binary $<TARGET_FILE:essgraph-load> static)
add_test(NAME deploy_kustomize_render
         COMMAND ${ESSGRAPH_PYTHON3} ${ESSGRAPH_DEPLOY_CHECK} --repo ${CMAKE_SOURCE_DIR} render)
add_test(NAME deploy_graph_store
         COMMAND ${ESSGRAPH_PYTHON3} ${ESSGRAPH_DEPLOY_CHECK} --repo ${CMAKE_SOURCE_DIR}
                 --essgraph $<TARGET_FILE:essgraph> --server $<TARGET_FILE:essgraph-server>
                 --client $<TARGET_FILE:essgraph-client>
                 --seed-graph ${ESSGRAPH_TEST_DATA_DIR}/builtin_default.esg graph-store)
set_tests_properties(deploy_manifests deploy_kustomize_render deploy_graph_store PROPERTIES
                     LABELS deploy SKIP_RETURN_CODE 77)
set_tests_properties(deploy_graph_store PROPERTIES FIXTURES_REQUIRED shared_data)

# Long runs (label "long", not in the default `scripts/test.sh`; run with `scripts/test.sh -L long`):
# the full-scale load runs of BENCHMARKS.md "Service under load" (about 12 minutes on 2 cores), written
# into the build tree (the committed chart is redrawn only by running scripts/load_test.sh by hand).
add_test(NAME load_full_scale
         COMMAND ${CMAKE_COMMAND} -E env BUILD=${CMAKE_BINARY_DIR} OUT=${CMAKE_BINARY_DIR}/load-full
                 PLOT=${CMAKE_BINARY_DIR}/load-full/load_concurrency.svg CACHE=${ESSGRAPH_TEST_DATA_DIR}/load-full-cache
                 ${PROJECT_SOURCE_DIR}/scripts/load_test.sh)
set_tests_properties(load_full_scale PROPERTIES LABELS "long;load" TIMEOUT 3600 RUN_SERIAL TRUE)

# The image run as a container with podman (long: builds localhost/essgraph:0.1.0 through scripts/image.sh
# when it is missing, tens of minutes; then a few minutes): HEALTHCHECK healthy, a clip through the
# published port, the metrics endpoint, SIGTERM draining two streams. Skipped (77) without podman.
add_test(NAME container_run
         COMMAND ${ESSGRAPH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/container_test.py --repo ${CMAKE_SOURCE_DIR}
                 --build-dir ${CMAKE_BINARY_DIR} --client $<TARGET_FILE:essgraph-client>
                 --load $<TARGET_FILE:essgraph-load>)
set_tests_properties(container_run PROPERTIES LABELS "long;deploy" SKIP_RETURN_CODE 77 TIMEOUT 7200 RUN_SERIAL TRUE)

# Every tracked C++ source matches .clang-format (scripts/format.sh rewrites them; --check only reads).
# The preview page in headless Chromium (tests/web/preview_test.sh, web/test/preview_test.mjs).
if(ESSGRAPH_BUILD_WEB)
  add_test(NAME web_preview
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/web/preview_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                   ${ESSGRAPH_TEST_DATA_DIR}/builtin_default.esg ${ESSGRAPH_TEST_DATA_DIR}/web-preview)
  # RUN_SERIAL: Chromium's software GL takes both cores (see glb_export).
  set_tests_properties(web_preview PROPERTIES LABELS web FIXTURES_REQUIRED shared_data TIMEOUT 600 RUN_SERIAL TRUE)
endif()

add_test(NAME format_check COMMAND ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
set_tests_properties(format_check PROPERTIES LABELS format)
