// Draco encoding of one frame's vertex positions for the wire (essgraph.v1.Frame.draco).
//
// Depends on Draco only (not on essgraph core, not on protobuf), so the thin client can link it.
//
// Two encodings:
// - kSequentialPointCloud (the service sends it on request): the positions as a Draco point
//   cloud with the sequential encoding and difference prediction. Vertex order is preserved exactly, so
//   the topology is sent once (essgraph.v1.Header.triangles) and every frame carries positions only.
// - kEdgebreaker: the positions plus the triangles as a Draco mesh with edgebreaker connectivity
//   compression and parallelogram prediction. Smaller, but edgebreaker REORDERS the vertices (every
//   slot moves, and non-manifold vertices may be split) and the stream holds no permutation, so a
//   decoder cannot map the decoded vertices back to the topology's order from the stream: DecodePositions
//   refuses such a stream, DecodeMeshUnordered returns the mesh in Draco's own order. For size/speed
//   comparison only. (Observed, tests/codec EdgebreakerOrderDependsOnlyOnConnectivity: with Draco 1.5.5
//   the permutation is a function of the connectivity and the speed options, not of the positions, so
//   it could be derived once per topology by encoding a reference frame; nothing here relies on that,
//   since it would tie every decoder to the encoder's exact Draco version and re-send the connectivity
//   in every frame.)
// - kTemporalGrid (the service's default): positions on ONE fixed integer grid per stream,
//   q = round(x / step) (int32, origin 0; the step comes with the stream, essgraph.v1.Header.grid_step_m),
//   sent as keyframes (q itself) and delta frames (q_t - q_{t-1}, or q_t - 2 q_{t-1} + q_{t-2} when that
//   encodes smaller), each as a Draco sequential point cloud with one 3-component INT32 GENERIC attribute,
//   no quantisation (lossless), Draco's difference prediction along vertex order. See "Temporal grid" below.
// Not offered: Draco's sequential MESH encoding (with compress_connectivity its 1.5.5 streams are
// rejected by its own decoder; without it, it is the point cloud plus uncompressed triangles).
//
// Error bound (sequential and edgebreaker alike): Draco quantises all three axes over one cube whose
// side is the largest extent of the frame's bounding box, `range`, into 2^bits - 1 steps, and rounds to
// the nearest step, so |decoded - input| <= range / (2 (2^bits - 1)) per coordinate, plus float32
// rounding. MaxQuantisationError() returns the documented, looser bound range / 2^bits.
//
// Determinism: the same positions and options give the same bytes (Draco is deterministic), and the
// same bytes decode to bit-identical floats.
//
// Thread safety: every function is re-entrant; nothing is shared between calls.
//
// Sizes and times: BENCHMARKS.md, "Frame codec" (bench/codec_bench for single frames, bench/stream_codec_bench
// for the temporal grid over a real stream). glibc's mallopt thresholds (TOOLCHAIN.md) make no measurable
// difference at these frame sizes (ESSGRAPH_BENCH_MALLOPT=1 in the benchmark), so the codec does not set them.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph::codec {

// Errors are essgraph::Status (essgraph/base/status.h): INVALID_ARGUMENT for bad input to an encoder or a
// bad expectation, INTERNAL when Draco fails to encode valid input (a bug), DATA_LOSS when the bytes are
// not a valid stream of the expected kind or size.

enum class FrameEncoding : int {
  kSequentialPointCloud = 1,  ///< order-preserving; matches essgraph.v1 FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD
  kEdgebreaker = 2,           ///< reorders vertices; matches FRAME_ENCODING_EDGEBREAKER
  kTemporalGrid = 3,          ///< keyframes + deltas on a fixed grid; matches FRAME_ENCODING_TEMPORAL_GRID
};

inline constexpr int kDefaultQuantisationBits = 14;
inline constexpr int kMinQuantisationBits = 1;
inline constexpr int kMaxQuantisationBits = 30;

struct EncodeOptions {
  int quantization_bits = kDefaultQuantisationBits;  ///< per coordinate, kMin..kMaxQuantisationBits
  /// Draco's speed knobs, 0 (best compression) .. 10 (fastest); 5 is Draco's default. For the
  /// sequential point cloud they only select the entropy coder's effort (measured in BENCHMARKS.md).
  int encoding_speed = 5;
  int decoding_speed = 5;
};

struct EncodedFrame {
  std::vector<std::uint8_t> bytes;
};

/// Encodes `num_vertices` positions (`xyz`: num_vertices * 3 floats, row-major x, y, z) as an
/// order-preserving Draco point cloud. INVALID_ARGUMENT for 0 vertices, a size mismatch, a non-finite
/// coordinate or bits out of range. `out` is overwritten (its capacity is reused).
Status EncodePositions(std::span<const float> xyz, std::uint32_t num_vertices, const EncodeOptions& options,
                       EncodedFrame* out);

