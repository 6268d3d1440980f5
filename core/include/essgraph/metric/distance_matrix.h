// The N x N pose-distance matrix of a dataset (N = all frames, FrameId numbering): d(i, j) of
// pose_distance.h for every pair, computed once per dataset on all cores. Symmetric with a zero diagonal,
// so only the strict upper triangle is stored, in float32: N (N - 1) / 2 floats (N = 5000: 50 MB).
//
// Cost: N (N - 1) / 2 pair distances of #F triangle pairs each, plus one feature computation per frame.
// The pairs go through the batched kernel of pose_distance.h (PoseKernel, tiles of 16 x 16 frames) unless
// DistanceMatrixOptions::kernel asks for the per-pair path. Measured (bench/pose_distance_bench.cpp, 2 vCPU
// AMD EPYC 2.1 GHz, AVX-512 path): 200 frames of a 9,800-triangle mesh in 0.72 s on 1 thread (the per-pair
// path: 5.2 s), 0.38 s on 2 (2.6 s); the 175 crane frames (20,000 triangles) in 0.68 s on 2 threads
// (4.4 s), of which 0.3 s are the per-frame features. Rule of thumb for the pairs: N^2 #F / 8e8 seconds on
// these 2 threads (N = 5000 frames of a 20k-triangle character: about 10 minutes).
//
// Feature memory. Both paths read per-frame features: 8 floats per triangle and 2 per vertex, i.e. 32 #F +
// 8 #V bytes per frame (the kernel's padded to multiples of 16; the per-pair path's double features
// twice that); a 10k-vertex, 20k-triangle character takes 0.72 MB per frame, 720 MB for 1000 frames. The
// kernel's float arithmetic agrees with the double reference within 1e-5 relative (tests), and the stored
// matrix is float32 anyway. When N times the per-frame size exceeds DistanceMatrixOptions::max_feature_bytes,
// the features are not kept for all frames: the matrix is computed in blocks of B frames per thread (2 B
// frames of features per thread, B chosen from the budget) and the features of a block are recomputed
// once per block row. The result is the same to the last bit in both modes and for any thread count.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/metric/pose_distance.h"
#include "essgraph/util/ids.h"

namespace essgraph {

/// Symmetric N x N matrix with zero diagonal; owns the packed strict upper triangle (row-major, i < j).
class DistanceMatrix {
 public:
  DistanceMatrix() = default;
  /// All distances 0. May throw std::bad_alloc (ComputeDistanceMatrix reports RESOURCE_EXHAUSTED instead).
  explicit DistanceMatrix(std::uint32_t n) : n_(n), packed_(PackedSize(n), 0.0f) {}
  /// From its packed upper triangle. \pre packed.size() == PackedSize(n).
  DistanceMatrix(std::uint32_t n, std::vector<float> packed) : n_(n), packed_(std::move(packed)) {}

  std::uint32_t size() const { return n_; }
  /// d(i, j) = d(j, i); 0 on the diagonal. \pre i, j < size().
  float operator()(std::uint32_t i, std::uint32_t j) const {
    if (i == j) return 0.0f;
    return i < j ? packed_[Index(i, j)] : packed_[Index(j, i)];
  }
  float operator()(FrameId i, FrameId j) const { return (*this)(i.value, j.value); }
  /// Sets d(i, j) and d(j, i). \pre i != j, both < size().
  void set(std::uint32_t i, std::uint32_t j, float d) { packed_[i < j ? Index(i, j) : Index(j, i)] = d; }

  /// Position of (i, j), i < j, in the packed upper triangle: rows of length n-1, n-2, ..., 1.
  std::uint64_t Index(std::uint32_t i, std::uint32_t j) const { return PackedIndex(n_, i, j); }
  static std::uint64_t PackedIndex(std::uint32_t n, std::uint32_t i, std::uint32_t j) {
    return PairsBeforeRow(n, i) + (j - i - 1);
  }
  /// Pairs (i, j), i < j, in the rows before `row` (row <= n): where row `row` starts in the packed layout.
  static std::uint64_t PairsBeforeRow(std::uint32_t n, std::uint32_t row) {
    return std::uint64_t(row) * (2 * std::uint64_t(n) - row - 1) / 2;
  }
  static std::uint64_t PackedSize(std::uint32_t n) { return n < 2 ? 0 : std::uint64_t(n) * (n - 1) / 2; }
  /// The packed strict upper triangle (for serialisation): PackedSize(size()) floats.
  std::span<const float> packed() const { return packed_; }
  std::span<float> packed() { return packed_; }
  std::size_t bytes() const { return packed_.size() * sizeof(float); }

