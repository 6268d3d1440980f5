// The pose distance d(a, b) of METHOD.md section 2: the surface-deformation distance between two frames of
// one topology, invariant to a turn about the vertical (+Y) axis and a move on the floor (x, z).
//
// Conventions (all in one place):
//  * Triangle frame matrix. For a triangle (v1, v2, v3) (the Topology's vertex order), its frame matrix is
//    F = [v1 - v3, v2 - v3, n] (columns), with n = the unit normal (v1 - v3) x (v2 - v3) / |.| scaled by
//    sqrt(2 * area) = sqrt(|(v1 - v3) x (v2 - v3)|): a length commensurate with the edges, which stretches
//    by the geometric mean of the two in-plane stretches. det F > 0 by construction, so det T > 0 always.
//  * Deformation gradient from pose a to pose b: T = F_b F_a^-1 (column convention); T maps a's edge
//    vectors onto b's. Polar T = R S, R in SO(3), S symmetric positive definite.
//  * d(a, b) = sum_k (1/sqrt2) (||log R_k||_F + ||log S_k||_F) = sum_k (theta_k + ||log S_k||_F / sqrt2),
//    with theta_k in [0, pi] the rotation angle of R_k and ||log S||_F = sqrt(sum_i ln(sigma_i)^2).
//    Units: radians (dimensionless), summed over triangles (so d grows with the triangle count; compare
//    distances within one dataset). d = 0 iff b = R_y(yaw) a + t for some yaw and translation t; note that
//    t may be vertical too: gradients do not see the height of the pose (the root trajectory is handled
//    separately, METHOD.md section 5).
//  * Rigid alignment (Kovar et al. 2002, closed-form weighted 2D Procrustes): before comparing, b is moved
//    by p -> R_y(yaw) p + (t_x, 0, t_z), the yaw and horizontal translation minimising
//    sum_i w_i |a_i - (R_y b_i + t)|^2 over vertices. R_y(yaw) is the right-handed rotation about +Y:
//    [[cos, 0, sin], [0, 1, 0], [-sin, 0, cos]] (yaw = +90 deg takes +X to -Z and +Z to +X). With the
//    weighted-centred horizontal coordinates (x~, z~):
//      yaw = atan2(sum w (x~a z~b - z~a x~b), sum w (x~a x~b + z~a z~b)),  t = mean_w(a) - R_y mean_w(b).
//    The aligned gradient is T' = R_y T (R' = R_y R, S unchanged); translation does not change T.
//  * Alignment weights w_i: one per vertex, the same for both poses (so that d is exactly symmetric:
//    the alignment of a onto b is the inverse of that of b onto a). Empty weights mean uniform (w_i = 1).
//    The distance matrix uses rest-pose vertex areas (VertexAreaWeights of the dataset's first frame) by
//    default. Negative weights count as 0; if every weight is 0, the yaw is 0.
//  * Degenerate triangles in a frame (|v1 - v3| < kDegenerateEdge or 2 * area < kDegenerateDoubleArea,
//    absolute metres) are regularised to that size (the distance stays finite, and large). Rest-frame
//    degeneracy is rejected earlier by ValidateDataset. A triangle folded over (its normal reversed relative
//    to the other pose) is a rotation by about pi: finite, no NaN.
//
// Fast path (PoseDistance): per triangle, in the orthonormal frame Q = [q1, q2, q3] (q1 along v1 - v3,
// q3 the unit normal), F = Q * blockdiag(P, h) with P = [[p11, p12], [0, p22]] the in-plane edge
// coordinates and h = sqrt(p11 p22). Then T = Q_b blockdiag(A, s) Q_a^T with A = P_b P_a^-1 (upper
// triangular, det > 0) and s = sqrt(area_b / area_a) = sqrt(s1 s2), so the polar factor of T is
// R = Q_b blockdiag(R_phi, 1) Q_a^T with R_phi the 2x2 polar rotation of A, and all logs are closed form:
//   ln s1 + ln s2 = ln(2 area_b) - ln(2 area_a) (precomputed per frame), ln s3 = half of that;
//   ln(s1 / s2) = 2 atanh(K / H) with H = s1 + s2 = |(A00 + A11, A01)|, K = s1 - s2 = |(A00 - A11, A01)|
//   (no cancellation); ||log S||^2 = 3/4 (ln s1 s2)^2 + 1/2 ln(s1 / s2)^2;
//   theta = 2 atan2(|v|, |w|) of the quaternion conj(q_a) q_y q_b q_phi (conjugate to R_y R), with q_phi
//   the unnormalised half-angle quaternion of R_phi (~ (H + A00 + A11, 0, 0, -A01)): accurate at small angles.
// Per triangle pair: ~90 flops, 4 sqrt, 4 divisions, no library call (rational atan / atanh
// approximations within 5e-16; log only for in-plane stretch ratios s1 / s2 > 3). Measured 30-40 M
// triangle-pairs/s per core, 40-50x the reference (bench/pose_distance_bench.cpp). Everything that depends
// on one frame only is in PoseFeatures, computed once per frame. Identical features give exactly 0.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "essgraph/data/dataset.h"

