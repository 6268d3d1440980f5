// Geometry of steering commands on the floor, shared by `essgraph-client drive` (relative paths of a
// script) and `essgraph-load --steer-every` (a new path from where the character is): the character's
// frame from its recent root positions, character-frame points to world points, and an arc to follow.
// Plain maths on plain values; no gRPC, no core.
#pragma once

#include <cstddef>
#include <deque>
#include <span>
#include <vector>

namespace essgraph::client {

/// A horizontal position, metres (world x and z; Y is up).
struct FloorPoint {
  double x = 0, z = 0;
};

/// The character's frame on the floor: world = R_y(yaw) local + (x, 0, z), with R_y as in
/// essgraph.v1.Placement (world.x = cos(yaw) lx + sin(yaw) lz + x, world.z = -sin(yaw) lx + cos(yaw) lz + z).
/// Local +z is the travel direction, +y up, +x the character's left (a rotation, no mirror: a relative
/// path means what the same world path means for a character at the origin walking along +z).
struct CharacterFrame {
  double x = 0, z = 0;  ///< metres: the root's horizontal position
  double yaw = 0;       ///< radians: local +z maps to world (sin yaw, 0, cos yaw)
};

/// The frame of a character whose recent roots are `roots` (oldest first, the last one is "now"): the
/// origin is the last root; the travel direction is from the most recent earlier root at least `min_step_m`
/// away (the latest motion that is more than jitter). When no root is that far (the character stands
/// still, or one root only), `fallback_yaw` is the heading.
CharacterFrame FrameFromRoots(std::span<const FloorPoint> roots, double fallback_yaw = 0, double min_step_m = 0.05);

/// Points x0, y0, z0, x1, ... (metres, in `frame`'s local coordinates) turned into world coordinates, in place.
/// y is kept.
void LocalToWorld(const CharacterFrame& frame, std::span<double> xyz);

/// A circular arc in the character's local frame: it starts at the origin heading +z, is `length_m` long
/// and turns by `turn_rad` over its length (positive: to the left, towards +x), sampled every
/// `step_m` (both ends included). Packed x, y (= 0), z. A length <= 0 gives the origin alone.
std::vector<double> LocalArc(double length_m, double turn_rad, double step_m = 0.5);

/// The last `capacity` roots of a stream, oldest first (what FrameFromRoots reads).
class RootHistory {
 public:
  explicit RootHistory(std::size_t capacity = 60) : capacity_(capacity) {}
  void Add(FloorPoint p) {
    if (roots_.size() == capacity_) roots_.pop_front();
    roots_.push_back(p);
  }
  bool empty() const { return roots_.empty(); }
  /// A copy, oldest first (a deque is not contiguous).
  std::vector<FloorPoint> Points() const { return {roots_.begin(), roots_.end()}; }

 private:
  std::size_t capacity_;
  std::deque<FloorPoint> roots_;
};

/// The horizontal centroid of world positions x0, y0, z0, ... (the root the server's trajectories use).
FloorPoint Centroid(std::span<const float> xyz);

}  // namespace essgraph::client
