# The service's wire contract (essgraph::proto: generated Protobuf + gRPC C++) and the Draco frame codec
# (essgraph::codec: depends on Draco and the header-only essgraph::base only, so the thin client can use it
# without core or protobuf).
# How these packages are found on Debian bookworm: ../../shared/TOOLCHAIN.md.

# GLOBAL: the imported targets (protobuf::libprotobuf, protobuf::protoc, gRPC::grpc++,
# gRPC::grpc_cpp_plugin, draco::draco) are visible in sibling directories too (server/, client/, tests/,
# bench/), which link these libraries and may run protobuf_generate themselves.
find_package(Protobuf 3.21 REQUIRED GLOBAL)   # MODULE mode: Debian ships no protobuf CMake config
find_package(gRPC 1.51 CONFIG REQUIRED GLOBAL) # needs protobuf-compiler-grpc for the plugin targets
find_package(draco CONFIG REQUIRED GLOBAL)

# --- essgraph::proto -------------------------------------------------------------------------------
# Generated into ${CMAKE_CURRENT_BINARY_DIR}/gen/essgraph/v1/essgraph{.pb,.grpc.pb}.{h,cc}; include as
# "essgraph/v1/essgraph.pb.h" and "essgraph/v1/essgraph.grpc.pb.h".
set(ESSGRAPH_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${ESSGRAPH_PROTO_GEN_DIR})

add_library(essgraph_proto STATIC ${CMAKE_CURRENT_SOURCE_DIR}/essgraph/v1/essgraph.proto)
add_library(essgraph::proto ALIAS essgraph_proto)
protobuf_generate(TARGET essgraph_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${ESSGRAPH_PROTO_GEN_DIR})
protobuf_generate(TARGET essgraph_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${ESSGRAPH_PROTO_GEN_DIR})
target_include_directories(essgraph_proto PUBLIC $<BUILD_INTERFACE:${ESSGRAPH_PROTO_GEN_DIR}>)
target_link_libraries(essgraph_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not held to the project's warning flags.
set_target_properties(essgraph_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- essgraph::codec -------------------------------------------------------------------------------
# Include as "codec/frame_codec.h".
add_library(essgraph_codec STATIC ${CMAKE_CURRENT_SOURCE_DIR}/codec/frame_codec.cpp)
add_library(essgraph::codec ALIAS essgraph_codec)
target_include_directories(essgraph_codec PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(essgraph_codec PUBLIC essgraph::base PRIVATE draco::draco essgraph_warnings)
target_compile_features(essgraph_codec PUBLIC cxx_std_20)
set_target_properties(essgraph_codec PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- C++ stubs of gRPC's own services --------------------------------------------------------------
# grpc-proto (Debian package, listed in scripts/packages.txt) ships the .proto files of gRPC's standard
# services (health, reflection v1 and v1alpha) but no generated C++ for them.
find_path(ESSGRAPH_GRPC_PROTO_DIR grpc/health/v1/health.proto
          HINTS /usr/share/grpc-proto /usr/include /usr/local/share/grpc-proto
          DOC "Folder holding grpc/health/v1/health.proto (Debian: grpc-proto)")
if(NOT ESSGRAPH_GRPC_PROTO_DIR)
  message(FATAL_ERROR "grpc/health/v1/health.proto not found: install the Debian package grpc-proto "
                      "or set ESSGRAPH_GRPC_PROTO_DIR")
endif()

# essgraph_grpc_proto_library(TARGET PROTO): a static library TARGET with the Protobuf + gRPC C++ of
# ${ESSGRAPH_GRPC_PROTO_DIR}/PROTO (e.g. grpc/health/v1/health.proto), generated into the calling
# folder's ${CMAKE_CURRENT_BINARY_DIR}/gen; include as "grpc/health/v1/health{.pb,.grpc.pb}.h".
# protoc is run directly: CMake 3.25's protobuf_generate names its outputs relative to the current
# source folder, which breaks for a .proto outside the source tree.
function(essgraph_grpc_proto_library target proto)
  if(NOT EXISTS ${ESSGRAPH_GRPC_PROTO_DIR}/${proto})
    message(FATAL_ERROR "${ESSGRAPH_GRPC_PROTO_DIR}/${proto} not found (Debian package grpc-proto)")
  endif()
  set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
  get_filename_component(rel_dir ${proto} DIRECTORY)
  get_filename_component(stem ${proto} NAME_WE)
  set(out ${gen_dir}/${rel_dir}/${stem})
  file(MAKE_DIRECTORY ${gen_dir})
  add_custom_command(
    OUTPUT ${out}.pb.h ${out}.pb.cc ${out}.grpc.pb.h ${out}.grpc.pb.cc
    COMMAND protobuf::protoc --cpp_out=${gen_dir} --grpc_out=${gen_dir}
            "--plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
            -I ${ESSGRAPH_GRPC_PROTO_DIR} ${ESSGRAPH_GRPC_PROTO_DIR}/${proto}
    DEPENDS ${ESSGRAPH_GRPC_PROTO_DIR}/${proto} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "Generating the C++ stubs of ${proto}"
    VERBATIM)
  add_library(${target} STATIC ${out}.pb.cc ${out}.grpc.pb.cc)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${gen_dir}>)
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf gRPC::grpc++)
endfunction()