namespace essgraph {

/// Degeneracy floors of a triangle in a frame (metres, metres^2); see the conventions above.
inline constexpr double kDegenerateEdge = 1e-8;
inline constexpr double kDegenerateDoubleArea = 1e-16;

/// Everything of one frame that the fast distance needs: one record per triangle, two values per vertex.
/// Scalar = double (PoseFeatures: the single-pair API and tests) or float (CompactPoseFeatures: half the
/// memory, the distance matrix default; d changes by ~3e-9 relative on real data, measured on the crane,
/// the arithmetic is double either way). Owns its storage; independent of the FrameView it came from.
template <class Scalar>
struct BasicPoseFeatures {
  /// One triangle: frame Q as a unit quaternion (w, x, y, z), in-plane edge coordinates P (upper
  /// triangular, p11 = |v1 - v3| > 0, p22 > 0, metres) and ln(2 * area) = ln(p11 p22).
  struct Triangle {
    Scalar qw, qx, qy, qz;
    Scalar p11, p12, p22;
    Scalar log_double_area;
  };
  std::vector<Triangle> triangles;  ///< #F, in Topology order
  /// Per vertex sqrt(w_i) * (x_i - mean_w x) and sqrt(w_i) * (z_i - mean_w z), interleaved (#V by 2).
  std::vector<Scalar> centred_xz;
  double mean_x = 0, mean_z = 0;  ///< weighted mean of the horizontal coordinates (metres)

  std::uint32_t num_triangles() const { return static_cast<std::uint32_t>(triangles.size()); }
  std::uint32_t num_vertices() const { return static_cast<std::uint32_t>(centred_xz.size() / 2); }
  /// Heap bytes held (the estimate the distance matrix uses: #F * 8 + #V * 2 Scalars).
  std::size_t bytes() const { return triangles.capacity() * sizeof(Triangle) + centred_xz.capacity() * sizeof(Scalar); }
  /// Bytes per frame for a topology, without computing anything.
  static std::size_t BytesFor(std::uint32_t num_vertices, std::uint32_t num_triangles) {
    return std::size_t(num_triangles) * sizeof(Triangle) + std::size_t(num_vertices) * 2 * sizeof(Scalar);
  }
};
using PoseFeatures = BasicPoseFeatures<double>;
using CompactPoseFeatures = BasicPoseFeatures<float>;

/// Per-vertex area weights: one third of the area of every triangle using the vertex (m^2), #V entries;
/// unreferenced vertices get 0. Use the rest frame of the dataset, and the same weights for every frame.
std::vector<double> VertexAreaWeights(const Topology& topology, const FrameView& frame);

/// Computes the features of one frame. `weights`: #V alignment weights or empty (uniform).
/// \pre frame.rows() == topology.num_vertices, every index in range (ValidateDataset).
template <class Scalar>
void ComputePoseFeaturesInto(const Topology& topology, const FrameView& frame, std::span<const double> weights,
                             BasicPoseFeatures<Scalar>& out);
template <class Scalar>
BasicPoseFeatures<Scalar> ComputeBasicPoseFeatures(const Topology& topology, const FrameView& frame,
                                                   std::span<const double> weights = {}) {
  BasicPoseFeatures<Scalar> f;
  ComputePoseFeaturesInto(topology, frame, weights, f);
  return f;
}
inline PoseFeatures ComputePoseFeatures(const Topology& topology, const FrameView& frame,
                                        std::span<const double> weights = {}) {
  return ComputeBasicPoseFeatures<double>(topology, frame, weights);
}

/// The rigid motion on the floor taking pose b onto pose a: p -> R_y(yaw) p + (translation.x, 0,
/// translation.y). yaw in radians, [-pi, pi]; translation in metres, (x, z). All functions here are
/// reentrant; features may be shared read-only between threads.
struct RigidAlignment {
  double yaw = 0;
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();

