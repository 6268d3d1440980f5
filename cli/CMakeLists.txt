# essgraph: the offline tool (datasets, graphs, clips, pictures). The software rasteriser and the PNG
# writer (render.cpp, zlib) live here: only this tool draws pictures, so core does not depend on zlib.
add_executable(essgraph main.cpp dataset_commands.cpp graph_commands.cpp synth_commands.cpp render.cpp)
# essgraph_glb (client/): the glTF export, the same code essgraph-client writes clip.glb with.
target_link_libraries(essgraph PRIVATE essgraph::core essgraph_glb CLI11::CLI11 nlohmann_json::nlohmann_json ZLIB::ZLIB
                      essgraph_warnings)
