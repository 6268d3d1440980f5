// glTF 2.0 binary export of a clip (`--format glb` of essgraph-client synth / drive and essgraph synth):
// one `.glb` per clip, written with tinygltf (compiled in from Debian's header, tinygltf_impl.cpp).
//
// Layout (docs/client_guide.md "glTF export" says why):
// - one material, a root node "clip" and one child node per frame, each with its own mesh (the frame's
//   world positions and per-vertex normals, one triangle primitive);
// - one animation "clip": per frame node a STEP `scale` channel that is 1 while its frame shows
//   ([k / fps, (k + 1) / fps)) and 0 otherwise, over one shared array of frame times, so exactly one
//   frame is visible at any time and the clip lasts frames / fps seconds; without the animation only
//   frame 0 shows (the other nodes' rest scale is 0);
// - Compression::kDraco (the default): every primitive is KHR_draco_mesh_compression (positions 14 bits
//   per frame over its bounding box, normals 10 bits, edgebreaker at speed 0), the extension required,
//   no uncompressed fallback; the accessors carry the decoded counts and the decoded positions' min/max.
//   Compression::kNone: plain glTF, float32 POSITION and NORMAL per frame and ONE index accessor shared
//   by every frame (no extension; what a validator can check byte by byte).
//
// Thin: depends on essgraph::base, Draco and tinygltf (with Debian's nlohmann_json), never on core, so
// essgraph-client and essgraph link the same copy (target essgraph_glb).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph::glb {

/// The file a clip is written to in its output folder (by both tools).
inline constexpr const char* kClipFileName = "clip.glb";

enum class Compression { kDraco, kNone };

/// "draco" / "none".
const char* CompressionName(Compression c);
/// The inverse of CompressionName; INVALID_ARGUMENT for anything else.
StatusOr<Compression> ParseCompression(const std::string& name);

struct GlbOptions {
  Compression compression = Compression::kDraco;
  int position_bits = 14;  ///< Draco quantisation of positions (1..30), over each frame's bounding box
  int normal_bits = 10;    ///< Draco quantisation of normals (octahedral, 1..30)
  int encode_speed = 0;    ///< Draco encoder speed 0 (smallest files) .. 10 (fastest)
};

/// What Finish wrote, for report.json.
struct GlbFigures {
  Compression compression = Compression::kDraco;
  std::uint32_t frames = 0, vertices = 0, triangles = 0;
  double fps = 0;
  std::uint64_t bytes = 0;           ///< the whole .glb
  std::uint64_t geometry_bytes = 0;  ///< Draco buffers, or the raw positions + normals + indices
  std::uint64_t json_bytes = 0;      ///< the glTF JSON chunk
  /// Draco: the largest per-axis position error the quantisation allows over the frames
  /// (range / (2^bits - 1) / 2, range = the frame's largest bounding-box extent); kNone: 0 (exact).
  double position_error_bound_m = 0;
  double encode_ms = 0;  ///< time spent in AddFrame and Finish (normals, compression, container)
};

/// report.json's "glb" object: file, compression, bytes, geometry_bytes, json_bytes, frames, vertices,
/// triangles, fps, position_bits (Draco) or null, position_error_bound_m, encode_ms.
nlohmann::json FiguresJson(const GlbFigures& f, const GlbOptions& opt, const std::string& file);

/// Accumulates a clip frame by frame (only the compressed frames are kept), then makes the .glb bytes.
class ClipWriter {
 public:
  /// `triangles`: 3 indices per triangle, counter-clockwise seen from outside, each < vertex_count.
  /// INVALID_ARGUMENT for an empty or malformed topology, fps <= 0 or out-of-range options.
  static StatusOr<ClipWriter> Create(std::uint32_t vertex_count, std::span<const std::uint32_t> triangles, double fps,
                                     GlbOptions opt = {});

  ClipWriter(ClipWriter&&) noexcept;
  ClipWriter& operator=(ClipWriter&&) noexcept;
  ~ClipWriter();

  /// The next frame's positions (metres, world space, row-major x y z per vertex, 3 * vertex_count
  /// floats, all finite). INVALID_ARGUMENT otherwise; INTERNAL if Draco fails.
  Status AddFrame(std::span<const float> xyz);

  std::uint32_t frames() const;

  /// The .glb bytes of every frame added (FAILED_PRECONDITION without any). The writer is spent after.
  StatusOr<std::string> Finish();

  /// Filled by Finish.
  const GlbFigures& figures() const;
  const GlbOptions& options() const;

 private:
  struct State;
  explicit ClipWriter(std::unique_ptr<State> s);
  std::unique_ptr<State> s_;
};

/// Area-weighted per-vertex normals of a frame (unit length; (0, 1, 0) where every adjacent triangle is
/// degenerate), row-major like `xyz`.
std::vector<float> VertexNormals(std::span<const float> xyz, std::span<const std::uint32_t> triangles);

}  // namespace essgraph::glb
