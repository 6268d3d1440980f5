// Half-edge connectivity, edge flips and tangential relaxation onto the body field.
#include <string>

#include "body_internal.h"

namespace essgraph::body_detail {
namespace {

/// Sum over vertices of (valence - 6)^2 for the four vertices of a flip, before and after.
bool FlipImprovesValence(int va, int vb, int vc, int vd) {
  auto sq = [](int x) { return (x - 6) * (x - 6); };
  const int before = sq(va) + sq(vb) + sq(vc) + sq(vd);
  const int after = sq(va - 1) + sq(vb - 1) + sq(vc + 1) + sq(vd + 1);
  return after < before;
}

}  // namespace

StatusOr<HalfEdges> HalfEdges::Build(std::uint32_t num_vertices, const std::vector<Triangle>& tri) {
  HalfEdges he;
  he.tri_ = tri;
  const std::uint32_t nh = static_cast<std::uint32_t>(tri.size() * 3);
  he.opp_.assign(nh, kNone);
  he.out_.assign(num_vertices, kNone);
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(nh);
  for (std::uint32_t h = 0; h < nh; ++h) {
    const std::uint32_t u = he.from(h), w = he.to(h);
    keyed[h] = {(std::uint64_t(std::min(u, w)) << 32) | std::max(u, w), h};
    if (he.out_[u] == kNone) he.out_[u] = h;
  }
  std::sort(keyed.begin(), keyed.end());
  for (std::size_t i = 0; i < keyed.size();) {
    std::size_t j = i;
    while (j < keyed.size() && keyed[j].first == keyed[i].first) ++j;
    const std::uint32_t u = std::uint32_t(keyed[i].first >> 32), w = std::uint32_t(keyed[i].first);
    const std::string edge = "edge " + std::to_string(u) + "-" + std::to_string(w);
    if (j - i == 1) return FailedPreconditionError(edge + " is on a boundary (in one triangle only)");
    if (j - i > 2)
      return FailedPreconditionError(edge + " is non-manifold (in " + std::to_string(j - i) + " triangles)");
    const std::uint32_t h1 = keyed[i].second, h2 = keyed[i + 1].second;
    if (he.from(h1) == he.from(h2))
      return FailedPreconditionError(edge + " has inconsistently oriented triangles " + std::to_string(h1 / 3) +
                                     " and " + std::to_string(h2 / 3));
    he.Link(h1, h2);
    i = j;
  }
  return he;
}

/// Smallest angle (radians) of triangle pqr.
double MinAngle(const Vector3d& p, const Vector3d& q, const Vector3d& r) {
  auto angle = [](const Vector3d& o, const Vector3d& x, const Vector3d& y) {
    const Vector3d u = x - o, w = y - o;
    return std::atan2(u.cross(w).norm(), u.dot(w));
  };
  return std::min({angle(p, q, r), angle(q, r, p), angle(r, p, q)});
}

int FlipPass(HalfEdges& he, const std::vector<Vector3d>& pos, FlipRule rule) {
  int flips = 0;
  std::vector<int> valence(pos.size());
  for (std::uint32_t v = 0; v < pos.size(); ++v) valence[v] = he.Valence(v);
  for (std::uint32_t h = 0; h < he.num_half_edges(); ++h) {
    const std::uint32_t g = he.opp(h);
    if (g < h) continue;
    const std::uint32_t a = he.from(h), b = he.to(h), c = he.to(HalfEdges::next(h)), d = he.to(HalfEdges::next(g));
    if (c == d || valence[a] <= 3 || valence[b] <= 3) continue;
    const Vector3d &pa = pos[a], &pb = pos[b], &pc = pos[c], &pd = pos[d];
    const Vector3d n1 = (pb - pa).cross(pc - pa).normalized(), n2 = (pa - pb).cross(pd - pb).normalized();
    const Vector3d m1 = (pa - pc).cross(pd - pc).normalized(), m2 = (pb - pd).cross(pc - pd).normalized();
    if (!(n1.dot(n2) > 0.8) || !(m1.dot(m2) > 0.8) || !(m1.dot(n1 + n2) > 0) || !(m2.dot(n1 + n2) > 0)) continue;
    bool wanted = false;
    if (rule == FlipRule::kValence) {
      wanted = FlipImprovesValence(valence[a], valence[b], valence[c], valence[d]);
    } else {
      const double before = std::min(MinAngle(pa, pb, pc), MinAngle(pb, pa, pd));
      const double after = std::min(MinAngle(pc, pa, pd), MinAngle(pd, pb, pc));
      wanted = after > before + 1e-6;
    }
    if (!wanted || he.HasEdge(c, d)) continue;
    he.Flip(h);
    --valence[a];
    --valence[b];
    ++valence[c];
    ++valence[d];
    ++flips;
  }
  return flips;
}

/// Gauss-Seidel pass in vertex order: moves every vertex towards the centroid of its neighbours
/// within the tangent plane of the iso-surface (lambda of the way; normal = field gradient), then
/// newton_steps back onto F = 0. A move is kept only if every triangle around the vertex still faces
/// along the surface normal there (no folds).
void RelaxPass(const HalfEdges& he, const BodyField& field, double h, double lambda, int newton_steps,
               std::vector<Vector3d>& pos) {
  const double eps = 0.05 * h;
  BodyField::Subset near;
  for (std::uint32_t v = 0; v < pos.size(); ++v) {
    Vector3d c = Vector3d::Zero();
    int n = 0;
    he.ForEachNeighbour(v, [&](std::uint32_t w) {
      c += pos[w];
      ++n;
    });
    c /= n;
    field.Nearby(pos[v], 1.5 * h, near);
    const Vector3d nrm = field.Gradient(pos[v], eps, near).normalized();
    Vector3d d = c - pos[v];
    d -= nrm * nrm.dot(d);
    const Vector3d moved = field.Project(pos[v] + lambda * d, eps, newton_steps, near);
    if (!moved.allFinite()) continue;
    const Vector3d old = pos[v];
    pos[v] = moved;
    bool folded = false;
    std::uint32_t hv = he.out(v);
    do {
      const Triangle& t = he.triangles()[hv / 3];
      const Vector3d tn = (pos[t[1]] - pos[t[0]]).cross(pos[t[2]] - pos[t[0]]);
      if (!(tn.dot(nrm) > 0.2 * tn.norm())) folded = true;
      hv = he.rotate(hv);
    } while (hv != he.out(v) && !folded);
    if (folded) pos[v] = old;
  }
}

}  // namespace essgraph::body_detail
