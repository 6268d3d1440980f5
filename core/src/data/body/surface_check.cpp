// Closed-surface and genus-0 validation of triangle meshes.
#include <numbers>
#include <string>

#include "body_internal.h"

namespace essgraph {
namespace {

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::uint32_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t Find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Join(std::uint32_t a, std::uint32_t b) { parent[Find(a)] = Find(b); }
};

}  // namespace

using namespace body_detail;

StatusOr<SurfaceStats> CheckClosedSurface(const Topology& topology, const RestPositions& positions) {
  const std::uint32_t nv = topology.num_vertices;
  if (positions.rows() != Eigen::Index(nv))
    return InvalidArgumentError("surface has " + std::to_string(positions.rows()) + " positions for " +
                                std::to_string(nv) + " vertices");
  if (topology.triangles.empty()) return FailedPreconditionError("surface has no triangles");
  for (std::size_t t = 0; t < topology.triangles.size(); ++t) {
    const Triangle& tri = topology.triangles[t];
    for (std::uint32_t v : tri)
      if (v >= nv)
        return InvalidArgumentError("triangle " + std::to_string(t) + " references vertex " + std::to_string(v));
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
      return FailedPreconditionError("triangle " + std::to_string(t) + " repeats a vertex");
  }
  ESSGRAPH_ASSIGN_OR_RETURN(const HalfEdges he, HalfEdges::Build(nv, topology.triangles));
  SurfaceStats s;
  s.vertices = nv;
  s.triangles = topology.num_triangles();
  s.edges = he.num_half_edges() / 2;
  // Every vertex used, and its triangles form one fan (no pinched vertices).
  std::vector<int> outgoing(nv, 0);
  for (std::uint32_t h = 0; h < he.num_half_edges(); ++h) ++outgoing[he.from(h)];
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (outgoing[v] == 0) return FailedPreconditionError("vertex " + std::to_string(v) + " is in no triangle");
    if (he.Valence(v) != outgoing[v])
      return FailedPreconditionError("vertex " + std::to_string(v) + " is non-manifold (its " +
                                     std::to_string(outgoing[v]) + " triangles form more than one fan)");
  }
  UnionFind uf(nv);
  for (const Triangle& t : topology.triangles) {
    uf.Join(t[0], t[1]);
    uf.Join(t[1], t[2]);
  }
  for (std::uint32_t v = 0; v < nv; ++v)
    if (uf.Find(v) == v) ++s.components;
  s.euler = int(s.vertices) - int(s.edges) + int(s.triangles);
  s.min_area = std::numeric_limits<double>::infinity();
  s.min_angle_deg = 180;
  for (const Triangle& t : topology.triangles) {
    const Vector3d a = positions.row(t[0]).transpose(), b = positions.row(t[1]).transpose(),
                   c = positions.row(t[2]).transpose();
    s.volume += a.dot(b.cross(c)) / 6.0;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    s.area += area;
    s.min_area = std::min(s.min_area, area);
    s.min_angle_deg = std::min(s.min_angle_deg, MinAngle(a, b, c) * 180.0 / std::numbers::pi);
  }
  s.mean_area = s.area / s.triangles;
  return s;
}

StatusOr<SurfaceStats> ValidateClosedGenus0Surface(const Topology& topology, const RestPositions& positions,
                                                   double min_area_ratio) {
  ESSGRAPH_ASSIGN_OR_RETURN(SurfaceStats s, CheckClosedSurface(topology, positions));
  if (s.components != 1)
    return FailedPreconditionError("surface has " + std::to_string(s.components) + " connected components");
  if (s.euler != 2)
    return FailedPreconditionError("surface has Euler characteristic " + std::to_string(s.euler) + " (genus " +
                                   std::to_string((2 - s.euler) / 2) + "), expected 2 (genus 0)");
  if (!(s.volume > 0))
    return FailedPreconditionError("surface encloses signed volume " + std::to_string(s.volume) +
                                   " m^3: triangles do not face outwards");
  if (!(s.min_area >= min_area_ratio * s.mean_area))
    return FailedPreconditionError("smallest triangle has area " + std::to_string(s.min_area) + " m^2, below " +
                                   std::to_string(min_area_ratio) + " of the mean " + std::to_string(s.mean_area));
  return s;
}

}  // namespace essgraph
