// Private to the body generator (core/src/data/body/): the pieces its stages share. The public API is
// essgraph/data/body.h; every stage lives in its own file beside this header:
//   body_parts.cpp          joint names -> body parts -> default radii, stature, arms-out bind pose
//   round_cone_field.cpp    the bones as round cones, the implicit field around them
//   marching_tetrahedra.cpp polygonisation of the field's zero set
//   relax.cpp               half-edge connectivity, edge flips, tangential relaxation
//   decimate.cpp            topology-preserving shortest-edge collapses
//   surface_check.cpp       closed-surface and genus-0 validation
//   skin_weights.cpp        linear-blend-skinning weights from the cones
//   body.cpp                the pipeline: attempts, remeshing, GenerateBody
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <utility>
#include <vector>

#include "essgraph/data/body.h"

namespace essgraph::body_detail {

using Eigen::Vector3d;
inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// ------------------------------------------------------------------------------------------------
// Skeleton structure (body_parts.cpp).

/// Children of every joint, in joint order.
std::vector<std::vector<int>> ChildrenOf(const Skeleton& skel);

inline bool HasEndSite(const Joint& j) { return j.end_site.squaredNorm() > 0.0; }

/// Bind pose for a rest pose whose arms touch the body: every upper arm turned to point away from
/// the trunk, 45 degrees below horizontal (up = from the root towards the head). Identity elsewhere.
std::vector<Eigen::Quaterniond> ArmsOutBindRotations(const Skeleton& skel, double stature);

// ------------------------------------------------------------------------------------------------
// The implicit body: smooth union of round cones.

/// A tapered capsule: the convex hull of a sphere of radius ra at a and one of radius rb at b.
struct RoundCone {
  Vector3d a, b;
  double ra = 0, rb = 0;
  int owner = 0;  ///< joint whose bone this is
  // Precomputed (see Prepare): exact signed distance, after Inigo Quilez's round cone.
  Vector3d ba = Vector3d::Zero();
  double l2 = 0, rr = 0, a2 = 0, il2 = 0;
  bool sphere = false;  ///< degenerate: one sphere contains the other (or a == b)
  Vector3d c = Vector3d::Zero();
  double rs = 0;

  void Prepare() {
    ba = b - a;
    l2 = ba.squaredNorm();
    rr = ra - rb;
    a2 = l2 - rr * rr;
    sphere = !(a2 > 1e-12 * std::max(1.0, l2)) || l2 < 1e-14;
    if (sphere) {
      c = ra >= rb ? a : b;
      rs = std::max(ra, rb);
    } else {
      il2 = 1.0 / l2;
    }
  }

