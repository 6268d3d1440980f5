# essgraph-client: the thin client of the synthesis service (issue 5, item 4).
#
# THIN BY DESIGN: it links the wire contract (essgraph::proto), the Draco frame codec (essgraph::codec),
# the constraint-file parser (essgraph::constraint_json, nlohmann_json only), gRPC, nlohmann_json and
# CLI11, and NEVER essgraph::core (no Eigen, no OpenMesh, no method code). It includes no header of
# core/include/essgraph: the "essgraph/..." headers it sees are the generated
# "essgraph/v1/essgraph{.pb,.grpc.pb}.h" and "essgraph/constraint_json/constraint_json.h". Do not add essgraph::core below; the check at the end of this
# file fails the configure if anything drags it in.

# --- essgraph_glb ----------------------------------------------------------------------------------
# The glTF 2.0 export of a clip (glb_writer.h): used by essgraph-client (synth/drive --format glb) and by
# the offline essgraph (cli/, synth --format glb), one copy for both. Thin: essgraph::base, Draco (as the
# codec) and tinygltf, whose implementation is compiled in from Debian's header (tinygltf_impl.cpp), so
# no libtinygltf.so is loaded at run time. Its definitions are PUBLIC: every file that includes tiny_gltf.h
# (the tests read .glb files back with it) must see the declarations it was built with. TINYGLTF_ENABLE_DRACO
# makes tinygltf's reader decode KHR_draco_mesh_compression (its writer never needs it).
find_path(ESSGRAPH_TINYGLTF_INCLUDE_DIR tiny_gltf.h DOC "Folder of tiny_gltf.h (Debian: libtinygltf-dev)")
if(NOT ESSGRAPH_TINYGLTF_INCLUDE_DIR)
  message(FATAL_ERROR "tiny_gltf.h not found: install the Debian package libtinygltf-dev (scripts/packages.txt)")
