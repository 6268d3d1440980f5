#include "essgraph/data/dataset.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "essgraph/util/file_util.h"

namespace essgraph {

void Clip::append_frame(const FramePositions& p) {
  assert(p.rows() == num_vertices);
  positions.insert(positions.end(), p.data(), p.data() + p.size());
  ++num_frames;
}

bool Clip::has_label(const std::string& label) const {
  return std::find(labels.begin(), labels.end(), label) != labels.end();
}

std::uint32_t Dataset::num_frames() const {
  std::uint32_t n = 0;
  for (const Clip& c : clips) n += c.num_frames;
  return n;
}

std::vector<std::uint32_t> Dataset::clip_frame_counts() const {
  std::vector<std::uint32_t> n;
  n.reserve(clips.size());
  for (const Clip& c : clips) n.push_back(c.num_frames);
  return n;
}

FrameId Dataset::first_frame(ClipId c) const {
  std::uint32_t n = 0;
  for (std::uint32_t i = 0; i < c.value; ++i) n += clips[i].num_frames;
  return FrameId(n);
}

ClipFrame Dataset::locate(FrameId f) const {
  std::uint32_t rest = f.value;
  for (std::uint32_t c = 0; c < clips.size(); ++c) {
    if (rest < clips[c].num_frames) return {ClipId(c), rest};
    rest -= clips[c].num_frames;
  }
  assert(false && "frame out of range");
  return {};
}

FrameView Dataset::frame(FrameId f) const { return frame(locate(f)); }

const Clip* Dataset::find_clip(const std::string& name) const {
  for (const Clip& c : clips)
    if (c.name == name) return &c;
  return nullptr;
}

Status ValidateDataset(const Dataset& ds) {
  const std::uint32_t nv = ds.topology.num_vertices;
  if (nv < 3) return InvalidArgumentError("dataset '" + ds.name + "' has " + std::to_string(nv) + " vertices");
  if (ds.topology.triangles.empty()) return InvalidArgumentError("dataset '" + ds.name + "' has no triangles");
  for (std::size_t t = 0; t < ds.topology.triangles.size(); ++t) {
    const Triangle& tri = ds.topology.triangles[t];
    for (std::uint32_t v : tri)
      if (v >= nv)
        return InvalidArgumentError("triangle " + std::to_string(t) + " references vertex " + std::to_string(v) +
                                    " but there are " + std::to_string(nv) + " vertices");
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
      return InvalidArgumentError("triangle " + std::to_string(t) + " repeats a vertex");
  }
  if (ds.clips.empty()) return InvalidArgumentError("dataset '" + ds.name + "' has no clips");
  for (const Clip& c : ds.clips) {
    if (c.num_vertices != nv)
      return InvalidArgumentError("clip '" + c.name + "' has " + std::to_string(c.num_vertices) +
                                  " vertices, the topology has " + std::to_string(nv));
    if (c.num_frames == 0) return InvalidArgumentError("clip '" + c.name + "' has no frames");
    if (c.positions.size() != std::size_t(c.num_frames) * nv * 3)
      return InternalError("clip '" + c.name + "' storage does not match its frame count");
    if (!(c.fps > 0) || !std::isfinite(c.fps))
      return InvalidArgumentError("clip '" + c.name + "' has frame rate " + std::to_string(c.fps));
    for (std::size_t i = 0; i < c.positions.size(); ++i)
      if (!std::isfinite(c.positions[i])) {
        const std::size_t f = i / (std::size_t(nv) * 3), v = (i / 3) % nv;
        return InvalidArgumentError("clip '" + c.name + "' frame " + std::to_string(f) + " vertex " +
                                    std::to_string(v) + " has a non-finite coordinate");
      }
  }
  // Degenerate rest triangles make deformation gradients undefined: reject them here.
  const FrameView f0 = ds.clips[0].frame(0);
  const auto [lo, hi] = BoundingBox(ds);
  const double diag = (hi - lo).norm();
  const double min_area = 1e-12 * diag * diag;
  for (std::size_t t = 0; t < ds.topology.triangles.size(); ++t) {
    const Triangle& tri = ds.topology.triangles[t];
    const Eigen::Vector3d a = f0.row(tri[0]).cast<double>(), b = f0.row(tri[1]).cast<double>(),
                          c = f0.row(tri[2]).cast<double>();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (!(area > min_area))
      return InvalidArgumentError("triangle " + std::to_string(t) + " is degenerate in the first frame of clip '" +
                                  ds.clips[0].name + "' (area " + std::to_string(area) + " m^2)");
  }
  return Status::Ok();
}

Eigen::Vector3d FrameCentroid(const FrameView& f) { return f.cast<double>().colwise().mean().transpose(); }

std::array<Eigen::Vector3d, 2> BoundingBox(const Dataset& ds) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Clip& c : ds.clips)
    for (std::size_t i = 0; i + 2 < c.positions.size(); i += 3)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min<double>(lo[k], c.positions[i + k]);
        hi[k] = std::max<double>(hi[k], c.positions[i + k]);
      }
  return {lo, hi};
}

