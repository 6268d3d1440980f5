#include "essgraph/synth/poisson.h"

#include <Eigen/Geometry>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <list>
#include <mutex>
#include <numeric>
#include <string>
#include <utility>

namespace essgraph {

using ConstraintKey = std::vector<std::pair<std::uint32_t, double>>;  // sorted by vertex, merged

struct PoissonSolver::Factorization {
  ConstraintKey key;
  /// Of the matrix with rows and columns in the solver's fill-reducing order (PoissonSolver::ordering_).
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::NaturalOrdering<int>> ldlt;
  std::vector<int> row_of;                ///< row of vertex v in the factor (a copy of the solver's ordering)
  std::vector<std::uint8_t> constrained;  ///< per component: placed by constraints (not pinned, not centred)
  /// The strictly lower factor L of the LDLT by rows (compressed: row i is entries [row_start[i],
  /// row_start[i + 1]) of col / val), and 1 / D: the solve's forward sweep reads rows, the backward sweep
  /// the columns of ldlt's own storage, so both are gathers (dot products) rather than scatters.
  std::vector<int> row_start, col;
  std::vector<double> val, inv_d;

  void PrepareSolve() {
    const auto& lm = ldlt.matrixL().nestedExpression();
    const Eigen::Index n = lm.cols();
    const int* outer = lm.outerIndexPtr();
    const int* nnz = lm.innerNonZeroPtr();
    const int* inner = lm.innerIndexPtr();
    const double* v = lm.valuePtr();
    row_start.assign(std::size_t(n + 1), 0);
    for (Eigen::Index j = 0; j < n; ++j)
      for (int p = outer[j], end = nnz ? outer[j] + nnz[j] : outer[j + 1]; p < end; ++p) ++row_start[inner[p] + 1];
    for (Eigen::Index i = 0; i < n; ++i) row_start[i + 1] += row_start[i];
    col.resize(std::size_t(row_start[n]));
    val.resize(col.size());
    std::vector<int> fill(row_start.begin(), row_start.end() - 1);
    for (Eigen::Index j = 0; j < n; ++j)  // increasing j: each row's columns come out sorted
      for (int p = outer[j], end = nnz ? outer[j] + nnz[j] : outer[j + 1]; p < end; ++p) {
        const int k = fill[inner[p]]++;
        col[k] = int(j);
        val[k] = v[p];
      }
    const Eigen::VectorXd d = ldlt.vectorD();  // returned by value: once, not per entry
    inv_d.resize(std::size_t(n));
    for (Eigen::Index j = 0; j < n; ++j) inv_d[std::size_t(j)] = 1.0 / d[j];
  }
};

struct PoissonSolver::Cache {
  mutable std::mutex mu;
  std::list<std::shared_ptr<const Factorization>> lru;  ///< most recently used first
};

struct PoissonSolverAccess {
  static StatusOr<std::shared_ptr<const PoissonSolver::Factorization>> Factor(const PoissonSolver& s,
                                                                              ConstraintKey key) {
    auto f = std::make_shared<PoissonSolver::Factorization>();
    f->constrained.assign(s.num_components_, 0);
    std::vector<double> diag_add(s.num_vertices_, 0.0);
    for (const auto& [v, w] : key) {
      f->constrained[s.component_[v]] = 1;
      diag_add[v] += w;
    }
    std::vector<std::uint8_t> pinned(s.num_vertices_, 0);
    for (std::uint32_t c = 0; c < s.num_components_; ++c)
      if (!f->constrained[c]) pinned[s.component_pin_[c]] = 1;

    // Same pattern as L; the pinned rows and columns become identity.
    Eigen::SparseMatrix<double> a = s.laplacian_;
    for (int col = 0; col < a.outerSize(); ++col) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(a, col); it; ++it) {
        const auto r = static_cast<std::size_t>(it.row());
        const auto cc = static_cast<std::size_t>(it.col());
        if (r == cc) {
          it.valueRef() = pinned[r] ? 1.0 : it.value() + diag_add[r];
        } else if (pinned[r] || pinned[cc]) {
          it.valueRef() = 0.0;
        }
      }
    }
    // Isolated (unreferenced) vertices have no diagonal entry in L: they are single-vertex components.
    // L stores every diagonal (see Create), so nothing to insert here.
    // Factored in the solver's cached order (the pattern is that of L for every constraint set).
    f->row_of = s.ordering_;
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm(Eigen::Index(s.num_vertices_));
    std::copy(s.ordering_.begin(), s.ordering_.end(), perm.indices().data());
    Eigen::SparseMatrix<double> pa;
    pa = a.twistedBy(perm);
    f->ldlt.compute(pa);
    if (f->ldlt.info() != Eigen::Success) {
      return InternalError(std::string("Poisson solver: sparse LDLT factorisation failed (") +
                           (f->ldlt.info() == Eigen::NumericalIssue ? "numerical issue, zero pivot" : "invalid input") +
                           ") for a " + std::to_string(s.num_vertices_) + "-vertex system with " +
                           std::to_string(key.size()) + " constrained vertices");
    }
    const double dmin = f->ldlt.vectorD().minCoeff();
    if (!(dmin > 0) || !f->ldlt.vectorD().allFinite()) {
      return InternalError("Poisson solver: the system matrix is not positive definite (smallest LDLT pivot " +
                           std::to_string(dmin) + "); the reference pose is probably too close to degenerate");
    }
    f->PrepareSolve();
    f->key = std::move(key);
    return std::shared_ptr<const PoissonSolver::Factorization>(std::move(f));
  }

  static StatusOr<ConstraintKey> MakeKey(const PoissonSolver& s, std::span<const std::uint32_t> vertices,
                                         std::span<const double> weights) {
    if (vertices.size() != weights.size())
      return InvalidArgumentError("Poisson constraints: " + std::to_string(vertices.size()) + " vertices but " +
                                  std::to_string(weights.size()) + " weights");
    ConstraintKey key;
    key.reserve(vertices.size());
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      if (vertices[i] >= s.num_vertices_)
        return InvalidArgumentError("Poisson constraint " + std::to_string(i) + ": vertex " +
                                    std::to_string(vertices[i]) + " out of range (" + std::to_string(s.num_vertices_) +
                                    " vertices)");
      if (!std::isfinite(weights[i]) || !(weights[i] > 0))
        return InvalidArgumentError("Poisson constraint " + std::to_string(i) + ": weight " +
                                    std::to_string(weights[i]) + " must be finite and > 0");
      key.emplace_back(vertices[i], weights[i]);
    }
    std::sort(key.begin(), key.end());
    ConstraintKey merged;
    for (const auto& kv : key) {
      if (!merged.empty() && merged.back().first == kv.first)
        merged.back().second += kv.second;
      else
        merged.push_back(kv);
    }
    return merged;
  }

  static StatusOr<std::shared_ptr<const PoissonSolver::Factorization>> Lookup(const PoissonSolver& s,
                                                                              ConstraintKey key) {
    {
      std::lock_guard<std::mutex> lock(s.cache_->mu);
      auto& lru = s.cache_->lru;
      for (auto it = lru.begin(); it != lru.end(); ++it) {
        if ((*it)->key == key) {
          lru.splice(lru.begin(), lru, it);
          return lru.front();
        }
      }
    }
    // Factor outside the lock (it is the expensive part); two threads may both factor the same new set,
    // which is wasteful but correct.
    auto f = Factor(s, std::move(key));
    if (!f.ok()) return f.status();
    std::lock_guard<std::mutex> lock(s.cache_->mu);
    auto& lru = s.cache_->lru;
    lru.push_front(*f);
    while (lru.size() > PoissonSolver::kConstraintCacheSize) lru.pop_back();
    return *f;
  }

  /// s -= sum_p val[p] y_{index[p]} over p in [begin, end) for the three coordinates of y (#V rows of
  /// kStride doubles, the fourth a pad so that a row is two SSE2 pairs). Two partial sums: one chain of
  /// dependent additions would make the sweep latency-bound (a row or column of L has ~20-40 entries).
  static constexpr std::ptrdiff_t kStride = 4;
  static void SubtractSparseDot(const int* index, const double* val, int begin, int end, const double* y, double* s) {
    double a[kStride] = {}, b[kStride] = {};
    int p = begin;
    for (; p + 1 < end; p += 2) {
      const double* yi = y + kStride * index[p];
      const double* yk = y + kStride * index[p + 1];
      for (int c = 0; c < kStride; ++c) {
        a[c] += val[p] * yi[c];
        b[c] += val[p + 1] * yk[c];
      }
    }
    if (p < end)
      for (int c = 0; c < kStride; ++c) a[c] += val[p] * y[kStride * index[p] + c];
    for (int c = 0; c < kStride; ++c) s[c] -= a[c] + b[c];
  }

  /// x = A^-1 b with A = P^T L D L^T P from the LDLT, all three coordinates in one pass over L (Eigen's
  /// solve walks L once per right-hand-side column; interleaving the columns reads L once per sweep).
  /// Forward by the rows of L, backward by its columns: both sweeps are dot products.
  static void InterleavedSolve(const PoissonSolver::Factorization& f, const PositionsXd& b, PositionsXd& x) {
    const auto& lm = f.ldlt.matrixL().nestedExpression();  // strictly lower, column-major (unit diagonal implied)
    const std::vector<int>& perm = f.row_of;
    const Eigen::Index n = b.rows();
    std::vector<double> y(std::size_t(kStride * n), 0.0);
    for (Eigen::Index i = 0; i < n; ++i) {
      double* yi = &y[std::size_t(kStride * perm[i])];
      yi[0] = b(i, 0);
      yi[1] = b(i, 1);
      yi[2] = b(i, 2);
    }
    double* yp = y.data();
    for (Eigen::Index i = 0; i < n; ++i)  // L y = b
      SubtractSparseDot(f.col.data(), f.val.data(), f.row_start[i], f.row_start[i + 1], yp, yp + kStride * i);
    const int* outer = lm.outerIndexPtr();
    const int* nnz = lm.innerNonZeroPtr();       // null when compressed
    for (Eigen::Index j = n - 1; j >= 0; --j) {  // L^T x = D^-1 y
      double* yj = yp + kStride * j;
      for (int c = 0; c < kStride; ++c) yj[c] *= f.inv_d[std::size_t(j)];
      SubtractSparseDot(lm.innerIndexPtr(), lm.valuePtr(), outer[j], nnz ? outer[j] + nnz[j] : outer[j + 1], yp, yj);
    }
    x.resize(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double* yi = &y[std::size_t(kStride * perm[i])];
      x(i, 0) = yi[0];
      x(i, 1) = yi[1];
      x(i, 2) = yi[2];
    }
  }

  static void SolveWith(const PoissonSolver& s, const PoissonSolver::Factorization& f, PositionsXd& b, PositionsXd& x) {
    for (std::uint32_t c = 0; c < s.num_components_; ++c)
      if (!f.constrained[c]) b.row(s.component_pin_[c]).setZero();
    InterleavedSolve(f, b, x);
    // Gauge: every unconstrained component to zero vertex mean.
    std::vector<Eigen::Vector3d> sum(s.num_components_, Eigen::Vector3d::Zero());
    for (std::uint32_t v = 0; v < s.num_vertices_; ++v) sum[s.component_[v]] += x.row(v).transpose();
    for (std::uint32_t c = 0; c < s.num_components_; ++c) sum[c] /= double(s.component_size_[c]);
    for (std::uint32_t v = 0; v < s.num_vertices_; ++v) {
      const std::uint32_t c = s.component_[v];
      if (!f.constrained[c]) x.row(v) -= sum[c].transpose();
    }
  }
};

