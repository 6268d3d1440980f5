// libFuzzer harness: dataset manifests through LoadManifest, the input being the manifest's JSON. The
// manifest sits in a folder made once per process with frames for it to name (Sandbox below): mesh frames
// in OBJ, OFF and PLY of one topology and a frame of another topology, so that mutations reach the fields,
// the frame ranges, the folder and glob listing, the natural order and the topology checks. Every input
// must end in a dataset or a Status.
//
// Skipped inputs: those naming a path outside the folder (absolute, or with ".."), which the loader would
// follow anywhere on the machine (/dev/zero, /proc) and which test the machine, not the parser; and those
// with a BVH clip, each of which generates a body around its skeleton (5 s under ASan + UBSan: a fuzzer
// at 0.2 inputs per second). BVH text is the bvh_text harness's.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "essgraph/data/dataset_loader.h"

namespace {

namespace fs = std::filesystem;

void Write(const fs::path& path, std::string_view text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

/// The folder the manifests are read from, with what they may name.
const fs::path& Sandbox() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("essgraph-fuzz-manifest-" + std::to_string(::getpid()));
    fs::remove_all(d);
    static const fs::path* const remove_at_exit = new fs::path(d);  // outlives the static destructors
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(*remove_at_exit, ec);
    });
    // A tetrahedron in three formats and three poses (one topology), then a triangle.
    Write(d / "walk/1.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
    Write(d / "walk/2.off", "OFF\n4 4 0\n0.1 0 0\n1.1 0 0\n0.1 1 0\n0.1 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
    Write(d / "walk/10.ply",
          "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
          "0.2 0 0\n1.2 0 0\n0.2 1 0\n0.2 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
    Write(d / "other/1.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    return d;
  }();
  return dir;
}

/// A clip the loader would read as BVH (a string "bvh" field).
bool HasBvhClip(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("clips") || !j["clips"].is_array()) return false;
  for (const auto& c : j["clips"])
    if (c.is_object() && c.contains("bvh") && c["bvh"].is_string() && !c["bvh"].get_ref<const std::string&>().empty())
      return true;
  return false;
}

/// A string anywhere in the JSON that names a path outside the sandbox.
bool LeavesSandbox(const nlohmann::json& j) {
  if (j.is_string()) {
    const std::string& s = j.get_ref<const std::string&>();
    return (!s.empty() && s[0] == '/') || s.find("..") != std::string::npos;
  }
  if (j.is_structured())
    for (const auto& v : j)
      if (LeavesSandbox(v)) return true;
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // The loader parses with nlohmann::json::parse too: what does not parse here does not there.
  const nlohmann::json parsed = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!parsed.is_discarded() && (LeavesSandbox(parsed) || HasBvhClip(parsed))) return 0;
  const fs::path manifest = Sandbox() / "manifest.json";
  Write(manifest, text);
  (void)essgraph::LoadManifest(manifest);
  return 0;
}
