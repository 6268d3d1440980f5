# essgraph::constraint_json: the one parser of the README's constraint files (path and poses JSON) into
# plain values. It sits beside core because it is the format core reads, and is a target of its own,
# with nlohmann_json and the header-only essgraph::base (Status) as its only dependencies, because the thin clients (client/) parse the same files
# and must never link essgraph::core. Core turns its values into PathConstraint / PoseConstraint, the
# clients into essgraph.v1 request messages.
add_library(essgraph_constraint_json STATIC src/constraint_json.cpp)
add_library(essgraph::constraint_json ALIAS essgraph_constraint_json)
target_include_directories(essgraph_constraint_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(essgraph_constraint_json PUBLIC essgraph::base PRIVATE nlohmann_json::nlohmann_json essgraph_warnings)
target_compile_features(essgraph_constraint_json PUBLIC cxx_std_20)
set_target_properties(essgraph_constraint_json PROPERTIES POSITION_INDEPENDENT_CODE ON)