namespace {

using Permutation = Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int>;

/// Geometric nested dissection of the reference mesh: split the vertices at the median of the longest
/// axis of their bounding box, the separator being the vertices of the upper half with a neighbour in
/// the lower half; order the halves recursively, then the separator. Small parts keep their order.
void NestedDissection(const Eigen::SparseMatrix<double>& pattern, const FrameView& x, std::vector<int>& verts,
                      std::vector<int>& side, int& stamp, std::vector<int>& order) {
  constexpr std::size_t kLeaf = 16;
  if (verts.size() <= kLeaf) {
    order.insert(order.end(), verts.begin(), verts.end());
    return;
  }
  Eigen::Vector3f lo = x.row(verts[0]).transpose(), hi = lo;
  for (int v : verts) {
    lo = lo.cwiseMin(x.row(v).transpose());
    hi = hi.cwiseMax(x.row(v).transpose());
  }
  Eigen::Index axis = 0;
  (hi - lo).maxCoeff(&axis);
  const auto mid = verts.begin() + std::ptrdiff_t(verts.size() / 2);
  std::nth_element(verts.begin(), mid, verts.end(), [&](int a, int b) { return x(a, axis) < x(b, axis); });
  const float median = x(*mid, axis);
  const int lower = ++stamp, upper = ++stamp;
  for (int v : verts) side[std::size_t(v)] = x(v, axis) < median ? lower : upper;
  std::vector<int> low, high, separator;
  for (int v : verts) {
    if (side[std::size_t(v)] == lower) {
      low.push_back(v);
      continue;
    }
    bool touches = false;
    for (Eigen::SparseMatrix<double>::InnerIterator it(pattern, v); it && !touches; ++it)
      touches = side[std::size_t(it.row())] == lower;
    (touches ? separator : high).push_back(v);
  }
  if (low.empty() || high.empty()) {  // coincident coordinates: nothing to split
    order.insert(order.end(), verts.begin(), verts.end());
    return;
  }
  for (int v : separator) side[std::size_t(v)] = 0;
  verts.clear();
  verts.shrink_to_fit();
  NestedDissection(pattern, x, low, side, stamp, order);
  NestedDissection(pattern, x, high, side, stamp, order);
  order.insert(order.end(), separator.begin(), separator.end());
}

/// Row of each vertex in the factor: AMD (Eigen's) of L's pattern.
std::vector<int> AmdOrder(const Eigen::SparseMatrix<double>& laplacian) {
  Permutation pinv;
  Eigen::AMDOrdering<int>()(laplacian, pinv);  // pinv: the vertex at each row
  const Permutation p = pinv.inverse();
  return std::vector<int>(p.indices().data(), p.indices().data() + p.size());
}

std::vector<int> NestedDissectionOrder(const Eigen::SparseMatrix<double>& laplacian, const FrameView& x) {
  const std::size_t n = std::size_t(laplacian.rows());
  std::vector<int> verts(n, 0), side(n, 0), order, row_of(n, 0);
  std::iota(verts.begin(), verts.end(), 0);
  order.reserve(n);
  int stamp = 0;
  NestedDissection(laplacian, x, verts, side, stamp, order);
  for (std::size_t i = 0; i < n; ++i) row_of[std::size_t(order[i])] = int(i);
  return row_of;
}

/// Number of entries of the strictly lower factor of L's pattern in the order row_of (the elimination
/// tree walk of Davis' LDL symbolic analysis, O(that number)).
std::size_t FactorEntries(const Eigen::SparseMatrix<double>& pattern, const std::vector<int>& row_of) {
  const std::size_t n = row_of.size();
  std::vector<int> vertex_at(n, 0), parent(n, -1), flag(n, -1);
  for (std::size_t v = 0; v < n; ++v) vertex_at[std::size_t(row_of[v])] = int(v);
  std::size_t count = 0;
  for (int k = 0; k < int(n); ++k) {
    flag[std::size_t(k)] = k;
    for (Eigen::SparseMatrix<double>::InnerIterator it(pattern, vertex_at[std::size_t(k)]); it; ++it) {
      for (int i = row_of[std::size_t(it.row())]; i < k && flag[std::size_t(i)] != k; i = parent[std::size_t(i)]) {
        if (parent[std::size_t(i)] == -1) parent[std::size_t(i)] = k;
        ++count;  // L(k, i) is an entry
        flag[std::size_t(i)] = k;
      }
    }
  }
  return count;
}

}  // namespace

