// Internal: small helpers for the orthonormal triangle frames that the pose metric
// (metric/pose_distance.cpp) and the interpolation (synth/interpolation.cpp) build the same way.
//
// In an unnamed namespace, as in cephes_math.h: each translation unit keeps its own copy, so a unit
// compiled with other instruction-set flags (the AVX2 geodesic kernel) can never lend its version to the
// others through the linker.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace essgraph::frame_math {
namespace {

/// A unit vector perpendicular to `unit`: its cross product with the coordinate axis it is least
/// aligned with (the normal of a triangle whose height vanishes).
inline Eigen::Vector3d AnyPerpendicular(const Eigen::Vector3d& unit) {
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  Eigen::Index k = 0;
  unit.cwiseAbs().minCoeff(&k);
  axis[k] = 1;
  return unit.cross(axis).normalized();
}

}  // namespace
}  // namespace essgraph::frame_math
