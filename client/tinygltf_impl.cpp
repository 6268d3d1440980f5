// The one translation unit that compiles tinygltf's implementation (Debian's libtinygltf-dev header),
// so essgraph_glb carries its own copy instead of loading Debian's libtinygltf.so at run time (no new
// runtime library for the image). JSON is Debian's nlohmann_json (the header includes
// <nlohmann/json.hpp>); images are never read or written, so stb is left out by the TINYGLTF_NO_STB_*
// definitions that essgraph_glb makes PUBLIC (every includer of tiny_gltf.h sees the same declarations).
// TINYGLTF_ENABLE_DRACO (also PUBLIC) lets the reader, which the tests use, decode Draco primitives.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