  /// R_y(yaw), see the header comment for the sign convention.
  Eigen::Matrix3d rotation() const;
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const {
    return rotation() * p + Eigen::Vector3d(translation.x(), 0, translation.y());
  }
  /// The motion taking a onto b (yaw -> -yaw, translation -> -R_y(-yaw) t).
  RigidAlignment inverse() const;
};

/// Closed-form weighted 2D Procrustes taking b onto a (see the conventions). `weights`: #V or empty.
/// \pre a.rows() == b.rows().
RigidAlignment AlignOnFloor(const FrameView& a, const FrameView& b, std::span<const double> weights = {});
/// A frame's weighted mean on the floor (x, z) and its weight sum, as AlignOnFloor computes it.
struct FloorMean {
  double x = 0, z = 0, weight = 0;
};
FloorMean WeightedFloorMean(const FrameView& f, std::span<const double> weights = {});
/// The same alignment with both means given (computed once per frame by WeightedFloorMean with the same
/// weights): bit-identical to the overload above, half the work when frames are aligned many times.
RigidAlignment AlignOnFloor(const FrameView& a, const FrameView& b, const FloorMean& ma, const FloorMean& mb,
                            std::span<const double> weights = {});
/// The same from precomputed features (O(#V), no allocation). Both must use the same weights.
template <class Scalar>
RigidAlignment AlignOnFloor(const BasicPoseFeatures<Scalar>& a, const BasicPoseFeatures<Scalar>& b);

/// d(a, b) with b aligned onto a by AlignOnFloor. Symmetric. \pre same topology and same weights.
template <class Scalar>
double PoseDistance(const BasicPoseFeatures<Scalar>& a, const BasicPoseFeatures<Scalar>& b);
/// d(a, b) with b turned by the given yaw (radians) instead of the optimal one (e.g. yaw = 0: no alignment).
template <class Scalar>
double PoseDistanceAtYaw(const BasicPoseFeatures<Scalar>& a, const BasicPoseFeatures<Scalar>& b, double yaw);

// ---- The batched kernel (the distance matrix's) ----
//
// The same formulas in float over structure-of-arrays features, many frame pairs per pass (tiles of up to
// 16 x 16 frames; each chunk of 256 triangles of every frame of a tile is read from memory once and used by
// every pair of the tile while it is in cache), 16 lanes per step. Three compilations of one source
// (core/src/metric/pose_kernel.inc), chosen at run time:
//   kPortable  the baseline instruction set (SSE2 on x86-64: 4 lanes per instruction)
//   kAvx2      AVX2 (8 lanes), where the CPU has it
//   kAvx512    AVX-512 F/DQ/VL/BW with 512-bit vectors (16 lanes), where the CPU has them
// kAvx2 and kAvx512 give the same bits: the same IEEE operations lane by lane, the same fused
// multiply-adds (written out, never left to the compiler), a fixed summation order (per lane in float over
// a chunk, then in double). So a graph built on any CPU with AVX2 equals one built with AVX-512; kPortable
// has no fused multiply-add and differs from them in the last bits (within 2e-6 relative, tests). kScalar is
// the per-pair double-arithmetic PoseDistance above, over BasicPoseFeatures. Every path agrees with
// PoseDistanceReference within 1e-5 relative on the crane and the horse (tests/unit/pose_kernel_test.cpp).
// Measured (bench/pose_distance_bench.cpp BM_PoseKernelTile against BM_PoseDistanceFast in the same run,
// one thread, 2-vCPU AMD EPYC (Zen 5) VM at 2.1 GHz; 9,800-triangle cylinder / 20,000-triangle crane),
// triangle-pairs per second per core, and the ratio to today's per-pair code with float features:
//   kScalar (float features)   40 / 38 M
//   kPortable                  157 / 149 M   (3.9x)
//   kAvx2                      330 / 320 M   (8.3x)
//   kAvx512                    451 / 433 M   (11.3x)
// The whole distance matrix of a 1,028-frame mocap dataset (bandai1000, 7,586 triangles) on 2 threads:
// 5.3 s with kAvx512, 7.0 s with kAvx2, 52 s with kScalar.
//
// Kernel features hold, per triangle, the frame quaternion and P scaled by the reference frame's
// 1 / sqrt(p11 p22) of that triangle (A = P_b P_a^-1 does not change when both are scaled alike; scaled,
// every value is of order 1, far from float's limits), and lda = ln(p11 p22) - ln(p11 p22 of the
// reference); per vertex the weighted-centred x and z as in BasicPoseFeatures.
enum class PoseKernel { kAuto, kScalar, kPortable, kAvx2, kAvx512 };

/// kAuto: ESSGRAPH_POSE_KERNEL (scalar | portable | avx2 | avx512) if set, else the widest the CPU has; a
/// kernel the CPU lacks falls back to the next narrower one.
PoseKernel ResolvePoseKernel(PoseKernel requested);
const char* PoseKernelName(PoseKernel kernel);
/// Whether this CPU (and this build) runs the kernel natively (kAuto, kScalar and kPortable: always).
bool PoseKernelAvailable(PoseKernel kernel);

struct KernelPoseFeatures {
  std::uint32_t num_triangles = 0, num_vertices = 0;
  std::uint32_t padded_triangles = 0, padded_vertices = 0;  ///< multiples of 16
  /// qw | qx | qy | qz | p11 | p12 | p22 | lda (padded_triangles each), then x | z (padded_vertices each).
  std::vector<float> data;
  double mean_x = 0, mean_z = 0;