/// Encodes positions plus triangles (`triangles`: 3 vertex indices each) as a Draco edgebreaker mesh.
/// Comparison only: see the file comment (vertex order is lost).
Status EncodeMeshEdgebreaker(std::span<const float> xyz, std::uint32_t num_vertices,
                             std::span<const std::uint32_t> triangles, const EncodeOptions& options, EncodedFrame* out);

/// Decodes an order-preserving point-cloud stream of exactly `expected_vertices` positions into `xyz`
/// (resized to expected_vertices * 3, row-major). DATA_LOSS, with a message saying what is wrong, for
/// empty, truncated or garbage bytes, a stream that does not preserve vertex order (edgebreaker mesh,
/// kd-tree point cloud; see InspectStream), a stream without a 3-component
/// position attribute, a vertex count other than expected, or non-finite decoded values. Never crashes
/// on any input (fuzzed in tests/codec). `xyz` is unspecified after an error.
Status DecodePositions(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices, std::vector<float>* xyz);

/// What a stream's 11-byte Draco header says (nothing else is decoded).
struct StreamInfo {
  int version_major = 0, version_minor = 0;  ///< Draco bitstream version (2.3 point clouds, 2.2 meshes)
  bool is_mesh = false;                      ///< triangular mesh (else point cloud)
  int method = 0;                            ///< Draco's encoder method (sequential 0; kd-tree / edgebreaker 1)
  /// Decoded points come out in the encoder's input order: a sequential point cloud. (Kd-tree point
  /// clouds and edgebreaker meshes reorder; sequential meshes are not produced here.)
  bool order_preserving = false;
  std::uint16_t flags = 0;       ///< Draco header flags (0x8000: metadata; never set by this encoder)
  std::int64_t num_points = -1;  ///< sequential point clouds without metadata: the point count; else -1
};
/// DATA_LOSS if the bytes do not start with a Draco header of a known geometry kind.
///
/// Why DecodePositions reads this first: Draco sizes its buffers from counts in the stream, and a
/// corrupted point count makes it allocate (and touch) gigabytes before it notices the stream is too
/// short; checking the count against the expected vertex count bounds every allocation by
/// expected_vertices x (at most 255 components x 8 bytes).
Status InspectStream(std::span<const std::uint8_t> bytes, StreamInfo* info);

/// Decodes any Draco mesh or point-cloud stream into positions and triangles IN DRACO'S ORDER (for a
/// point cloud, `triangles` is left empty). For measuring edgebreaker; never use it to rebuild frames
/// of a dataset's topology. Trusted input only (bytes this process encoded): unlike DecodePositions it
/// has no expected size to bound Draco's allocations by.
Status DecodeMeshUnordered(std::span<const std::uint8_t> bytes, std::vector<float>* xyz,
                           std::vector<std::uint32_t>* triangles);

/// Largest extent of the bounding box of `xyz` (max over axes of max - min), the `range` Draco
/// quantises over. 0 for empty input.
double QuantisationRange(std::span<const float> xyz);

/// The documented error bound per coordinate: range / 2^bits (the actual error is about half of it).
double MaxQuantisationError(double range, int bits);

// ----- Temporal grid (kTemporalGrid) ---------------------------------------------------------------
//
// Why: frames of a stream are strongly correlated in time, and the stream is reliable and ordered
// (gRPC), so a frame can be sent as its difference to the previous one. Doing that on ONE integer grid
// (instead of residuals of floats) makes decoding exact integer arithmetic: the receiver holds exactly
// the encoder's q, so errors never accumulate along a chain of deltas, and the error of every frame is
// the rounding to the grid alone, |x - q step| <= step / 2 per coordinate (plus float32 rounding of
// q step).
//
// The grid: step = (largest single-frame bounding-box extent over the dataset) / 2^bits (GridStep),
// so bits mean about what they mean for the sequential encoding (whose per-frame cube has side `range`),
// while the grid is the same for every frame: a still vertex has the same q in every frame, which is
// what makes deltas small. |q| <= kMaxGridValue (2^28 - 1): then a second-order residual, |r| <= 4 |q|,
// and Draco's difference of two residuals still fit in int32; QuantiseToGrid refuses coordinates
// beyond that (choose fewer bits or the sequential encoding).
//
// Wire form of a keyframe and of a delta: the same (an int32 grid of num_vertices x 3 values as an
// order-preserving Draco point cloud); which of the two a frame is travels beside the bytes
// (essgraph.v1.Frame.keyframe, .delta_order). The attribute is GENERIC, not POSITION, on purpose: a
// decoder that expects float positions (DecodePositions) refuses grid frames ("no POSITION attribute")
// instead of reading integers as metres, and DecodeKeyframe / DecodeDelta refuse float positions.

/// |q| bound of grid positions (see above).
inline constexpr std::int32_t kMaxGridValue = (1 << 28) - 1;

/// The grid step for a dataset whose largest single-frame bounding-box extent is `extent_m`:
/// extent_m / 2^bits (0 when extent_m <= 0: no grid).
double GridStep(double extent_m, int bits);

