// Pose interpolation for synthesis (METHOD.md section 5): geodesic interpolation of deformation gradients
// followed by a Poisson solve, and the vertex-wise linear blend it is compared with.
//
// Conventions (frame matrices, gradients, alignment: as pose_distance.h):
//  * Alignment first. Pose b is moved onto pose a by the floor motion of pose_distance.h,
//    b' = R_y(yaw) b + (t_x, 0, t_z) (AlignOnFloor, by default with the context's weights: the
//    reference pose's vertex areas, as the distance matrix), so that neither method spins the body or
//    slides it across the floor. At lambda = 1 both methods return b' (not b); callers that want b's own
//    placement apply alignment.inverse() to the result. The alignment used is returned (or pass one in).
//  * Per triangle, with frames F = [v1 - v3, v2 - v3, n] (n the unit normal * sqrt(2 area)),
//    T = F_b' F_a^-1 = R S (polar, R in SO(3), S symmetric positive definite) and
//        T(lambda) = exp(lambda log R) exp(lambda log S),
//    the interpolated triangle's edges are T(lambda) [a1 - a3, a2 - a3]: the gradient acts on the source
//    triangle. log R is the shortest rotation (angle theta in [0, pi]; at exactly pi the direction is
//    arbitrary), so a triangle turned by more than pi between a and b goes the short way round.
//  * Closed form (no SVD, no eigen solver): in the triangle frames F = Q blockdiag(P, h) (Q orthonormal,
//    P the 2x2 upper-triangular in-plane edge coordinates), T = R_y Q_b blockdiag(A, s) Q_a^T with
//    A = P_b P_a^-1; then R = R_y Q_b blockdiag(R_phi, 1) Q_a^T with A = R_phi S_2 the 2x2 polar
//    decomposition, and S = Q_a blockdiag(S_2, s) Q_a^T. Only the in-plane part of S acts on the edges:
//        edges(lambda) = R^lambda Q_a[:, 0:2] S_2^lambda P_a,
//    R^lambda by the quaternion power (slerp from the identity), and, with S_2 = m I + D (D traceless,
//    eigenvalues +-d, sigma_1,2 = m +- d), S_2^lambda = (det A)^(lambda/2) (cosh(lambda r) I +
//    sinh(lambda r) / d * D), r = atanh(d / m) = ln(sigma_1 / sigma_2) / 2. Tested against the general
//    3x3 reference (JacobiSVD polar, angle-axis, SelfAdjointEigenSolver): 3e-15 relative.
//  * Flipped and degenerate triangles. det F > 0 by construction (the normal is the triangle's own), so
//    det T > 0 always; a triangle folded over between a and b is a rotation by about pi: finite, no NaN.
//    Degenerate triangles of a or b are regularised as in pose_distance.h (kDegenerateEdge,
//    kDegenerateDoubleArea), so their target edges are those of a tiny triangle.
//  * Placement. The Poisson solve (poisson.h) fixes the shape up to one translation per connected
//    component; each component is translated so that its vertex mean is the linear interpolation
//    (1 - lambda) mean_a + lambda mean_b' of its means in a and b' (for a one-piece mesh: the centroid,
//    FrameCentroid, follows the straight line). InterpolationOptions::centroid overrides where the
//    whole-mesh centroid goes (every unconstrained component is shifted by the same amount).
//    Components that carry positional constraints are placed by the constraints and not moved.
//  * lambda is not clamped: lambda outside [0, 1] extrapolates (both methods). lambda = 0 returns a and
//    lambda = 1 returns b' up to the solver's round-off (~1e-12 relative, then float output).
//  * Implementation (GeodesicKernel). The closed form runs batched: blocks of 64 triangles in
//    structure-of-arrays form through one branch-free loop (two frames, 2 log, exp, expm1, atan, sincos,
//    a quaternion of R taken from its largest component), vectorised, with its own Cephes-style
//    elementary functions (<= 2.5 ulp); AVX2 + FMA where the CPU has them (runtime dispatch), else the
//    portable build (SSE2 on x86-64). Triangles it regularises (degenerate) or whose arguments leave its
//    ranges go to the scalar form (kScalar, the original one-triangle-at-a-time code), which defines the
//    result there. kScalar and the batched kernels agree to 1e-13 relative (tested).
//  * Cost per frame: BENCHMARKS.md, "Interpolated frame" (bench/interpolation_bench.cpp: the closed form per
//    triangle on each dispatch path, the right-hand side and the solve). Frames are independent:
//    parallelise across frames (the context is const and thread-safe).
//  * Measured on a closed capped tube (2 626 V, 5 248 F, radius 0.5 m, length 4 m) at lambda = 0.5 from the
//    rest pose (tests/unit/interpolation_test.cpp): twist 0 -> 179 deg: volume geodesic 1.000, linear
//    0.503 of rest, mean edge-length distortion against the ideal half twist 0.7% vs 13%; twist
//    -90 -> +90 deg: 1.000 vs 0.818; bend 150 deg: 0.993 vs 0.595 (distortion 0.4% vs 20%). On the crane
//    (frames 0 and 120, the body turned by 153 deg): 0.997 vs 0.883 of the mean end volume.
//    Limitation: per-triangle rotations beyond pi go the short way round, so a twist of more than 180
//    deg is not followed (twist 0 -> 270 deg: volume 0.69, linear 0.39; 0 -> 360 deg: 0.70 vs 0.50);
//    transition frame pairs match well by construction, so this should be rare there (not measured).
//
// Units: metres for positions, radians for angles. Shapes: FrameView / FramePositions are #V x 3.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/metric/pose_distance.h"
#include "essgraph/synth/poisson.h"

