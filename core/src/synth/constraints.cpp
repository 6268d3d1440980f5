#include "essgraph/synth/constraints.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include "essgraph/data/mesh_io.h"
#include "essgraph/metric/pose_distance.h"

namespace essgraph {
namespace {

using nlohmann::json;

bool Finite(double v) { return std::isfinite(v); }

StatusOr<double> Number(const json& j, const std::string& where) {
  if (!j.is_number()) return InvalidArgumentError(where + " must be a number, got " + j.dump().substr(0, 40));
  const double v = j.get<double>();
  if (!Finite(v)) return InvalidArgumentError(where + " is not finite");
  return v;
}

}  // namespace

double PathConstraint::length() const {
  double L = 0;
  for (std::size_t i = 1; i < points.size(); ++i)
    L += Eigen::Vector2d(points[i].x() - points[i - 1].x(), points[i].z() - points[i - 1].z()).norm();
  return L;
}

const std::string& PathConstraint::label_at(double s) const {
  static const std::string kNone;
  for (const BehaviourInterval& b : behaviours)
    if (s >= b.from_m && s <= b.to_m) return b.label;
  return kNone;
}

Eigen::Vector2d PathConstraint::point_at(double s, Eigen::Vector2d* tangent) const {
  double acc = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const Eigen::Vector2d a(points[i - 1].x(), points[i - 1].z()), b(points[i].x(), points[i].z());
    const double seg = (b - a).norm();
    if (seg <= 0) continue;
    if (acc + seg >= s || i + 1 == points.size()) {
      const double t = std::clamp((s - acc) / seg, 0.0, 1.0);
      if (tangent) *tangent = (b - a) / seg;
      return a + t * (b - a);
    }
    acc += seg;
  }
  if (tangent) *tangent = Eigen::Vector2d(0, 1);
  return points.empty() ? Eigen::Vector2d::Zero() : Eigen::Vector2d(points[0].x(), points[0].z());
}

double PathConstraint::project(const Eigen::Vector2d& p, double* distance) const {
  double best = std::numeric_limits<double>::infinity(), best_s = 0, acc = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const Eigen::Vector2d a(points[i - 1].x(), points[i - 1].z()), b(points[i].x(), points[i].z());
    const Eigen::Vector2d ab = b - a;
    const double seg2 = ab.squaredNorm();
    const double t = seg2 > 0 ? std::clamp((p - a).dot(ab) / seg2, 0.0, 1.0) : 0.0;
    const double d = (a + t * ab - p).norm();
    if (d < best) {
      best = d;
      best_s = acc + t * std::sqrt(seg2);
    }
    acc += std::sqrt(seg2);
  }
  if (distance) *distance = best;
  return best_s;
}

StatusOr<PathConstraint> ParsePathJson(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidArgumentError("path: not valid JSON");
  if (!j.is_object()) return InvalidArgumentError("path: expected a JSON object");
  if (!j.contains("points") || !j["points"].is_array()) return InvalidArgumentError("path: 'points' must be an array");
  const json& pts = j["points"];
  if (pts.size() < 2) return InvalidArgumentError("path: 'points' needs at least 2 points, got " + std::to_string(pts.size()));
  if (pts.size() > kMaxPathPoints)
    return InvalidArgumentError("path: " + std::to_string(pts.size()) + " points, at most " +
                                std::to_string(kMaxPathPoints) + " are accepted (simplify the polyline)");
  PathConstraint p;
  p.points.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::string w = "path: points[" + std::to_string(i) + "]";
    if (!pts[i].is_array() || pts[i].size() != 3) return InvalidArgumentError(w + " must be [x, y, z]");
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
      ESSGRAPH_ASSIGN_OR_RETURN(v[k], Number(pts[i][k], w));
    }
    p.points.push_back(v);
  }
  const double L = p.length();
  if (!(L > 1e-6)) return InvalidArgumentError("path: the points have no horizontal extent (length " + std::to_string(L) + " m)");
  if (L > kMaxPathLengthM) return InvalidArgumentError("path: length " + std::to_string(L) + " m exceeds " + std::to_string(kMaxPathLengthM) + " m");
  if (j.contains("behaviours")) {
    if (!j["behaviours"].is_array()) return InvalidArgumentError("path: 'behaviours' must be an array");
    if (j["behaviours"].size() > kMaxBehaviours) return InvalidArgumentError("path: too many behaviours");
    for (std::size_t i = 0; i < j["behaviours"].size(); ++i) {
      const json& b = j["behaviours"][i];
      const std::string w = "path: behaviours[" + std::to_string(i) + "]";
      if (!b.is_object() || !b.contains("label") || !b["label"].is_string() || b["label"].get<std::string>().empty())
        return InvalidArgumentError(w + " needs a non-empty 'label'");
      BehaviourInterval bi;
      bi.label = b["label"].get<std::string>();
      bi.from_m = 0;
      bi.to_m = L;
      if (b.contains("from_m")) {
        ESSGRAPH_ASSIGN_OR_RETURN(bi.from_m, Number(b["from_m"], w + ".from_m"));
      }
      if (b.contains("to_m")) {
        ESSGRAPH_ASSIGN_OR_RETURN(bi.to_m, Number(b["to_m"], w + ".to_m"));
      }
      if (bi.from_m < 0 || bi.to_m <= bi.from_m)
        return InvalidArgumentError(w + ": need 0 <= from_m < to_m, got " + std::to_string(bi.from_m) + " .. " + std::to_string(bi.to_m));
      p.behaviours.push_back(bi);
    }
  }
  if (j.contains("speed_mps")) {
    ESSGRAPH_ASSIGN_OR_RETURN(p.speed_mps, Number(j["speed_mps"], "path: speed_mps"));
    if (p.speed_mps < 0 || p.speed_mps > 20) return InvalidArgumentError("path: speed_mps must be in [0, 20]");
  }
  return p;
}