/// q = round(x / step) per coordinate into `q` (resized to xyz.size()). INVALID_ARGUMENT for a step
/// that is not positive and finite, a non-finite coordinate, or |x / step| > kMaxGridValue (naming the
/// vertex).
Status QuantiseToGrid(std::span<const float> xyz, double step, std::vector<std::int32_t>* q);

/// x = float(q step) into `xyz` (resized to q.size()).
void DequantiseGrid(std::span<const std::int32_t> q, double step, std::vector<float>* xyz);

/// Encodes a keyframe: the grid positions `q` (num_vertices x 3, row-major). INVALID_ARGUMENT for 0
/// vertices, a size mismatch, |q| > kMaxGridValue or speeds out of range (options.quantization_bits is
/// not used: the grid is already integer).
Status EncodeKeyframe(std::span<const std::int32_t> q, std::uint32_t num_vertices, const EncodeOptions& options,
                      EncodedFrame* out);

/// Encodes a delta frame: q - prev1 (order 1), or, when `prev2` is not empty, also q - 2 prev1 + prev2
/// (order 2), keeping whichever is smaller in bytes (order 1 on a tie). `*order` gets 1 or 2. Both
/// predecessors are the grids of the stream's previous frames (prev1 the last one). Same checks as
/// EncodeKeyframe on every input.
Status EncodeDelta(std::span<const std::int32_t> q, std::span<const std::int32_t> prev1,
                   std::span<const std::int32_t> prev2, std::uint32_t num_vertices, const EncodeOptions& options,
                   EncodedFrame* out, int* order);

/// Decodes a keyframe of exactly `expected_vertices` grid positions into `q`. DATA_LOSS (message says
/// what) for empty, truncated or garbage bytes, another stream kind (float positions, mesh, kd-tree), a
/// point count other than expected (checked from the header before Draco allocates anything), or values
/// beyond kMaxGridValue. Never crashes on any input (fuzzed in tests/codec).
Status DecodeKeyframe(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices,
                      std::vector<std::int32_t>* q);

/// Decodes a delta frame of order 1 or 2 against the previous grids (prev2 is used by order 2 only)
/// into `q` (which must not alias them). The same DATA_LOSS cases as DecodeKeyframe, plus an order other
/// than 1 / 2, predecessors of the wrong size, and a reconstruction beyond kMaxGridValue (computed in
/// 64 bits: garbage never overflows).
Status DecodeDelta(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices, int order,
                   std::span<const std::int32_t> prev1, std::span<const std::int32_t> prev2,
                   std::vector<std::int32_t>* q);

/// A receiver's state for one stream of frames, in either order-preserving encoding, so that a client
/// has one call per frame: Start with what the stream's header says, then Decode every frame in order.
/// For kTemporalGrid it keeps the grids of the last two frames; a delta frame before any keyframe, or of
/// order 2 with only one frame behind it, is DATA_LOSS, and after any error the decoder waits for the
/// next keyframe (deltas are refused until then).
class FrameStreamDecoder {
 public:
  /// kSequentialPointCloud (grid_step_m unused) or kTemporalGrid (grid_step_m > 0 and finite).
  /// DATA_LOSS for anything else (edgebreaker, an unknown encoding, a bad step); INVALID_ARGUMENT for 0
  /// vertices.
  Status Start(FrameEncoding encoding, std::uint32_t num_vertices, double grid_step_m);
  /// One frame's positions in the coordinates it was encoded in (apply its placement after). `keyframe`
  /// and `delta_order` (0 or 1: first order, 2: second order) are the frame's flags; both are ignored
  /// for kSequentialPointCloud.
  Status Decode(std::span<const std::uint8_t> bytes, bool keyframe, std::uint32_t delta_order, std::vector<float>* xyz);
  /// The grid of the last frame decoded (kTemporalGrid; empty otherwise or after an error).
  std::span<const std::int32_t> grid() const {
    return have_ > 0 ? std::span<const std::int32_t>(last_[0]) : std::span<const std::int32_t>();
  }
  /// Per-coordinate error bound of the last frame decoded, metres, in its own coordinates: step / 2 for
  /// the grid, MaxQuantisationError(range, bits) for the sequential encoding (`bits` from the header).
  double ErrorBound(int bits) const;
  FrameEncoding encoding() const { return encoding_; }

 private:
  FrameEncoding encoding_ = FrameEncoding::kSequentialPointCloud;
  std::uint32_t num_vertices_ = 0;
  double step_ = 0;
  bool started_ = false;
  int have_ = 0;                       ///< grids of previous frames held: 0, 1 or 2
  std::vector<std::int32_t> last_[2];  ///< [0] the last frame's grid, [1] the one before
  std::vector<std::int32_t> scratch_;
  double last_range_ = 0;  ///< sequential: QuantisationRange of the last frame
};

}  // namespace essgraph::codec
