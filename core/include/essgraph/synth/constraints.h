// What a user asks for: a behavioural path to follow, or poses to reach at given times. Parsed from the
// JSON documented in the README by essgraph::constraint_json (the one parser, shared with the thin
// clients; the service's request carries the same fields); checked against a dataset, and mesh poses
// matched to frames, by resolve_constraints.h.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/constraint_json/constraint_json.h"

namespace essgraph {

/// Caps that keep one request bounded (a path with 10^7 points is refused, not processed): the
/// parser's, which the service applies to its requests too.
using constraint_json::kMaxBehaviours;
using constraint_json::kMaxDurationS;
using constraint_json::kMaxPathLengthM;
using constraint_json::kMaxPathPoints;
using constraint_json::kMaxPoses;

struct BehaviourInterval {
  std::string label;
  double from_m = 0, to_m = 0;  ///< arc-length interval along the path, metres
};

/// A polyline on (or above) the floor, metres, Y up, plus behaviour labels over arc-length intervals.
struct PathConstraint {
  std::vector<Eigen::Vector3d> points;
  std::vector<BehaviourInterval> behaviours;  ///< may be empty: any behaviour
  double speed_mps = 0;                       ///< optional target speed; 0: free

  double length() const;  ///< horizontal arc length
  /// Label required at arc length s ("" when none applies; the first interval containing s wins).
  const std::string& label_at(double s) const;
  /// Horizontal point and unit tangent at arc length s (clamped to [0, length]).
  Eigen::Vector2d point_at(double s, Eigen::Vector2d* tangent = nullptr) const;
  /// Closest point of the polyline to p (horizontal): returns the arc length and the distance.
  double project(const Eigen::Vector2d& p, double* distance) const;
};

struct PoseTarget {
  long long frame = -1;  ///< global frame id, or -1 when `mesh` names a file to match
  std::string mesh;      ///< OBJ/PLY/OFF of the same topology, matched to its nearest frame
  double time_s = 0;
};

struct PoseConstraint {
  std::vector<PoseTarget> poses;  ///< in increasing time
  double tolerance_s = 0.1;
};

/// Parse the JSON text of a path ({"points": [[x, y, z], ...], "behaviours": [{"label", "from_m",
/// "to_m"}], "speed_mps"}) or of poses ({"poses": [{"frame" | "mesh", "time_s"}], "tolerance_s"}).
/// INVALID_ARGUMENT naming the field for anything malformed, non-finite or over the caps.
StatusOr<PathConstraint> ParsePathJson(const std::string& text);
StatusOr<PoseConstraint> ParsePosesJson(const std::string& text);

}  // namespace essgraph
