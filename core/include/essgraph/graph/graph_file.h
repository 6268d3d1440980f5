// The file of a built essential graph (".esg"; the graph itself: built_graph.h).
//
// The file is a chunk file (core/src/util/chunk_file.h) with magic "ESGGRAPH", version kGraphFileVersion:
//   "META": JSON: {"dataset": name, "dataset_source": spec, "dataset_hash": 16 hex digits, "params": {"l_min", "l_max",
//           "alpha", "alpha_relative", "distance_scale"}, "clip_frames": [...], "method",
//           "timings_s": {...}, "stats": {...}, "baseline": {...},
//           "baseline_comparison": {"common_pairs", "cost_ratio", "essential_mean_cost" (written when
//           common_pairs > 0; a file without it reads as unknown)}}
//   "EDGE": per essential edge (sorted by u, v), 24 bytes: u32 u, u32 v, f32 cost, u8 kind
//           (1 original, 2 transition), u8 l_src, u8 l_dst, u8 0, u32 warp_begin, u32 warp_len
//   "WARP": u8 pairs (p, q): warp step k of an edge is (u + p, v - l_dst + 1 + q)
//   "DIST": N * N f32 all-pairs shortest distances (row-major, +inf unreachable)
//   "NEXT": N * N u32 first hops (0xffffffff: none)
// Written atomically; a truncated or corrupt file is refused (DATA_LOSS); a file built from another
// dataset or other parameters is refused as stale (FAILED_PRECONDITION) by CheckGraphMatches.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/graph/built_graph.h"

namespace essgraph {

inline constexpr std::uint32_t kGraphFileVersion = 1;

Status WriteGraphFile(const BuiltGraph& g, const std::filesystem::path& path);
StatusOr<BuiltGraph> ReadGraphFile(const std::filesystem::path& path);
std::vector<std::uint8_t> EncodeGraph(const BuiltGraph& g);
StatusOr<BuiltGraph> DecodeGraph(std::span<const std::uint8_t> bytes, const std::string& name);

}  // namespace essgraph