  std::size_t bytes() const { return data.capacity() * sizeof(float); }
  static std::size_t BytesFor(std::uint32_t num_vertices, std::uint32_t num_triangles) {
    return (8 * Pad(num_triangles) + 2 * Pad(num_vertices)) * sizeof(float);
  }
  static std::size_t Pad(std::uint32_t n) { return (std::size_t(n) + 15) / 16 * 16; }
};

/// The per-triangle scales of the kernel features: 1 / sqrt(p11 p22) of `reference` (the dataset's first
/// frame, as for the weights). \pre no degenerate triangle in `reference` (ValidateDataset).
std::vector<double> KernelTriangleScales(const Topology& topology, const FrameView& reference);
/// Kernel features of one frame; `weights` as for ComputePoseFeaturesInto, `scales` from
/// KernelTriangleScales (the same for every frame compared).
void ComputeKernelPoseFeaturesInto(const Topology& topology, const FrameView& frame, std::span<const double> weights,
                                   std::span<const double> scales, KernelPoseFeatures& out);
/// d(rows[r], cols[c]) into out[r * cols.size() + c] for every pair, cols aligned onto rows; with `upper`,
/// only the pairs with row0 + r < col0 + c (the rest of `out` is not written). Any number of rows and
/// columns (split into tiles of 16 x 16). `kernel`: kPortable, kAvx2, kAvx512 or kAuto (kScalar: kAuto).
void KernelPoseDistances(PoseKernel kernel, std::span<const KernelPoseFeatures* const> rows,
                         std::span<const KernelPoseFeatures* const> cols, std::span<double> out, bool upper = false,
                         std::size_t row0 = 0, std::size_t col0 = 0);
/// One pair through the kernel.
double KernelPoseDistance(PoseKernel kernel, const KernelPoseFeatures& a, const KernelPoseFeatures& b);

/// Reference implementation, slow but obviously right: 2D Kabsch by JacobiSVD for the alignment, then per
/// triangle the 3x3 T = R_y F_b F_a^-1, polar by JacobiSVD, theta from the rotation's angle-axis, log S from
/// the eigenvalues of S. For tests and benchmarks only. `weights`: #V or empty (uniform).
double PoseDistanceReference(const Topology& topology, const FrameView& a, const FrameView& b,
                             std::span<const double> weights = {});

}  // namespace essgraph