StatusOr<double> UnitsToMetres(const std::string& units) {
  if (units == "m" || units == "metres" || units == "meters") return 1.0;
  if (units == "cm") return 0.01;
  if (units == "mm") return 0.001;
  if (units == "dm") return 0.1;
  if (units == "in" || units == "inches") return 0.0254;
  if (units == "ft") return 0.3048;
  return InvalidArgumentError("unknown units '" + units + "' (expected m, dm, cm, mm, in or ft)");
}

StatusOr<Eigen::Matrix3d> UpAxisToYUp(const std::string& up) {
  Eigen::Matrix3d r;
  if (up == "y" || up == "+y") return Eigen::Matrix3d::Identity().eval();
  if (up == "z" || up == "+z") {  // (x, y, z) -> (x, z, -y)
    r << 1, 0, 0, 0, 0, 1, 0, -1, 0;
    return r;
  }
  if (up == "-z") {  // (x, y, z) -> (x, -z, y)
    r << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    return r;
  }
  if (up == "-y") {  // rotate 180 degrees about x
    r << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    return r;
  }
  if (up == "x" || up == "+x") {  // (x, y, z) -> (-y, x, z)
    r << 0, -1, 0, 1, 0, 0, 0, 0, 1;
    return r;
  }
  if (up == "-x") {
    r << 0, 1, 0, -1, 0, 0, 0, 0, 1;
    return r;
  }
  return InvalidArgumentError("unknown up axis '" + up + "' (expected x, y, z, -x, -y or -z)");
}

void NormaliseInPlace(Dataset& ds, double scale, const Eigen::Matrix3d& rotation) {
  const Eigen::Matrix3f m = (scale * rotation).cast<float>();
  for (Clip& c : ds.clips) {
    for (std::size_t i = 0; i + 2 < c.positions.size(); i += 3) {
      Eigen::Map<Eigen::Vector3f> p(c.positions.data() + i);
      p = m * p;
    }
  }
}

}  // namespace essgraph

#include <numeric>
#include <unordered_map>

namespace essgraph {

TopologyReport AnalyseTopology(const Topology& topo) {
  TopologyReport r;
  r.vertices = topo.num_vertices;
  r.triangles = topo.num_triangles();
  // Directed edge counts keyed by (min, max) with a direction bit.
  std::unordered_map<std::uint64_t, std::array<std::uint32_t, 2>> edges;
  edges.reserve(topo.triangles.size() * 2);
  std::vector<std::uint32_t> parent(topo.num_vertices);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<bool> used(topo.num_vertices, false);
  for (const Triangle& t : topo.triangles) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a >= topo.num_vertices || b >= topo.num_vertices) continue;
      used[a] = true;
      const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
      edges[key][a < b ? 0 : 1]++;
      parent[find(a)] = find(b);
    }
  }
  r.edges = static_cast<std::uint32_t>(edges.size());
  for (const auto& [key, c] : edges) {
    const std::uint32_t n = c[0] + c[1];
    if (n == 1) ++r.boundary_edges;
    if (n >= 3) ++r.non_manifold_edges;
    if (c[0] >= 2 || c[1] >= 2) ++r.inconsistent_edges;
  }
  std::uint32_t referenced = 0;
  for (std::uint32_t v = 0; v < topo.num_vertices; ++v) {
    if (!used[v]) {
      ++r.unreferenced_vertices;
      continue;
    }
    ++referenced;
    if (find(v) == v) ++r.components;
  }
  r.euler_characteristic = int(referenced) - int(r.edges) + int(r.triangles);
  return r;
}

std::uint64_t DatasetContentHash(const Dataset& ds) {
  std::uint64_t h =
      Hash64(ds.topology.triangles.data(), ds.topology.triangles.size() * sizeof(Triangle), ds.topology.num_vertices);
  for (const Clip& c : ds.clips) {
    struct {
      std::uint32_t frames;
      std::uint32_t cyclic;
      double fps;
    } meta{c.num_frames, c.cyclic ? 1u : 0u, c.fps};
    h = Hash64(&meta, sizeof meta, h);
    h = Hash64(c.positions.data(), c.positions.size() * sizeof(float), h);
  }
  return h;
}

}  // namespace essgraph
