// Polygonisation of the body field: marching tetrahedra on the Freudenthal subdivision.
#include <string>
#include <unordered_map>

#include "body_internal.h"

namespace essgraph::body_detail {

StatusOr<TriMesh> MarchingTetrahedra(const BodyField& field, double h) {
  Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const RoundCone& c : field.cones()) {
    const double r = std::max(c.ra, c.rb);
    lo = lo.cwiseMin(c.a - Vector3d::Constant(r)).cwiseMin(c.b - Vector3d::Constant(r));
    hi = hi.cwiseMax(c.a + Vector3d::Constant(r)).cwiseMax(c.b + Vector3d::Constant(r));
  }
  const double margin = 2 * field.blend() + 2.5 * h;
  lo -= Vector3d::Constant(margin);
  hi += Vector3d::Constant(margin);
  const Eigen::Vector3i n = ((hi - lo) / h).array().ceil().cast<int>() + 1;
  const double total = double(n.x()) * n.y() * n.z();
  if (total > 2e7)
    return ResourceExhaustedError("body grid would have " + std::to_string(total) +
                                  " points (over 2e7): ask for fewer triangles or a smaller oversample");
  const int nx = n.x(), ny = n.y(), nz = n.z();
  auto index = [&](int i, int j, int k) { return (std::int64_t(k) * ny + j) * nx + i; };
  auto point = [&](std::int64_t g) {
    const int i = int(g % nx), j = int((g / nx) % ny), k = int(g / (std::int64_t(nx) * ny));
    return Vector3d(lo.x() + i * h, lo.y() + j * h, lo.z() + k * h);
  };

  std::vector<double> f(static_cast<std::size_t>(total));
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        double v = field(Vector3d(lo.x() + i * h, lo.y() + j * h, lo.z() + k * h));
        if (std::abs(v) < 1e-9 * h) v = 1e-9 * h;  // no grid value exactly on the surface
        f[index(i, j, k)] = v;
      }

  TriMesh mesh;
  std::unordered_map<std::uint64_t, std::uint32_t> edge_vertex;
  edge_vertex.reserve(static_cast<std::size_t>(total / 8));
  auto crossing = [&](std::int64_t ga, std::int64_t gb) -> std::uint32_t {
    if (ga > gb) std::swap(ga, gb);
    const std::uint64_t key = std::uint64_t(ga) * std::uint64_t(total) + std::uint64_t(gb);
    auto [it, inserted] = edge_vertex.try_emplace(key, static_cast<std::uint32_t>(mesh.pos.size()));
    if (inserted) {
      const double fa = f[ga], fb = f[gb];
      const double t = fa / (fa - fb);
      mesh.pos.push_back(point(ga) + t * (point(gb) - point(ga)));
    }
    return it->second;
  };
  auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, const Vector3d& grad) {
    const Vector3d nrm = (mesh.pos[b] - mesh.pos[a]).cross(mesh.pos[c] - mesh.pos[a]);
    if (nrm.dot(grad) >= 0)
      mesh.tri.push_back({a, b, c});
    else
      mesh.tri.push_back({a, c, b});
  };

  // Corners of a cube by bits (x = 1, y = 2, z = 4); the 6 tetrahedra 0 -> e_a -> e_a+e_b -> 7.
  static constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                                      {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        std::int64_t g[8];
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          g[c] = index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          (f[g[c]] < 0 ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        for (const auto& tet : kTets) {
          std::int64_t v[4];
          double fv[4];
          int inside[4], outside[4], ni = 0, no = 0;
          for (int q = 0; q < 4; ++q) {
            v[q] = g[tet[q]];
            fv[q] = f[v[q]];
            if (fv[q] < 0)
              inside[ni++] = q;
            else
              outside[no++] = q;
          }
          if (ni == 0 || no == 0) continue;
          // Gradient of the linear interpolant (the path 0 -> 1 -> 2 -> 3 steps one axis at a time).
          Vector3d grad;
          for (int q = 0; q < 3; ++q) {
            const int axis_bit = tet[q + 1] ^ tet[q];
            const int axis = axis_bit == 1 ? 0 : (axis_bit == 2 ? 1 : 2);
            grad[axis] = fv[q + 1] - fv[q];
          }
          if (ni == 1 || no == 1) {
            const int lone = ni == 1 ? inside[0] : outside[0];
            const int* others = ni == 1 ? outside : inside;
            // Sequenced: creating a crossing numbers its vertex, and the order in which a call's arguments
            // are evaluated is unspecified (gcc evaluated these right to left, clang left to right).
            const std::uint32_t c2 = crossing(v[lone], v[others[2]]);
            const std::uint32_t c1 = crossing(v[lone], v[others[1]]);
            const std::uint32_t c0 = crossing(v[lone], v[others[0]]);
            emit(c0, c1, c2, grad);
          } else {
            // Quad ac, ad, bd, bc (a, b inside; c, d outside), split by its shorter diagonal.
            const std::uint32_t ac = crossing(v[inside[0]], v[outside[0]]);
            const std::uint32_t ad = crossing(v[inside[0]], v[outside[1]]);
            const std::uint32_t bd = crossing(v[inside[1]], v[outside[1]]);
            const std::uint32_t bc = crossing(v[inside[1]], v[outside[0]]);
            if ((mesh.pos[ac] - mesh.pos[bd]).squaredNorm() <= (mesh.pos[ad] - mesh.pos[bc]).squaredNorm()) {
              emit(ac, ad, bd, grad);
              emit(ac, bd, bc, grad);
            } else {
              emit(ad, bd, bc, grad);
              emit(ad, bc, ac, grad);
            }
          }
        }
      }
  return mesh;
}

}  // namespace essgraph::body_detail