PoissonSolver::PoissonSolver() : cache_(std::make_unique<Cache>()) {}
PoissonSolver::PoissonSolver(PoissonSolver&&) noexcept = default;
PoissonSolver& PoissonSolver::operator=(PoissonSolver&&) noexcept = default;
PoissonSolver::~PoissonSolver() = default;

StatusOr<PoissonSolver> PoissonSolver::Create(const Topology& topology, const FrameView& reference) {
  const std::uint32_t nv = topology.num_vertices;
  if (reference.rows() != Eigen::Index(nv))
    return InvalidArgumentError("Poisson solver: reference pose has " + std::to_string(reference.rows()) +
                                " vertices, topology has " + std::to_string(nv));
  if (nv == 0) return InvalidArgumentError("Poisson solver: empty topology");
  if (!reference.allFinite()) return InvalidArgumentError("Poisson solver: reference pose has a non-finite coordinate");
  Eigen::Vector3d lo = reference.colwise().minCoeff().cast<double>().transpose();
  Eigen::Vector3d hi = reference.colwise().maxCoeff().cast<double>().transpose();
  const double diag = (hi - lo).norm();
  const double min_area = 1e-12 * diag * diag;

  PoissonSolver s;
  s.num_vertices_ = nv;
  s.triangles_ = topology.triangles;
  const std::size_t nf = s.triangles_.size();
  s.weighted_metric_.resize(nf);
  s.reference_edges_.resize(nf);

  // Components by union-find over triangles.
  std::vector<std::uint32_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };

  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(9 * nf + nv);
  for (std::size_t k = 0; k < nf; ++k) {
    const Triangle& t = s.triangles_[k];
    for (int i = 0; i < 3; ++i)
      if (t[i] >= nv)
        return InvalidArgumentError("Poisson solver: triangle " + std::to_string(k) + " has vertex index " +
                                    std::to_string(t[i]) + " out of range (" + std::to_string(nv) + " vertices)");
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      return InvalidArgumentError("Poisson solver: triangle " + std::to_string(k) + " repeats a vertex");
    const Eigen::Vector3d r1 = reference.row(t[0]).cast<double>().transpose();
    const Eigen::Vector3d r2 = reference.row(t[1]).cast<double>().transpose();
    const Eigen::Vector3d r3 = reference.row(t[2]).cast<double>().transpose();
    const Eigen::Vector3d e1 = r1 - r3, e2 = r2 - r3;
    const double double_area = e1.cross(e2).norm();
    if (!(0.5 * double_area > min_area) || !(double_area > 0))
      return InvalidArgumentError("Poisson solver: triangle " + std::to_string(k) +
                                  " is degenerate in the reference pose (area " + std::to_string(0.5 * double_area) +
                                  " m^2)");
    s.reference_edges_[k].col(0) = e1;
    s.reference_edges_[k].col(1) = e2;
    // area * (E0^T E0)^-1 = [[g22, -g12], [-g12, g11]] / (2 * double_area), det(E0^T E0) = double_area^2.
    const double inv = 1.0 / (2.0 * double_area);
    const double m00 = e2.squaredNorm() * inv, m01 = -e1.dot(e2) * inv, m11 = e1.squaredNorm() * inv;
    s.weighted_metric_[k] = Eigen::Vector3d(m00, m01, m11);
    // Local stiffness C^T W C, C = [[1, 0, -1], [0, 1, -1]].
    const double k02 = -(m00 + m01), k12 = -(m01 + m11), k22 = m00 + 2 * m01 + m11;
    const int a = int(t[0]), b = int(t[1]), c = int(t[2]);
    trip.emplace_back(a, a, m00);
    trip.emplace_back(b, b, m11);
    trip.emplace_back(c, c, k22);
    trip.emplace_back(a, b, m01);
    trip.emplace_back(b, a, m01);
    trip.emplace_back(a, c, k02);
    trip.emplace_back(c, a, k02);
    trip.emplace_back(b, c, k12);
    trip.emplace_back(c, b, k12);
    parent[find(t[0])] = find(t[1]);
    parent[find(t[1])] = find(t[2]);
  }
  // Every diagonal entry present (explicit zeros for unreferenced vertices), so pinning only edits values.
  for (std::uint32_t v = 0; v < nv; ++v) trip.emplace_back(int(v), int(v), 0.0);
  s.laplacian_.resize(nv, nv);
  s.laplacian_.setFromTriplets(trip.begin(), trip.end());
  s.laplacian_.makeCompressed();

  s.component_.assign(nv, 0);
  std::vector<std::uint32_t> root_to_comp(nv, UINT32_MAX);
  for (std::uint32_t v = 0; v < nv; ++v) {  // increasing v: the pin is the lowest vertex of its component
    const std::uint32_t r = find(v);
    if (root_to_comp[r] == UINT32_MAX) {
      root_to_comp[r] = s.num_components_++;
      s.component_pin_.push_back(v);
      s.component_size_.push_back(0);
    }
    s.component_[v] = root_to_comp[r];
    ++s.component_size_[s.component_[v]];
  }

  // Fill-reducing order, chosen once and kept for every constraint set (same pattern): AMD or geometric
  // nested dissection of the reference pose, whichever factor has fewer entries (the solve's cost).
  // (Counted symbolically; on the capped tube of interpolation_bench nested dissection has 25% fewer
  // entries than AMD, on the crane capture 2.3x more.)
  s.ordering_ = AmdOrder(s.laplacian_);
  std::vector<int> nd = NestedDissectionOrder(s.laplacian_, reference);
  if (FactorEntries(s.laplacian_, nd) < FactorEntries(s.laplacian_, s.ordering_)) s.ordering_ = std::move(nd);
  auto base = PoissonSolverAccess::Factor(s, {});
  if (!base.ok()) return base.status();
  s.base_ = *base;
  return s;
}

