# essgraph-server: core + the wire contract + the codec. Service logic is a library so that the
# end-to-end tests run a real server in-process.
find_package(prometheus-cpp CONFIG REQUIRED)
add_library(essgraph_server_lib STATIC registry.cpp synth_session.cpp grpc_service.cpp server.cpp plan_pool.cpp ticker.cpp
                                       auth.cpp metrics.cpp)
add_library(essgraph::server ALIAS essgraph_server_lib)
target_include_directories(essgraph_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(essgraph_server_lib
  PUBLIC essgraph::core essgraph::proto essgraph::codec gRPC::grpc++ gRPC::grpc++_reflection spdlog::spdlog
         prometheus-cpp::core prometheus-cpp::pull
  PRIVATE nlohmann_json::nlohmann_json essgraph_warnings)

# grpc.reflection.v1 (reflection_v1.h): gRPC 1.51 serves only v1alpha, so the v1 service is ours, on
# stubs generated from grpc-proto's v1 reflection.proto. The v1alpha messages that libgrpc++_reflection
# carries are another package and file, so the two never clash in the descriptor pool.
essgraph_grpc_proto_library(essgraph_reflection_v1_proto grpc/reflection/v1/reflection.proto)
target_sources(essgraph_server_lib PRIVATE reflection_v1.cpp)
target_link_libraries(essgraph_server_lib PUBLIC essgraph_reflection_v1_proto)

add_executable(essgraph-server main.cpp)
target_link_libraries(essgraph-server PRIVATE essgraph::server CLI11::CLI11 essgraph_warnings)
