// Decimation of the body mesh: topology-preserving shortest-edge collapses.
#include <array>
#include <iterator>
#include <queue>

#include "body_internal.h"

namespace essgraph::body_detail {
namespace {

/// One decimation run over a mesh (see Decimate and CollapseWhere in body_internal.h).
class Decimator {
 public:
  Decimator(TriMesh& mesh, const BodyField& field, double h) : m_(mesh), field_(field), h_(h) {
    vt_.resize(m_.pos.size());
    for (std::uint32_t t = 0; t < m_.tri.size(); ++t)
      for (std::uint32_t v : m_.tri[t]) vt_[v].push_back(t);
    tri_alive_.assign(m_.tri.size(), 1);
    vert_alive_.assign(m_.pos.size(), 1);
    stamp_.assign(m_.pos.size(), 0);
    for (const Triangle& t : m_.tri)
      for (int k = 0; k < 3; ++k)
        if (t[k] < t[(k + 1) % 3]) Push(t[k], t[(k + 1) % 3]);
  }

  /// Collapses an edge (the shortest that may go) of every triangle for which bad(triangle) holds,
  /// a few rounds.
  template <class Bad>
  void CollapseWhere(const Bad& bad) {
    for (int round = 0; round < 3; ++round) {
      int done = 0;
      for (std::uint32_t t = 0; t < m_.tri.size(); ++t) {
        if (!tri_alive_[t]) continue;
        const Triangle tr = m_.tri[t];
        if (!bad(m_.pos[tr[0]], m_.pos[tr[1]], m_.pos[tr[2]])) continue;
        std::array<std::pair<double, int>, 3> edges;
        for (int k = 0; k < 3; ++k) edges[k] = {(m_.pos[tr[k]] - m_.pos[tr[(k + 1) % 3]]).squaredNorm(), k};
        std::sort(edges.begin(), edges.end());
        for (const auto& [len2, k] : edges) {
          if (Collapse(std::min(tr[k], tr[(k + 1) % 3]), std::max(tr[k], tr[(k + 1) % 3]))) {
            ++done;
            break;
          }
        }
      }
      if (done == 0) break;
    }
    Compact();
  }

  void Run(std::size_t target) {
    std::size_t alive = m_.tri.size();
    while (alive > target && !queue_.empty()) {
      const Entry e = queue_.top();
      queue_.pop();
      if (!vert_alive_[e.a] || !vert_alive_[e.b] || stamp_[e.a] != e.sa || stamp_[e.b] != e.sb) continue;
      if (Collapse(e.a, e.b)) alive -= 2;
    }
    Compact();
  }

 private:
  struct Entry {
    double len2;
    std::uint32_t a, b, sa, sb;
    bool operator<(const Entry& o) const {  // priority_queue is a max-heap: invert
      if (len2 != o.len2) return len2 > o.len2;
      if (a != o.a) return a > o.a;
      return b > o.b;
    }
  };

  void Push(std::uint32_t a, std::uint32_t b) {
    queue_.push({(m_.pos[a] - m_.pos[b]).squaredNorm(), a, b, stamp_[a], stamp_[b]});
  }