StatusOr<PoseConstraint> ParsePosesJson(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidArgumentError("poses: not valid JSON");
  if (!j.is_object() || !j.contains("poses") || !j["poses"].is_array())
    return InvalidArgumentError("poses: expected {\"poses\": [...], \"tolerance_s\": ...}");
  const json& ps = j["poses"];
  if (ps.empty()) return InvalidArgumentError("poses: 'poses' is empty");
  if (ps.size() > kMaxPoses) return InvalidArgumentError("poses: at most " + std::to_string(kMaxPoses) + " poses");
  PoseConstraint c;
  if (j.contains("tolerance_s")) {
    ESSGRAPH_ASSIGN_OR_RETURN(c.tolerance_s, Number(j["tolerance_s"], "poses: tolerance_s"));
    if (c.tolerance_s < 0 || c.tolerance_s > 60) return InvalidArgumentError("poses: tolerance_s must be in [0, 60]");
  }
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const json& p = ps[i];
    const std::string w = "poses: poses[" + std::to_string(i) + "]";
    if (!p.is_object()) return InvalidArgumentError(w + " must be an object");
    PoseTarget t;
    const bool has_frame = p.contains("frame"), has_mesh = p.contains("mesh");
    if (has_frame == has_mesh) return InvalidArgumentError(w + " needs exactly one of 'frame' or 'mesh'");
    if (has_frame) {
      if (!p["frame"].is_number_integer() || p["frame"].get<long long>() < 0)
        return InvalidArgumentError(w + ".frame must be a non-negative integer");
      t.frame = p["frame"].get<long long>();
    } else {
      if (!p["mesh"].is_string()) return InvalidArgumentError(w + ".mesh must be a file name");
      t.mesh = p["mesh"].get<std::string>();
    }
    if (!p.contains("time_s")) return InvalidArgumentError(w + " needs 'time_s'");
    ESSGRAPH_ASSIGN_OR_RETURN(t.time_s, Number(p["time_s"], w + ".time_s"));
    if (t.time_s < 0 || t.time_s > kMaxDurationS)
      return InvalidArgumentError(w + ".time_s must be in [0, " + std::to_string(kMaxDurationS) + "]");
    if (!c.poses.empty() && t.time_s <= c.poses.back().time_s)
      return InvalidArgumentError(w + ".time_s must be later than the previous pose's");
    c.poses.push_back(t);
  }
  return c;
}

Status ValidatePath(const PathConstraint& path, const Dataset& ds) {
  std::set<std::string> labels;
  for (const Clip& c : ds.clips) labels.insert(c.labels.begin(), c.labels.end());
  for (const BehaviourInterval& b : path.behaviours)
    if (!labels.count(b.label)) {
      std::string have;
      for (const auto& l : labels) have += (have.empty() ? "" : ", ") + l;
      return InvalidArgumentError("path: behaviour '" + b.label + "' is not in dataset '" + ds.name + "' (labels: " + have + ")");
    }
  return Status::Ok();
}

Status ResolvePoses(PoseConstraint& poses, const Dataset& ds, const std::string& base_dir) {
  const std::uint32_t n = ds.num_frames();
  std::vector<PoseFeatures> frame_features;
  for (std::size_t i = 0; i < poses.poses.size(); ++i) {
    PoseTarget& t = poses.poses[i];
    const std::string w = "poses: poses[" + std::to_string(i) + "]";
    if (t.frame >= 0) {
      if (t.frame >= n)
        return InvalidArgumentError(w + ".frame " + std::to_string(t.frame) + " is out of range (dataset has " +
                                    std::to_string(n) + " frames)");
      continue;
    }
    std::filesystem::path file = t.mesh;
    if (file.is_relative()) file = std::filesystem::path(base_dir) / file;
    ESSGRAPH_ASSIGN_OR_RETURN(MeshFile mesh, ReadMeshFile(file));
    if (mesh.positions.rows() != ds.num_vertices() ||
        !(TriangulateFaces(mesh.faces, static_cast<std::uint32_t>(mesh.positions.rows())) == ds.topology))
      return InvalidArgumentError(w + ".mesh " + file.string() + " does not have the dataset's topology (" +
                                  std::to_string(ds.num_vertices()) + " vertices, same faces)");
    if (frame_features.empty())
      for (std::uint32_t f = 0; f < n; ++f) frame_features.push_back(ComputePoseFeatures(ds.topology, ds.frame(FrameId(f))));
    const PoseFeatures q = ComputePoseFeatures(ds.topology, FrameView(mesh.positions.data(), mesh.positions.rows(), 3));
    double best = std::numeric_limits<double>::infinity();
    for (std::uint32_t f = 0; f < n; ++f) {
      const double d = PoseDistance(q, frame_features[f]);
      if (d < best) best = d, t.frame = f;
    }
  }
  return Status::Ok();
}

}  // namespace essgraph
