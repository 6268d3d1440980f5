// The compact binary form of a loaded dataset (".esd"), so that a restart never re-parses text.
//
// A chunk file (see core/src/util/chunk_file.h) with magic "ESGDSET1", version kDatasetFileVersion, and chunks:
//   "META": JSON: {"name", "source", "source_units", "source_up",
//                  "clips": [{"name", "fps", "labels", "cyclic", "frames"}]}
//   "TOPO": u32 num_vertices, u32 num_triangles, num_triangles * 3 u32 vertex indices
//   "POSN": float32 positions of every clip, in clip order, frame-major (#frames * #V * 3)
// A bad magic, an unknown version, a short file or a checksum mismatch is refused with DATA_LOSS,
// never half-read. Unknown chunks are ignored (forward compatibility).
#pragma once

#include <cstdint>
#include <filesystem>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"

namespace essgraph {

inline constexpr std::uint32_t kDatasetFileVersion = 1;

Status WriteDatasetFile(const Dataset& ds, const std::filesystem::path& path);
StatusOr<Dataset> ReadDatasetFile(const std::filesystem::path& path);
/// Serialises to the file's bytes / parses them (what the two functions above write and read).
std::vector<std::uint8_t> EncodeDataset(const Dataset& ds);
StatusOr<Dataset> DecodeDataset(std::span<const std::uint8_t> bytes, const std::string& source_name);

}  // namespace essgraph
