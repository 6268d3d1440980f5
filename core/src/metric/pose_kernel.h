// Internal: the batched pose-distance kernel of pose_distance.h (PoseKernel), compiled three times from
// pose_kernel.inc: for the portable baseline (pose_kernel_portable.cpp: SSE2 on x86-64), with AVX2
// (pose_kernel_avx2.cpp) and with AVX-512 (pose_kernel_avx512.cpp), chosen at run time. The kernel is
// plain C++ over raw float arrays (no Eigen, no std:: inline functions), so that nothing compiled with a
// wider instruction set can be merged by the linker into code the portable path calls.
//
// All three compute the same IEEE operations in the same order on every lane (16 lanes whatever the
// vector width, no contraction into fused multiply-adds: -ffp-contract=off, no reassociation), so their
// results are identical to the last bit: a graph built on one machine equals the graph built on another,
// and the shards of a sharded build may run on different CPUs.
#pragma once

#include <cstddef>
#include <cstdint>

namespace essgraph::pose_kernel {

/// Lanes of the kernel (triangles per step, vertices per step of the alignment sums); arrays are padded
/// to a multiple of it.
inline constexpr std::size_t kLanes = 16;

/// One frame's features in structure-of-arrays form (see KernelPoseFeatures in pose_distance.h): 8
/// arrays of `padded_triangles` floats (qw, qx, qy, qz, p11, p12, p22, lda), then 2 arrays of
/// `padded_vertices` floats (the weighted-centred x and z). Padding entries are 0 (vertices) or never
/// summed (triangles).
struct Frame {
  const float* data = nullptr;
  double mean_x = 0, mean_z = 0;
};

/// A tile of frame pairs: rows x cols frames of one topology, every (row, col) pair (or, with `upper`,
/// only those with row index < col index in the caller's numbering row0 + r, col0 + c).
struct Tile {
  const Frame* rows = nullptr;
  std::size_t num_rows = 0;
  const Frame* cols = nullptr;
  std::size_t num_cols = 0;
  std::size_t num_triangles = 0, padded_triangles = 0, padded_vertices = 0;
  bool upper = false;
  std::size_t row0 = 0, col0 = 0;
  double* out = nullptr;  ///< num_rows x num_cols, row-major; pairs left out are not written
};

/// d(a, b) for every pair of the tile, b (the column) aligned onto a (the row).
void RunPortable(const Tile& tile);
void RunAvx2(const Tile& tile);
void RunAvx512(const Tile& tile);
/// Whether the variant was compiled for its instruction set (x86-64 GCC / Clang); if not it runs the
/// portable code.
bool Avx2Compiled();
bool Avx512Compiled();

}  // namespace essgraph::pose_kernel
