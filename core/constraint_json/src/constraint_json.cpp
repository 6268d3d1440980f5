#include "essgraph/constraint_json/constraint_json.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "essgraph/base/json_error.h"

namespace essgraph::constraint_json {
namespace {

using nlohmann::json;

/// The text as JSON, or nothing with *error = "<what>: not valid JSON at line L, column C (byte B)".
std::optional<json> Parse(const std::string& text, const char* what, std::string* error) {
  std::optional<json> j = ParseJsonText(text, error);
  if (!j) *error = std::string(what) + ": " + *error;
  return j;
}

/// A number at `where`, or the message that refuses it (empty when accepted).
std::string Number(const json& j, const std::string& where, double* out) {
  if (!j.is_number()) return where + " must be a number, got " + j.dump().substr(0, 40);
  *out = j.get<double>();
  if (!std::isfinite(*out)) return where + " is not finite";
  return {};
}

std::string ParsePoints(const json& pts, Path* out) {
  if (pts.size() < 2) return "path: 'points' needs at least 2 points, got " + std::to_string(pts.size());
  if (pts.size() > kMaxPathPoints)
    return "path: " + std::to_string(pts.size()) + " points, at most " + std::to_string(kMaxPathPoints) +
           " are accepted (simplify the polyline)";
  out->points.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::string w = "path: points[" + std::to_string(i) + "]";
    if (!pts[i].is_array() || pts[i].size() != 3) return w + " must be [x, y, z]";
    std::array<double, 3> v{};
    for (int k = 0; k < 3; ++k)
      if (std::string e = Number(pts[i][k], w, &v[k]); !e.empty()) return e;
    out->points.push_back(v);
  }
  return {};
}

std::string ParseBehaviour(const json& b, std::size_t i, double length, Behaviour* out) {
  const std::string w = "path: behaviours[" + std::to_string(i) + "]";
  if (!b.is_object() || !b.contains("label") || !b["label"].is_string() || b["label"].get<std::string>().empty())
    return w + " needs a non-empty 'label'";
  out->label = b["label"].get<std::string>();
  if (b.contains("from_m"))
    if (std::string e = Number(b["from_m"], w + ".from_m", &out->from_m); !e.empty()) return e;
  double to = length;
  if (b.contains("to_m")) {
    if (std::string e = Number(b["to_m"], w + ".to_m", &to); !e.empty()) return e;
    out->to_m = to;
  }
  if (out->from_m < 0 || to <= out->from_m)
    return w + ": need 0 <= from_m < to_m, got " + std::to_string(out->from_m) + " .. " + std::to_string(to);
  return {};
}

std::string ParseBehaviours(const json& bs, double length, Path* out) {
  if (!bs.is_array()) return "path: 'behaviours' must be an array";
  if (bs.size() > kMaxBehaviours) return "path: too many behaviours";
  for (std::size_t i = 0; i < bs.size(); ++i)
    if (std::string e = ParseBehaviour(bs[i], i, length, &out->behaviours.emplace_back()); !e.empty()) return e;
  return {};
}

std::string ParsePose(const json& p, std::size_t i, const MeshCheck& check_mesh, const Poses& before, Pose* out) {
  const std::string w = "poses: poses[" + std::to_string(i) + "]";
  if (!p.is_object()) return w + " must be an object";
  const bool has_frame = p.contains("frame"), has_mesh = p.contains("mesh");
  if (has_frame == has_mesh) return w + " needs exactly one of 'frame' or 'mesh'";
  if (has_frame) {
    if (!p["frame"].is_number_integer() || p["frame"].get<long long>() < 0)
      return w + ".frame must be a non-negative integer";
    out->frame = p["frame"].get<long long>();
  } else {
    if (!p["mesh"].is_string()) return w + ".mesh must be a file name";
    out->mesh = p["mesh"].get<std::string>();
    if (check_mesh)
      if (std::string e = check_mesh(i, out->mesh); !e.empty()) return w + ".mesh: " + e;
  }
  if (!p.contains("time_s")) return w + " needs 'time_s'";
  if (std::string e = Number(p["time_s"], w + ".time_s", &out->time_s); !e.empty()) return e;
  if (out->time_s < 0 || out->time_s > kMaxDurationS)
    return w + ".time_s must be in [0, " + std::to_string(kMaxDurationS) + "]";
  if (!before.poses.empty() && out->time_s <= before.poses.back().time_s)
    return w + ".time_s must be later than the previous pose's";
  return {};
}

}  // namespace

