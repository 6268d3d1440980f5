# essgraph-server: core + the wire contract + the codec. Service logic is a library so that the
# end-to-end tests run a real server in-process.
add_library(essgraph_server_lib STATIC registry.cpp synth_session.cpp grpc_service.cpp server.cpp plan_pool.cpp ticker.cpp)
add_library(essgraph::server ALIAS essgraph_server_lib)
target_include_directories(essgraph_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(essgraph_server_lib
  PUBLIC essgraph::core essgraph::proto essgraph::codec gRPC::grpc++ gRPC::grpc++_reflection spdlog::spdlog
  PRIVATE nlohmann_json::nlohmann_json essgraph_warnings)

add_executable(essgraph-server main.cpp)
target_link_libraries(essgraph-server PRIVATE essgraph::server CLI11::CLI11 essgraph_warnings)