 private:
  std::uint32_t n_ = 0;
  std::vector<float> packed_;
};

enum class AlignmentWeights {
  kRestVertexArea,  ///< VertexAreaWeights of the dataset's first frame (first clip, frame 0)
  kUniform,         ///< every vertex counts the same
};

struct DistanceMatrixOptions {
  /// Worker threads; 0 means std::thread::hardware_concurrency(). Rows (or block rows) are handed out
  /// dynamically, longest first, so that uneven row lengths balance.
  unsigned threads = 0;
  AlignmentWeights weights = AlignmentWeights::kRestVertexArea;
  /// The pose-distance path (pose_distance.h): kAuto is the batched kernel at the CPU's widest instruction
  /// set (or ESSGRAPH_POSE_KERNEL); kScalar the per-pair double-arithmetic PoseDistance.
  PoseKernel kernel = PoseKernel::kAuto;
  /// kScalar only: float32 features (32 B per triangle per frame) instead of double (64 B).
  bool compact_features = true;
  /// Budget for features kept in memory at once (bytes); beyond it the blocked mode is used.
  std::size_t max_feature_bytes = std::size_t(1) << 30;
  /// Called from the calling thread about every progress_interval_s while the matrix is computed (never
  /// more often), and once at the end with done_pairs == total_pairs (not when cancelled or failed).
  std::function<void(std::uint64_t done_pairs, std::uint64_t total_pairs, double elapsed_s)> progress;
  double progress_interval_s = 0.5;
  /// If set and it becomes true, workers stop at the next row (or block pair) and the call returns
  /// CANCELLED. Not owned; must outlive the call.
  const std::atomic<bool>* cancel = nullptr;
};

/// What a computation did (for logs and benchmarks).
struct DistanceMatrixStats {
  PoseKernel kernel = PoseKernel::kAuto;  ///< the path that ran (never kAuto)
  unsigned threads = 0;
  std::uint64_t pairs = 0;
  bool blocked = false;            ///< features recomputed per block (the budget was too small for all)
  std::uint32_t block_frames = 1;  ///< B of the blocked mode (1 when all features are resident)
  std::size_t feature_bytes = 0;   ///< peak bytes of features held (all frames, or 2 B per thread)
  std::size_t matrix_bytes = 0;
  double feature_seconds = 0;  ///< resident mode: the up-front feature pass
  double total_seconds = 0;
};

/// Rows [row_begin, row_end) of the matrix: d(i, j) for row_begin <= i < row_end, i < j < N, in the packed
/// order (PackedIndex(N, i, j) - PairsBeforeRow(N, row_begin)), the same bits as ComputeDistanceMatrix's.
/// INVALID_ARGUMENT for rows outside the dataset; otherwise the errors of ComputeDistanceMatrix.
StatusOr<std::vector<float>> ComputeDistanceRows(const Dataset& dataset, std::uint32_t row_begin, std::uint32_t row_end,
                                                 const DistanceMatrixOptions& options = {},
                                                 DistanceMatrixStats* stats = nullptr);

/// Computes d(i, j) for all frames of the dataset (pose_distance.h, b aligned onto a on the floor).
/// Errors: the dataset's ValidateDataset error; CANCELLED; RESOURCE_EXHAUSTED if the matrix cannot be
/// allocated. `stats` (optional, owned by the caller) is filled on success.
StatusOr<DistanceMatrix> ComputeDistanceMatrix(const Dataset& dataset, const DistanceMatrixOptions& options = {},
                                               DistanceMatrixStats* stats = nullptr);

}  // namespace essgraph