double HorizontalLength(const std::vector<std::array<double, 3>>& points) {
  // sqrt of the sum of squares, as PathConstraint::length() (Eigen's norm of the (dx, dz) vector)
  // computes it, so that the limits here and the plans of core measure the same length to the bit.
  double length = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const double dx = points[i][0] - points[i - 1][0], dz = points[i][2] - points[i - 1][2];
    length += std::sqrt(dx * dx + dz * dz);
  }
  return length;
}

namespace {

/// The parsers below say why a text is refused as a message; the one code they use is INVALID_ARGUMENT.
std::string PathError(const std::string& text, Path* out) {
  std::string error;
  const std::optional<json> parsed = Parse(text, "path", &error);
  if (!parsed) return error;
  const json& j = *parsed;
  if (!j.is_object()) return "path: expected a JSON object";
  if (!j.contains("points") || !j["points"].is_array()) return "path: 'points' must be an array";
  if (std::string e = ParsePoints(j["points"], out); !e.empty()) return e;
  const double length = HorizontalLength(out->points);
  if (!(length > 1e-6)) return "path: the points have no horizontal extent (length " + std::to_string(length) + " m)";
  if (length > kMaxPathLengthM)
    return "path: length " + std::to_string(length) + " m exceeds " + std::to_string(kMaxPathLengthM) + " m";
  if (j.contains("behaviours"))
    if (std::string e = ParseBehaviours(j["behaviours"], length, out); !e.empty()) return e;
  if (j.contains("speed_mps")) {
    double speed = 0;
    if (std::string e = Number(j["speed_mps"], "path: speed_mps", &speed); !e.empty()) return e;
    if (speed < 0 || speed > 20) return "path: speed_mps must be in [0, 20]";
    out->speed_mps = speed;
  }
  return {};
}

std::string PosesError(const std::string& text, const MeshCheck& check_mesh, Poses* out) {
  std::string error;
  const std::optional<json> parsed = Parse(text, "poses", &error);
  if (!parsed) return error;
  const json& j = *parsed;
  if (!j.is_object() || !j.contains("poses") || !j["poses"].is_array())
    return "poses: expected {\"poses\": [...], \"tolerance_s\": ...}";
  const json& ps = j["poses"];
  if (ps.empty()) return "poses: 'poses' is empty";
  if (ps.size() > kMaxPoses) return "poses: at most " + std::to_string(kMaxPoses) + " poses";
  if (j.contains("tolerance_s")) {
    double tol = 0;
    if (std::string e = Number(j["tolerance_s"], "poses: tolerance_s", &tol); !e.empty()) return e;
    if (tol < 0 || tol > 60) return "poses: tolerance_s must be in [0, 60]";
    out->tolerance_s = tol;
  }
  for (std::size_t i = 0; i < ps.size(); ++i) {
    Pose pose;
    if (std::string e = ParsePose(ps[i], i, check_mesh, *out, &pose); !e.empty()) return e;
    out->poses.push_back(std::move(pose));
  }
  return {};
}

}  // namespace

StatusOr<Path> ParsePath(const std::string& text) {
  Path path;
  if (std::string e = PathError(text, &path); !e.empty()) return InvalidArgumentError(std::move(e));
  return path;
}

StatusOr<Poses> ParsePoses(const std::string& text, const MeshCheck& check_mesh) {
  Poses poses;
  if (std::string e = PosesError(text, check_mesh, &poses); !e.empty()) return InvalidArgumentError(std::move(e));
  return poses;
}

}  // namespace essgraph::constraint_json