  /// Sorted distinct neighbours of v.
  void Ring(std::uint32_t v, std::vector<std::uint32_t>& out) const {
    out.clear();
    for (std::uint32_t t : vt_[v])
      for (std::uint32_t w : m_.tri[t])
        if (w != v) out.push_back(w);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  bool Collapse(std::uint32_t a, std::uint32_t b) {
    Ring(a, ring_a_);
    Ring(b, ring_b_);
    shared_.clear();
    std::set_intersection(ring_a_.begin(), ring_a_.end(), ring_b_.begin(), ring_b_.end(), std::back_inserter(shared_));
    // The two triangles on the edge, and the link condition: a and b share exactly their apexes.
    std::uint32_t edge_tris[2], n_edge = 0;
    for (std::uint32_t t : vt_[a]) {
      const Triangle& tr = m_.tri[t];
      if (tr[0] == b || tr[1] == b || tr[2] == b) {
        if (n_edge == 2) return false;
        edge_tris[n_edge++] = t;
      }
    }
    if (n_edge != 2 || shared_.size() != 2) return false;
    for (std::uint32_t c : shared_)
      if (vt_[c].size() <= 3) return false;                  // would drop to valence 2
    if (ring_a_.size() + ring_b_.size() <= 6) return false;  // a tetrahedron cannot shrink further

    BodyField::Subset near;
    Vector3d p = 0.5 * (m_.pos[a] + m_.pos[b]);
    field_.Nearby(p, h_, near);
    p = field_.Project(p, 0.05 * h_, 2, near);
    if (!p.allFinite()) return false;
    // No surrounding triangle may flip or degenerate.
    for (std::uint32_t v : {a, b})
      for (std::uint32_t t : vt_[v]) {
        if (t == edge_tris[0] || t == edge_tris[1]) continue;
        const Triangle& tr = m_.tri[t];
        Vector3d q[3];
        for (int k = 0; k < 3; ++k) q[k] = (tr[k] == a || tr[k] == b) ? p : m_.pos[tr[k]];
        const Vector3d before = (m_.pos[tr[1]] - m_.pos[tr[0]]).cross(m_.pos[tr[2]] - m_.pos[tr[0]]);
        const Vector3d after = (q[1] - q[0]).cross(q[2] - q[0]);
        if (!(after.dot(before) > 0.35 * after.norm() * before.norm())) return false;
        if (!(MinAngle(q[0], q[1], q[2]) > 0.05)) return false;
      }

    for (std::uint32_t t : {edge_tris[0], edge_tris[1]}) {
      tri_alive_[t] = 0;
      for (std::uint32_t v : m_.tri[t]) std::erase(vt_[v], t);
    }
    for (std::uint32_t t : vt_[a]) {
      for (std::uint32_t& v : m_.tri[t])
        if (v == a) v = b;
      vt_[b].push_back(t);
    }
    vt_[a].clear();
    vert_alive_[a] = 0;
    m_.pos[b] = p;
    ++stamp_[b];
    Ring(b, ring_b_);
    for (std::uint32_t w : ring_b_) Push(std::min(b, w), std::max(b, w));
    return true;
  }

  void Compact() {
    std::vector<std::uint32_t> remap(m_.pos.size(), kNone);
    std::vector<Vector3d> pos;
    for (std::uint32_t v = 0; v < m_.pos.size(); ++v)
      if (vert_alive_[v] && !vt_[v].empty()) {
        remap[v] = static_cast<std::uint32_t>(pos.size());
        pos.push_back(m_.pos[v]);
      }
    std::vector<Triangle> tri;
    for (std::uint32_t t = 0; t < m_.tri.size(); ++t)
      if (tri_alive_[t]) tri.push_back({remap[m_.tri[t][0]], remap[m_.tri[t][1]], remap[m_.tri[t][2]]});
    m_.pos = std::move(pos);
    m_.tri = std::move(tri);
  }

  TriMesh& m_;
  const BodyField& field_;
  double h_;
  std::vector<std::vector<std::uint32_t>> vt_;
  std::vector<char> tri_alive_, vert_alive_;
  std::vector<std::uint32_t> stamp_;
  std::priority_queue<Entry> queue_;
  std::vector<std::uint32_t> ring_a_, ring_b_, shared_;
};

}  // namespace

void Decimate(TriMesh& mesh, const BodyField& field, double h, std::size_t target) {
  Decimator(mesh, field, h).Run(target);
}

void CollapseWhere(TriMesh& mesh, const BodyField& field, double h, const TrianglePredicate& bad) {
  Decimator(mesh, field, h).CollapseWhere(bad);
}

}  // namespace essgraph::body_detail