namespace essgraph {

/// Everything per dataset that interpolation needs: the factored Poisson system of the reference pose
/// and the alignment weights. Built once (one sparse factorisation); const use is thread-safe. Owns its
/// data (independent of the Topology and frame it was built from). Movable.
struct InterpolationContext {
  /// reference: the pose whose gradient operator and areas define the Poisson system (use the dataset's
  /// rest frame: the first frame of the first clip). Errors: those of PoissonSolver::Create.
  static StatusOr<InterpolationContext> Create(const Topology& topology, const FrameView& reference);

  std::uint32_t num_vertices() const { return solver.num_vertices(); }
  std::uint32_t num_triangles() const { return solver.num_triangles(); }

  PoissonSolver solver;
  /// Per-vertex alignment weights (#V): VertexAreaWeights of the reference pose, as the distance matrix.
  std::vector<double> alignment_weights;
};

/// Implementation of the per-triangle closed form. All give the same edges up to round-off (~1e-15
/// relative); kAuto is the fastest the machine has.
enum class GeodesicKernel {
  kAuto,      ///< ESSGRAPH_GEODESIC_KERNEL (scalar, portable or avx2) if set, else kAvx2 if available, else kPortable
  kScalar,    ///< one triangle at a time with Eigen and libm (the original form; also the others' fallback)
  kPortable,  ///< batched and vectorised with the baseline instruction set (SSE2 on x86-64)
  kAvx2,      ///< batched, AVX2 + FMA (runtime dispatch); kPortable where the CPU or the build lacks them
};
/// What `requested` runs as on this machine (never kAuto).
GeodesicKernel ResolveGeodesicKernel(GeodesicKernel requested);
/// "scalar", "portable", "avx2" or "auto".
const char* GeodesicKernelName(GeodesicKernel kernel);

/// Per-call choices. All optional.
struct InterpolationOptions {
  /// The motion taking b onto a. Empty: AlignOnFloor(a, b, weights) (see below).
  std::optional<RigidAlignment> alignment;
  /// Alignment weights (#V) used when `alignment` is empty. Empty: the context's alignment_weights
  /// (InterpolatePoses) or uniform (LinearInterpolate without a context).
  std::span<const double> weights;
  /// Where the whole-mesh vertex mean goes (metres). Empty: (1 - lambda) mean(a) + lambda mean(b').
  std::optional<Eigen::Vector3d> centroid;
  /// Soft positional constraints for the Poisson solve (geodesic only; see poisson.h): vertex targets
  /// in output coordinates. Each distinct (vertex, weight) set is factored once and cached.
  std::span<const PositionConstraint> constraints;
  /// Implementation of the per-triangle part (for tests and benchmarks).
  GeodesicKernel kernel = GeodesicKernel::kAuto;
};

/// Interpolated pose and the alignment that was applied to b.
struct InterpolationResult {
  FramePositions positions;  ///< #V x 3, metres
  RigidAlignment alignment;  ///< b' = alignment.apply(b)
};

/// The alignment InterpolatePoses uses by default: AlignOnFloor(a, b, context.alignment_weights).
RigidAlignment AlignForInterpolation(const InterpolationContext& context, const FrameView& a, const FrameView& b);

/// Geodesic interpolation (see the header comment). \pre a.rows() == b.rows() == context.num_vertices().
/// Errors: INVALID_ARGUMENT for a size mismatch or bad constraints, INTERNAL if a constrained
/// factorisation fails. Without constraints it cannot fail on valid sizes.
StatusOr<InterpolationResult> InterpolatePosesWithAlignment(const InterpolationContext& context, const FrameView& a,
                                                            const FrameView& b, double lambda,
                                                            const InterpolationOptions& options = {});
/// The same returning the positions only (an empty matrix on error; use the function above to see why).
FramePositions InterpolatePoses(const InterpolationContext& context, const FrameView& a, const FrameView& b,
                                double lambda, const InterpolationOptions& options = {});

/// Vertex-wise linear blend (1 - lambda) a + lambda b' after the same alignment (options.alignment, or
/// AlignOnFloor with options.weights, uniform if empty); options.centroid shifts the result so its mean is
/// there; constraints are ignored. For comparison. \pre a.rows() == b.rows().
FramePositions LinearInterpolate(const FrameView& a, const FrameView& b, double lambda,
                                 const InterpolationOptions& options = {});

// ---- The steps, exposed for tests, benchmarks and callers that reuse parts ----

/// Per-triangle target edges T(lambda) [a1 - a3, a2 - a3] (#F, Topology order) for b moved by
/// `alignment` (closed form). out is resized. \pre a.rows() == b.rows(), indices in range.
void InterpolateTriangleEdges(const Topology& topology, const FrameView& a, const FrameView& b,
                              const RigidAlignment& alignment, double lambda, std::vector<TriangleEdges>& out,
                              GeodesicKernel kernel = GeodesicKernel::kAuto);
/// The same with the context's triangles.
void InterpolateTriangleEdges(const InterpolationContext& context, const FrameView& a, const FrameView& b,
                              const RigidAlignment& alignment, double lambda, std::vector<TriangleEdges>& out,
                              GeodesicKernel kernel = GeodesicKernel::kAuto);
/// Reference implementation of the same: 3x3 frames, T = R_y F_b F_a^-1, polar by JacobiSVD, log R by
/// angle-axis, S^lambda by SelfAdjointEigenSolver. For tests and benchmarks (7-8x slower).
void InterpolateTriangleEdgesReference(const Topology& topology, const FrameView& a, const FrameView& b,
                                       const RigidAlignment& alignment, double lambda, std::vector<TriangleEdges>& out);

// ---- Measures used to compare the two methods ----

/// Signed enclosed volume sum_k det[v1, v2, v3] / 6 (m^3): the volume of a closed, outward-oriented
/// (counter-clockwise seen from outside) mesh; for an open mesh it depends on the origin.
double SignedVolume(const Topology& topology, const FrameView& positions);
/// Mean over the unique edges of | |e_x| / |e_ref| - 1 | (dimensionless): how much x stretches or
/// shrinks the edges of ref. \pre same sizes; reference edges of zero length are skipped.
double MeanEdgeLengthDistortion(const Topology& topology, const FrameView& x, const FrameView& ref);

}  // namespace essgraph