TriangleEdges PoissonSolver::reference_edges(std::uint32_t k) const { return reference_edges_[k]; }

void PoissonSolver::BuildRhs(std::span<const TriangleEdges> targets, PositionsXd& rhs) const {
  assert(targets.size() == triangles_.size());
  rhs.setZero(num_vertices_, 3);
  const std::size_t nf = triangles_.size();
  for (std::size_t k = 0; k < nf; ++k) {
    const Eigen::Vector3d& m = weighted_metric_[k];
    const TriangleEdges& e = targets[k];
    // Rows of W E*^T: W = [[m0, m1], [m1, m2]].
    const Eigen::Vector3d row0 = m[0] * e.col(0) + m[1] * e.col(1);
    const Eigen::Vector3d row1 = m[1] * e.col(0) + m[2] * e.col(1);
    const Triangle& t = triangles_[k];
    rhs.row(t[0]) += row0.transpose();
    rhs.row(t[1]) += row1.transpose();
    rhs.row(t[2]) -= (row0 + row1).transpose();
  }
}

void PoissonSolver::BuildRhsFromGradients(std::span<const Eigen::Matrix3d> gradients, PositionsXd& rhs) const {
  assert(gradients.size() == triangles_.size());
  std::vector<TriangleEdges> targets(triangles_.size());
  for (std::size_t k = 0; k < targets.size(); ++k) targets[k] = gradients[k] * reference_edges_[k];
  BuildRhs(targets, rhs);
}

