// Vertex positions from per-triangle gradients: the Poisson solve of METHOD.md section 5.
//
// Problem. Given a Topology, a reference pose X0 (#V x 3, metres) and per triangle k a target in-plane
// map, find the positions X (#V x 3) minimising
//     E(X) = sum_k area_k || G_k X - T_k P_k ||_F^2  +  sum_c w_c |x_{v_c} - p_c|^2
// where G_k X is the 3x3 gradient (Jacobian) of the piecewise-linear map X0 -> X on triangle k (zero on
// the reference normal), P_k the projector onto the reference triangle's plane, T_k the 3x3 target
// gradient relative to the reference pose, area_k the reference area (m^2) and the second sum optional
// soft positional constraints. Only the in-plane part of T_k matters (||G X - T||^2 = ||G X - T P||^2 +
// ||T n||^2 and the last term is constant), so the targets are given as wanted edge vectors
//     E*_k = T_k [r1 - r3, r2 - r3]   (3 x 2, metres; r the reference vertices of triangle k),
// i.e. "what v1 - v3 and v2 - v3 should become". With D_k X = [x1 - x3, x2 - x3] and
// M_k = ([r1 - r3, r2 - r3]^T [r1 - r3, r2 - r3])^-1 (2 x 2), the energy is
//     sum_k area_k tr((D_k X - E*_k) M_k (D_k X - E*_k)^T),
// the three coordinates separate, and the normal equations are L X = B with L = sum_k area_k D_k^T M_k D_k
// the cotangent Laplacian (L_ij = -(cot alpha_ij + cot beta_ij) / 2, positive semi-definite, rows sum to
// 0; ~3.5 on the diagonal of a regular valence-6 vertex, dimensionless) and B = sum_k area_k D_k^T M_k E*_k^T
// the divergence of the target field (#V x 3, metres).
//
// Gauge (translation). L is singular: its null space is one constant per connected component (vertices
// joined by triangles; an unreferenced vertex is a component of its own). Each component without a
// positional constraint is pinned at one vertex (its lowest index: the row and column of L are replaced by
// the identity, which leaves the minimiser unchanged up to that component's translation), and after the
// back-substitution it is translated so that the mean of its vertices is 0 (the plain mean, as
// FrameCentroid). The caller restores the wanted translation (InterpolatePoses does: see
// interpolation.h). A component with at least one constraint of weight > 0 is not pinned and not moved:
// the constraints place it.
//
// Constraints. Energy term w |x_v - p|^2 with w > 0 dimensionless (the same units as the Laplacian
// entries: w ~ 1 is a soft pull comparable to the shape term of one vertex, w ~ 1e4 nearly hard) and p in
// metres, in the output's coordinates. The weights change the matrix, so each distinct constraint set
// (the sorted list of (vertex, weight) pairs, duplicates merged by summing weights) has its own
// factorisation, cached (LRU, kConstraintCacheSize entries); the targets p only enter the right-hand side,
// so a fixed set of pinned feet with moving targets costs one factorisation.
//
// Ordering. Create chooses one fill-reducing order, kept for every factorisation (the pattern is the same
// for every constraint set): Eigen's AMD or a geometric nested dissection of the reference pose, whichever
// factor has fewer entries (counted symbolically). The crane capture keeps AMD (173k entries; nested
// dissection 2.3x more); the long capped tube of the benchmark takes nested dissection (25% fewer).
//
// Cost: Create (assembly, ordering and one sparse LDLT, Eigen::SimplicialLDLT) runs once per dataset; a new
// constraint set refactors; per frame BuildRhs + Solve run (BENCHMARKS.md, "Interpolated frame"). Solve
// sweeps the LDLT factor once forward (by rows: a copy of L by rows is kept) and once backward (by columns)
// for all three coordinates together, both as dot products with two partial sums, which is faster than
// Eigen's column-by-column solve (measured by bench/interpolation_bench.cpp).

// Threading and ownership. The solver owns copies of everything it needs (the triangles and per-triangle
// reference data), independent of the Topology and FrameView it was built from. Every const member is
// safe to call concurrently (the constraint cache is guarded by a mutex; the factorisations are shared
// read-only). Movable, not copyable.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"

namespace essgraph {

/// The wanted edge vectors [v1 - v3, v2 - v3] of one triangle (columns, metres), Topology vertex order.
using TriangleEdges = Eigen::Matrix<double, 3, 2>;
/// #V x 3 positions or right-hand side in double precision (column-major: one coordinate per column).
using PositionsXd = Eigen::Matrix<double, Eigen::Dynamic, 3>;

/// Soft positional constraint: adds weight * |x_vertex - position|^2 to the energy (see the header).
struct PositionConstraint {
  std::uint32_t vertex = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< metres, output coordinates
  double weight = 1.0;                                 ///< > 0, dimensionless (Laplacian units)
};

class PoissonSolver {
 public:
  /// How many constrained factorisations are kept (least recently used dropped first).
  static constexpr std::size_t kConstraintCacheSize = 16;

