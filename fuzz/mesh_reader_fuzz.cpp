// libFuzzer harness: the mesh readers (OBJ and OFF: own parsers; PLY: the header check, then OpenMesh)
// through ReadMeshFile. The first byte picks the format; the rest is the file. Every input must end in
// a mesh or a Status: a crash, a sanitizer report, an exception or a large allocation is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "essgraph/data/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const kExtensions[] = {".obj", ".off", ".ply"};
  static const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::filesystem::path path = dir / ("essgraph-fuzz-" + std::to_string(::getpid()) + kExtensions[data[0] % 3]);
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  (void)essgraph::ReadMeshFile(path);
  return 0;
}
