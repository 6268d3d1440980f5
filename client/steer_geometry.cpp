#include "steer_geometry.h"

#include <algorithm>
#include <cmath>

namespace essgraph::client {

CharacterFrame FrameFromRoots(std::span<const FloorPoint> roots, double fallback_yaw, double min_step_m) {
  CharacterFrame f;
  f.yaw = fallback_yaw;
  if (roots.empty()) return f;
  const FloorPoint now = roots.back();
  f.x = now.x;
  f.z = now.z;
  for (std::size_t k = roots.size() - 1; k-- > 0;) {
    const double dx = now.x - roots[k].x, dz = now.z - roots[k].z;
    if (std::hypot(dx, dz) >= min_step_m) {
      f.yaw = std::atan2(dx, dz);  // R_y(yaw) (0, 0, 1) = (sin yaw, 0, cos yaw) = the direction
      break;
    }
  }
  return f;
}

void LocalToWorld(const CharacterFrame& frame, std::span<double> xyz) {
  const double c = std::cos(frame.yaw), s = std::sin(frame.yaw);
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const double x = xyz[i], z = xyz[i + 2];
    xyz[i] = c * x + s * z + frame.x;
    xyz[i + 2] = -s * x + c * z + frame.z;
  }
}

std::vector<double> LocalArc(double length_m, double turn_rad, double step_m) {
  std::vector<double> xyz{0, 0, 0};
  if (!(length_m > 0)) return xyz;
  const int n = std::max(1, static_cast<int>(std::ceil(length_m / std::max(step_m, 1e-3))));
  const double k = turn_rad / length_m;  // curvature, 1/m; the heading at arc length s is k s
  for (int i = 1; i <= n; ++i) {
    const double s = length_m * i / n;
    // Heading psi(s) = k s, direction (sin psi, cos psi): x = (1 - cos k s) / k, z = sin(k s) / k.
    const bool straight = std::abs(k * s) < 1e-9;
    xyz.push_back(straight ? 0.0 : (1 - std::cos(k * s)) / k);
    xyz.push_back(0);
    xyz.push_back(straight ? s : std::sin(k * s) / k);
  }
  return xyz;
}

FloorPoint Centroid(std::span<const float> xyz) {
  double x = 0, z = 0;
  const std::size_t n = xyz.size() / 3;
  for (std::size_t i = 0; i < n; ++i) x += xyz[3 * i], z += xyz[3 * i + 2];
  return n ? FloorPoint{x / double(n), z / double(n)} : FloorPoint{};
}

}  // namespace essgraph::client
