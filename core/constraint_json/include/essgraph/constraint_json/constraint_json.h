// The README's constraint files ("Constraint files"), parsed into plain values: a behavioural path to
// follow, or poses to reach at given times. The one parser of this JSON: core turns its values into
// PathConstraint / PoseConstraint (essgraph/synth/constraints.h) and the thin clients into the request
// messages of essgraph.v1, so a file is accepted or refused with the same limits and the same words
// everywhere. What needs a dataset (labels exist, frame ids in range, a mesh's topology and its nearest
// frame) is checked by whoever has the dataset, after parsing.
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph::constraint_json {

/// Caps that keep one request bounded (a path with 10^7 points is refused, not processed).
inline constexpr std::size_t kMaxPathPoints = 100000;
inline constexpr std::size_t kMaxBehaviours = 1000;
inline constexpr std::size_t kMaxPoses = 1000;
inline constexpr double kMaxPathLengthM = 10000.0;
inline constexpr double kMaxDurationS = 3600.0;

struct Behaviour {
  std::string label;
  double from_m = 0;           ///< arc-length interval along the path, metres
  std::optional<double> to_m;  ///< absent: the path's end, as the caller measures its length
};

struct Path {
  std::vector<std::array<double, 3>> points;  ///< x, y, z in metres, Y up
  std::vector<Behaviour> behaviours;          ///< may be empty: any behaviour
  std::optional<double> speed_mps;            ///< absent: free
};

struct Pose {
  std::optional<long long> frame;  ///< a global frame id, or absent when `mesh` names a file
  std::string mesh;                ///< OBJ/PLY/OFF of the dataset's topology, as written in the file
  double time_s = 0;
};

struct Poses {
  std::vector<Pose> poses;            ///< in increasing time
  std::optional<double> tolerance_s;  ///< absent: the default of whoever plans (0.1 s)
};

/// Horizontal arc length of the points (x, z), the length the limits and the messages use.
double HorizontalLength(const std::vector<std::array<double, 3>>& points);

/// Refusals are INVALID_ARGUMENT with a message naming the field.
/// {"points": [[x, y, z], ...], "behaviours": [{"label", "from_m", "to_m"}], "speed_mps"}: every field
/// checked (types, finite numbers, the caps, 0 <= from_m < to_m, speed in [0, 20] m/s); a
/// refusal names the field ("path: points[3] must be [x, y, z]").
StatusOr<Path> ParsePath(const std::string& text);

/// Called with a mesh pose's file name as soon as the name is read, before the pose's later fields: a
/// non-empty return refuses the file with "poses: poses[i].mesh: <return>". The clients read the mesh
/// there (it is sent by content), so an unreadable mesh is the error they report for its pose.
using MeshCheck = std::function<std::string(std::size_t index, const std::string& mesh)>;

/// {"poses": [{"frame": f | "mesh": "file", "time_s": t}, ...], "tolerance_s": tol}: exactly one of
/// frame (a non-negative integer) or mesh per pose, times in [0, kMaxDurationS] and increasing,
/// tolerance in [0, 60] s; a refusal names the field.
StatusOr<Poses> ParsePoses(const std::string& text, const MeshCheck& check_mesh = nullptr);

}  // namespace essgraph::constraint_json