void PoissonSolver::Solve(const PositionsXd& rhs, PositionsXd& x) const {
  assert(rhs.rows() == Eigen::Index(num_vertices_));
  PositionsXd b = rhs;
  PoissonSolverAccess::SolveWith(*this, *base_, b, x);
}

Status PoissonSolver::Solve(const PositionsXd& rhs, std::span<const PositionConstraint> constraints,
                            PositionsXd& x) const {
  if (constraints.empty()) {
    Solve(rhs, x);
    return Status::Ok();
  }
  if (rhs.rows() != Eigen::Index(num_vertices_))
    return InvalidArgumentError("Poisson solve: rhs has " + std::to_string(rhs.rows()) + " rows, expected " +
                                std::to_string(num_vertices_));
  std::vector<std::uint32_t> vertices;
  std::vector<double> weights;
  vertices.reserve(constraints.size());
  weights.reserve(constraints.size());
  for (const auto& c : constraints) {
    vertices.push_back(c.vertex);
    weights.push_back(c.weight);
    if (!c.position.allFinite())
      return InvalidArgumentError("Poisson constraint on vertex " + std::to_string(c.vertex) +
                                  ": non-finite target position");
  }
  ESSGRAPH_ASSIGN_OR_RETURN(ConstraintKey key, PoissonSolverAccess::MakeKey(*this, vertices, weights));
  ESSGRAPH_ASSIGN_OR_RETURN(auto f, PoissonSolverAccess::Lookup(*this, std::move(key)));
  PositionsXd b = rhs;
  for (const auto& c : constraints) b.row(c.vertex) += c.weight * c.position.transpose();
  PoissonSolverAccess::SolveWith(*this, *f, b, x);
  return Status::Ok();
}

