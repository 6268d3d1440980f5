#include "essgraph/synth/constraints.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace essgraph {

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
  StatusOr<constraint_json::Path> parsed = constraint_json::ParsePath(text);
  if (!parsed.ok()) return parsed.status();
  PathConstraint p;
  p.points.reserve(parsed->points.size());
  for (const auto& q : parsed->points) p.points.emplace_back(q[0], q[1], q[2]);
  const double L = p.length();  // an absent to_m: the path's end
  for (constraint_json::Behaviour& b : parsed->behaviours)
    p.behaviours.push_back({std::move(b.label), b.from_m, b.to_m.value_or(L)});
  p.speed_mps = parsed->speed_mps.value_or(0.0);
  return p;
}

StatusOr<PoseConstraint> ParsePosesJson(const std::string& text) {
  StatusOr<constraint_json::Poses> parsed = constraint_json::ParsePoses(text);
  if (!parsed.ok()) return parsed.status();
  PoseConstraint c;
  c.tolerance_s = parsed->tolerance_s.value_or(c.tolerance_s);
  for (constraint_json::Pose& t : parsed->poses) c.poses.push_back({t.frame.value_or(-1), std::move(t.mesh), t.time_s});
  return c;
}

}  // namespace essgraph