  /// Assembles L from the reference pose and factors it (with the pins of the gauge).
  /// INVALID_ARGUMENT: reference rows != topology.num_vertices, an index out of range, a repeated vertex
  /// in a triangle, a non-finite coordinate, or a degenerate reference triangle (area <= 1e-12 diag^2,
  /// diag the reference bounding-box diagonal: the criterion of ValidateDataset). INTERNAL: the sparse
  /// factorisation failed (message says why).
  static StatusOr<PoissonSolver> Create(const Topology& topology, const FrameView& reference);

  PoissonSolver(PoissonSolver&&) noexcept;
  PoissonSolver& operator=(PoissonSolver&&) noexcept;
  ~PoissonSolver();

  std::uint32_t num_vertices() const { return num_vertices_; }
  std::uint32_t num_triangles() const { return static_cast<std::uint32_t>(triangles_.size()); }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  /// Connected components (see Gauge): component index per vertex (#V), and their count.
  const std::vector<std::uint32_t>& vertex_component() const { return component_; }
  std::uint32_t num_components() const { return num_components_; }
  /// The cotangent Laplacian L (#V x #V, symmetric, unpinned, both triangles stored).
  const Eigen::SparseMatrix<double>& laplacian() const { return laplacian_; }
  /// Reference edge vectors [r1 - r3, r2 - r3] of triangle k (metres).
  TriangleEdges reference_edges(std::uint32_t k) const;

  /// B (#V x 3) of L X = B for per-triangle target edges (#F, Topology order). rhs is resized.
  void BuildRhs(std::span<const TriangleEdges> targets, PositionsXd& rhs) const;
  /// The same for 3x3 target gradients T_k relative to the reference pose (targets E*_k = T_k E0_k).
  void BuildRhsFromGradients(std::span<const Eigen::Matrix3d> gradients, PositionsXd& rhs) const;

  /// Unconstrained solve: x (#V x 3, resized) minimises E, each component's vertex mean at 0.
  /// \pre rhs.rows() == num_vertices() (from BuildRhs). Cannot fail once created.
  void Solve(const PositionsXd& rhs, PositionsXd& x) const;
  /// Solve with soft positional constraints (their rhs terms w p are added here; pass the BuildRhs
  /// output). Factors the constraint set on first use (cached). INVALID_ARGUMENT: vertex out of range,
  /// weight not finite or <= 0. INTERNAL: factorisation failure. Empty constraints = Solve.
  Status Solve(const PositionsXd& rhs, std::span<const PositionConstraint> constraints, PositionsXd& x) const;
  /// Factors (and caches) the matrix for a constraint set ahead of time, e.g. when a foot is planted.
  /// `vertices` and `weights` have the same length. Errors as Solve.
  Status PrepareConstraints(std::span<const std::uint32_t> vertices, std::span<const double> weights) const;
  /// Number of constrained factorisations currently cached.
  std::size_t cached_factorizations() const;

  /// Convenience: positions from 3x3 gradients relative to the reference pose (BuildRhs + Solve).
  PositionsXd Reconstruct(std::span<const Eigen::Matrix3d> gradients) const;
  /// Convenience: positions from target edges (BuildRhs + Solve).
  PositionsXd ReconstructFromEdges(std::span<const TriangleEdges> targets) const;

  /// Per-component vertex means of a pose (num_components() entries, metres).
  std::vector<Eigen::Vector3d> ComponentMeans(const PositionsXd& x) const;
  std::vector<Eigen::Vector3d> ComponentMeans(const FrameView& x) const;

  struct Factorization;  // implementation detail (poisson.cpp)
  struct Cache;

 private:
  PoissonSolver();
  friend struct PoissonSolverAccess;

  std::uint32_t num_vertices_ = 0;
  std::vector<Triangle> triangles_;
  /// Per triangle: area_k * M_k as (m00, m01, m11), and the reference edges.
  std::vector<Eigen::Vector3d> weighted_metric_;
  std::vector<TriangleEdges> reference_edges_;
  std::vector<std::uint32_t> component_;
  std::vector<std::uint32_t> component_size_;
  std::vector<std::uint32_t> component_pin_;  ///< lowest vertex of each component
  std::uint32_t num_components_ = 0;
  Eigen::SparseMatrix<double> laplacian_;
  std::vector<int> ordering_;                  ///< fill-reducing order: row of vertex v in every factorisation
  std::shared_ptr<const Factorization> base_;  ///< unconstrained (all components pinned)
  std::unique_ptr<Cache> cache_;
};

}  // namespace essgraph