Status PoissonSolver::PrepareConstraints(std::span<const std::uint32_t> vertices,
                                         std::span<const double> weights) const {
  if (vertices.empty()) return Status::Ok();
  ESSGRAPH_ASSIGN_OR_RETURN(ConstraintKey key, PoissonSolverAccess::MakeKey(*this, vertices, weights));
  ESSGRAPH_ASSIGN_OR_RETURN(auto f, PoissonSolverAccess::Lookup(*this, std::move(key)));
  (void)f;
  return Status::Ok();
}

std::size_t PoissonSolver::cached_factorizations() const {
  std::lock_guard<std::mutex> lock(cache_->mu);
  return cache_->lru.size();
}

PositionsXd PoissonSolver::Reconstruct(std::span<const Eigen::Matrix3d> gradients) const {
  PositionsXd rhs, x;
  BuildRhsFromGradients(gradients, rhs);
  Solve(rhs, x);
  return x;
}

PositionsXd PoissonSolver::ReconstructFromEdges(std::span<const TriangleEdges> targets) const {
  PositionsXd rhs, x;
  BuildRhs(targets, rhs);
  Solve(rhs, x);
  return x;
}

std::vector<Eigen::Vector3d> PoissonSolver::ComponentMeans(const PositionsXd& x) const {
  assert(x.rows() == Eigen::Index(num_vertices_));
  std::vector<Eigen::Vector3d> sum(num_components_, Eigen::Vector3d::Zero());
  for (std::uint32_t v = 0; v < num_vertices_; ++v) sum[component_[v]] += x.row(v).transpose();
  for (std::uint32_t c = 0; c < num_components_; ++c) sum[c] /= double(component_size_[c]);
  return sum;
}

std::vector<Eigen::Vector3d> PoissonSolver::ComponentMeans(const FrameView& x) const {
  assert(x.rows() == Eigen::Index(num_vertices_));
  std::vector<Eigen::Vector3d> sum(num_components_, Eigen::Vector3d::Zero());
  for (std::uint32_t v = 0; v < num_vertices_; ++v) sum[component_[v]] += x.row(v).cast<double>().transpose();
  for (std::uint32_t c = 0; c < num_components_; ++c) sum[c] /= double(component_size_[c]);
  return sum;
}

}  // namespace essgraph