  double Distance(const Vector3d& p) const {
    if (sphere) return (p - c).norm() - rs;
    const Vector3d pa = p - a;
    const double y = pa.dot(ba);
    const double z = y - l2;
    const double x2 = (pa * l2 - ba * y).squaredNorm();
    const double y2 = y * y * l2;
    const double z2 = z * z * l2;
    const double k = Sign(rr) * rr * rr * x2;
    if (Sign(z) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
    if (Sign(y) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
    return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
  }

  static double Sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
};

/// The bones of a pose (global joint transforms g) as round cones: joint -> each child, joint -> end
/// site (shortened by its radius so the surface ends at the end site), a sphere for a lone joint.

/// The bones of a pose (global joint transforms g) as round cones: joint -> each child, joint -> end
/// site (shortened by its radius so the surface ends at the end site), a sphere for a lone joint.
std::vector<RoundCone> BoneCones(const Skeleton& skel, const std::vector<Eigen::Isometry3d>& g,
                                 const std::vector<double>& rj, const std::vector<double>& re);

/// Grid-free estimate of the surface area of the cones (overlaps counted twice), m^2.
double ConeAreaEstimate(const std::vector<RoundCone>& cones);

/// F(p) = smooth minimum of the cones' signed distances (negative inside), folded over the cones in
/// order with the cubic polynomial smin(a, b) = min(a, b) - k/6 * max(k - |a - b|, 0)^3 / k^3, which
/// is C2, touches the union only where two cones are within k of each other (fillets in armpits and
/// crotch), and swells a joint between two collinear bones by only k/6.
/// Local evaluation: a cone farther than min_i d_i + k from a point does not change F there, so
/// relaxation and projection work on the subset returned by Nearby().
class BodyField {
 public:
  using Subset = std::vector<std::uint16_t>;

  BodyField(std::vector<RoundCone> cones, double blend) : cones_(std::move(cones)), k_(blend) {
    all_.resize(cones_.size());
    std::iota(all_.begin(), all_.end(), std::uint16_t{0});
  }

  double operator()(const Vector3d& p) const { return Eval(p, all_); }

  double Eval(const Vector3d& p, const Subset& which) const {
    double m = std::numeric_limits<double>::infinity();
    for (const std::uint16_t i : which) {
      const double d = cones_[i].Distance(p);
      const double h = std::max(k_ - std::abs(m - d), 0.0) / k_;
      m = std::min(m, d) - h * h * h * k_ / 6.0;
    }
    return m;
  }

  /// The cones that matter anywhere within radius of p, in cone order: the others are at least 1.5 k
  /// farther than the nearest there, so leaving them out of the fold changes F by nothing (or, when
  /// several far cones blend among themselves first, by a negligible amount).
  void Nearby(const Vector3d& p, double radius, Subset& out) const {
    out.clear();
    double m = std::numeric_limits<double>::infinity();
    for (const RoundCone& c : cones_) m = std::min(m, c.Distance(p));
    for (std::size_t i = 0; i < cones_.size(); ++i)
      if (cones_[i].Distance(p) < m + 2 * radius + 1.5 * k_) out.push_back(static_cast<std::uint16_t>(i));
  }

  /// Forward-difference gradient with step eps, given f = F(p).
  Vector3d Gradient(const Vector3d& p, double f, double eps, const Subset& which) const {
    Vector3d g;
    for (int a = 0; a < 3; ++a) {
      Vector3d q = p;
      q[a] += eps;
      g[a] = (Eval(q, which) - f) / eps;
    }
    return g;
  }
  Vector3d Gradient(const Vector3d& p, double eps, const Subset& which) const {
    return Gradient(p, Eval(p, which), eps, which);
  }

  /// Newton steps along the gradient towards F = 0 (each step at most 4 eps long).
  Vector3d Project(Vector3d p, double eps, int steps, const Subset& which) const {
    for (int s = 0; s < steps; ++s) {
      const double f = Eval(p, which);
      const Vector3d g = Gradient(p, f, eps, which);
      const double g2 = g.squaredNorm();
      if (!(g2 > 1e-12)) break;
      Vector3d step = f / g2 * g;
      const double n = step.norm();
      if (n > 4 * eps) step *= 4 * eps / n;
      p -= step;
    }
    return p;
  }

  const std::vector<RoundCone>& cones() const { return cones_; }
  double blend() const { return k_; }

 private:
  std::vector<RoundCone> cones_;
  Subset all_;
  double k_;
};

// ------------------------------------------------------------------------------------------------
// Marching tetrahedra on the Freudenthal subdivision.

struct TriMesh {
  std::vector<Vector3d> pos;
  std::vector<Triangle> tri;
};

/// Samples the field on a regular grid covering the cones and extracts the zero set by marching
/// tetrahedra (6 tetrahedra per cube around the main diagonal, consistent across cubes), sharing
/// the vertex of every crossed grid edge. Triangles face towards increasing F (outwards).
StatusOr<TriMesh> MarchingTetrahedra(const BodyField& field, double h);

// ------------------------------------------------------------------------------------------------
// Half-edge connectivity, edge flips and tangential relaxation (relax.cpp).

/// Half-edge 3t+k of triangle t runs from corner k to corner k+1. Closed manifold meshes only.
class HalfEdges {
 public:
  /// Pairs every half-edge with its opposite. Fails on boundary, non-manifold or inconsistently
  /// oriented edges, naming the first one found.
  static StatusOr<HalfEdges> Build(std::uint32_t num_vertices, const std::vector<Triangle>& tri);

  std::uint32_t from(std::uint32_t h) const { return tri_[h / 3][h % 3]; }
  std::uint32_t to(std::uint32_t h) const { return tri_[h / 3][(h % 3 + 1) % 3]; }
  static std::uint32_t next(std::uint32_t h) { return h - h % 3 + (h % 3 + 1) % 3; }
  static std::uint32_t prev(std::uint32_t h) { return h - h % 3 + (h % 3 + 2) % 3; }
  std::uint32_t opp(std::uint32_t h) const { return opp_[h]; }
  std::uint32_t out(std::uint32_t v) const { return out_[v]; }
  /// Next outgoing half-edge around from(h) (clockwise seen from outside).
  std::uint32_t rotate(std::uint32_t h) const { return opp_[prev(h)]; }
  std::uint32_t num_half_edges() const { return static_cast<std::uint32_t>(opp_.size()); }
  const std::vector<Triangle>& triangles() const { return tri_; }

  int Valence(std::uint32_t v) const {
    int n = 0;
    std::uint32_t h = out_[v];
    do {
      ++n;
      h = rotate(h);
    } while (h != out_[v] && n < 100000);
    return n;
  }
  bool HasEdge(std::uint32_t u, std::uint32_t w) const {
    std::uint32_t h = out_[u];
    int guard = 0;
    do {
      if (to(h) == w) return true;
      h = rotate(h);
    } while (h != out_[u] && ++guard < 100000);
    return false;
  }
  template <class F>
  void ForEachNeighbour(std::uint32_t v, F&& fn) const {
    std::uint32_t h = out_[v];
    int guard = 0;
    do {
      fn(to(h));
      h = rotate(h);
    } while (h != out_[v] && ++guard < 100000);
  }

  /// Replaces the edge of h (a->b, triangles abc and bad) by c-d: triangles cad and dbc.
  void Flip(std::uint32_t h) {
    const std::uint32_t g = opp_[h];
    const std::uint32_t t1 = h / 3, t2 = g / 3;
    const std::uint32_t a = from(h), b = to(h), c = to(next(h)), d = to(next(g));
    const std::uint32_t o_bc = opp_[next(h)], o_ca = opp_[prev(h)];
    const std::uint32_t o_ad = opp_[next(g)], o_db = opp_[prev(g)];
    tri_[t1] = {c, a, d};
    tri_[t2] = {d, b, c};
    Link(3 * t1 + 0, o_ca);
    Link(3 * t1 + 1, o_ad);
    Link(3 * t1 + 2, 3 * t2 + 2);
    Link(3 * t2 + 0, o_db);
    Link(3 * t2 + 1, o_bc);
    out_[a] = 3 * t1 + 1;
    out_[b] = 3 * t2 + 1;
    out_[c] = 3 * t1 + 0;
    out_[d] = 3 * t2 + 0;
  }

 private:
  void Link(std::uint32_t x, std::uint32_t y) {
    opp_[x] = y;
    opp_[y] = x;
  }
  std::vector<Triangle> tri_;
  std::vector<std::uint32_t> opp_;
  std::vector<std::uint32_t> out_;
};

/// Smallest angle (radians) of triangle pqr.
double MinAngle(const Vector3d& p, const Vector3d& q, const Vector3d& r);

enum class FlipRule { kValence, kMinAngle };

/// One pass over all edges in index order. A flip must keep the two triangles nearly coplanar and
/// unfolded, must not create an existing edge or a vertex of valence < 3, and must either reduce the
/// valence deviation (kValence) or increase the smaller minimum angle of the pair (kMinAngle).
int FlipPass(HalfEdges& he, const std::vector<Vector3d>& pos, FlipRule rule);

/// Gauss-Seidel pass in vertex order: moves every vertex towards the centroid of its neighbours
/// within the tangent plane of the iso-surface (lambda of the way; normal = field gradient), then
/// newton_steps back onto F = 0. A move is kept only if every triangle around the vertex still faces
/// along the surface normal there (no folds).
void RelaxPass(const HalfEdges& he, const BodyField& field, double h, double lambda, int newton_steps,
               std::vector<Vector3d>& pos);

// ------------------------------------------------------------------------------------------------
// Decimation (decimate.cpp): shortest edge first, to the midpoint on the surface.

/// Collapses edges, shortest first, each to its midpoint projected onto F = 0, until at most target
/// triangles remain. Every collapse keeps a closed 2-manifold of the same genus (link condition,
/// valence >= 3) and is skipped if a surrounding triangle would turn by more than ~70 degrees or
/// degenerate. Deterministic: ties are broken by vertex index. h is the grid spacing.
void Decimate(TriMesh& mesh, const BodyField& field, double h, std::size_t target);

/// Whether the triangle with these corners should go.
using TrianglePredicate = std::function<bool(const Vector3d&, const Vector3d&, const Vector3d&)>;

/// Collapses an edge (the shortest that may go, under the same rules as Decimate) of every triangle
/// for which bad(triangle) holds, a few rounds.
void CollapseWhere(TriMesh& mesh, const BodyField& field, double h, const TrianglePredicate& bad);

// ------------------------------------------------------------------------------------------------
// Skinning weights (skin_weights.cpp).

/// Per vertex, weights decaying with the distance to each bone's capsule surface, among the nearest
/// bone and its parent and children; the 4 largest kept and renormalised.
void ComputeSkinWeights(const Skeleton& skel, const std::vector<RoundCone>& cones, const std::vector<double>& rj,
                        double sigma_frac, double min_sigma, SkinnedMesh& mesh);

}  // namespace essgraph::body_detail