endif()
add_library(essgraph_glb STATIC ${CMAKE_CURRENT_SOURCE_DIR}/glb_writer.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tinygltf_impl.cpp)
target_include_directories(essgraph_glb PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_include_directories(essgraph_glb SYSTEM PUBLIC ${ESSGRAPH_TINYGLTF_INCLUDE_DIR})
target_compile_definitions(essgraph_glb PUBLIC TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE
                                               TINYGLTF_NO_EXTERNAL_IMAGE TINYGLTF_ENABLE_DRACO)
target_link_libraries(essgraph_glb PUBLIC essgraph::base nlohmann_json::nlohmann_json draco::draco
                      PRIVATE essgraph_warnings)
target_compile_features(essgraph_glb PUBLIC cxx_std_20)
# tinygltf's own code is not held to the project's warning flags.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/tinygltf_impl.cpp PROPERTIES COMPILE_OPTIONS "-w")

# The sanitizer tree (ESSGRAPH_SANITIZE) builds only essgraph_glb of this folder: the offline essgraph links it.
if(ESSGRAPH_SANITIZE)
  return()
endif()

# --- grpc.health.v1 stubs ----------------------------------------------------------------------------
# Neither libgrpc++-dev nor grpc-proto ships generated C++ for the health service (the server side uses
# grpc::EnableDefaultHealthCheckService, which carries its own upb copy), so the client generates them
# from grpc-proto's health.proto (essgraph_grpc_proto_library, proto/CMakeLists.txt). Kept in its own
# small target so nothing else links two copies of the descriptor by accident.
essgraph_grpc_proto_library(essgraph_client_health grpc/health/v1/health.proto)

# --- essgraph_client_common ----------------------------------------------------------------------------
# What essgraph-client and essgraph-load share: status names, channel helpers (client_common), the
# README's constraint files parsed into requests (constraint_json), frame placement and files
# (frame_output), and the pieces of live and steered streams: plan updates (live_plan), drive scripts
# (drive_script), steering geometry (steer_geometry), continuity at takeovers (continuity). Thin like
# both tools; tests/client links it for the unit tests of these pieces.
add_library(essgraph_client_common STATIC ${CMAKE_CURRENT_SOURCE_DIR}/client_common.cpp
                                          ${CMAKE_CURRENT_SOURCE_DIR}/constraint_json.cpp
                                          ${CMAKE_CURRENT_SOURCE_DIR}/frame_output.cpp
                                          ${CMAKE_CURRENT_SOURCE_DIR}/live_plan.cpp
                                          ${CMAKE_CURRENT_SOURCE_DIR}/drive_script.cpp
                                          ${CMAKE_CURRENT_SOURCE_DIR}/steer_geometry.cpp
                                          ${CMAKE_CURRENT_SOURCE_DIR}/continuity.cpp)
target_include_directories(essgraph_client_common PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(essgraph_client_common PUBLIC essgraph::base essgraph::proto gRPC::grpc++
                      nlohmann_json::nlohmann_json
                      PRIVATE essgraph::constraint_json CLI11::CLI11 essgraph_warnings)
target_compile_features(essgraph_client_common PUBLIC cxx_std_20)

# --- essgraph-client ---------------------------------------------------------------------------------
add_executable(essgraph-client client_main.cpp info_commands.cpp synth_command.cpp synth_report.cpp
                               frame_sink.cpp drive_command.cpp)
# NEVER essgraph::core here (see the top of this file).
target_link_libraries(essgraph-client PRIVATE essgraph_client_common essgraph_glb essgraph::proto essgraph::codec essgraph_client_health
                      gRPC::grpc++ nlohmann_json::nlohmann_json CLI11::CLI11 essgraph_warnings)
target_compile_features(essgraph-client PRIVATE cxx_std_20)

# --- essgraph-load -----------------------------------------------------------------------------------
# The load generator (issue 6): C concurrent Synthesize streams over K connections, callback API. Same
# thin rule: proto + codec (--decode) + gRPC + nlohmann_json + CLI11, never essgraph::core.
add_executable(essgraph-load load_main.cpp load_options.cpp load_runner.cpp load_report.cpp)
target_link_libraries(essgraph-load PRIVATE essgraph_client_common essgraph::proto essgraph::codec gRPC::grpc++
                      nlohmann_json::nlohmann_json CLI11::CLI11 essgraph_warnings)
target_compile_features(essgraph-load PRIVATE cxx_std_20)

# --- essgraph-web ------------------------------------------------------------------------------------
# The preview page and gRPC-Web for browsers (civetweb, from Debian as a dependency of prometheus-cpp):
# thin like the others, proto + gRPC only; it serves <build>/preview (web/CMakeLists.txt) by default.
if(ESSGRAPH_BUILD_WEB)
  find_package(civetweb CONFIG REQUIRED)
  add_executable(essgraph-web web_gateway.cpp)
  target_link_libraries(essgraph-web PRIVATE essgraph_client_common essgraph::proto gRPC::grpc++ civetweb::civetweb
                        spdlog::spdlog CLI11::CLI11 essgraph_warnings)
  target_compile_definitions(essgraph-web PRIVATE ESSGRAPH_WEB_DEFAULT_DIR="${ESSGRAPH_WEB_OUT}")
  add_dependencies(essgraph-web essgraph_web_page)
  target_compile_features(essgraph-web PRIVATE cxx_std_20)
endif()

# Guard: fail the configure if core ever reaches a client tool's direct link line.
set(_essgraph_thin_targets essgraph_client_common essgraph_glb essgraph-client essgraph-load)
if(ESSGRAPH_BUILD_WEB)
  list(APPEND _essgraph_thin_targets essgraph-web)
endif()
foreach(_target IN LISTS _essgraph_thin_targets)
  get_target_property(_essgraph_client_libs ${_target} LINK_LIBRARIES)
  foreach(_lib IN LISTS _essgraph_client_libs)
    if(_lib MATCHES "essgraph(::|_)core")
      message(FATAL_ERROR "${_target} must not link essgraph core (found ${_lib})")
    endif()
  endforeach()
endforeach()
