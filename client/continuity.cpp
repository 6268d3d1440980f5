#include "continuity.h"

#include <algorithm>
#include <cmath>

namespace essgraph::client {
namespace {

/// The p-quantile by rank ceil(p n) (0 when empty).
double Quantile(std::vector<float> v, double p) {
  if (v.empty()) return 0;
  const std::size_t rank = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(p * double(v.size()))));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(rank - 1), v.end());
  return v[rank - 1];
}

}  // namespace

void ContinuityTracker::AddFrame(std::uint32_t index, std::span<const float> world_xyz) {
  const std::size_t n = world_xyz.size() / 3;
  double cx = 0, cy = 0, cz = 0;
  for (std::size_t i = 0; i < n; ++i) cx += world_xyz[3 * i], cy += world_xyz[3 * i + 1], cz += world_xyz[3 * i + 2];
  if (n) cx /= double(n), cy /= double(n), cz /= double(n);
  if (prev_index_ >= 0 && std::int64_t(index) == prev_index_ + 1 && prev_.size() == world_xyz.size()) {
    double vmax2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = world_xyz[3 * i] - prev_[3 * i], dy = world_xyz[3 * i + 1] - prev_[3 * i + 1],
                   dz = world_xyz[3 * i + 2] - prev_[3 * i + 2];
      vmax2 = std::max(vmax2, dx * dx + dy * dy + dz * dz);
    }
    const double root = std::sqrt((cx - prev_cx_) * (cx - prev_cx_) + (cy - prev_cy_) * (cy - prev_cy_) +
                                  (cz - prev_cz_) * (cz - prev_cz_));
    steps_.push_back({index, static_cast<float>(root), static_cast<float>(std::sqrt(vmax2))});
  }
  prev_.assign(world_xyz.begin(), world_xyz.end());
  prev_cx_ = cx, prev_cy_ = cy, prev_cz_ = cz;
  prev_index_ = index;
}

ContinuityReport ContinuityTracker::Evaluate(const ContinuityBound& bound) const {
  ContinuityReport r;
  auto is_takeover = [&](std::uint32_t index) {
    return std::find(takeovers_.begin(), takeovers_.end(), index) != takeovers_.end();
  };
  std::vector<float> roots, vertices;
  for (const Step& s : steps_) {
    if (is_takeover(s.index)) continue;
    roots.push_back(s.root);
    vertices.push_back(s.vertex);
    r.max_root_step_m = std::max(r.max_root_step_m, double(s.root));
    r.max_vertex_step_m = std::max(r.max_vertex_step_m, double(s.vertex));
  }
  r.steps = roots.size();
  r.p99_root_step_m = Quantile(roots, 0.99);
  r.p99_vertex_step_m = Quantile(vertices, 0.99);
  r.root_bound_m = bound.factor * r.p99_root_step_m + bound.slack_m;
  r.vertex_bound_m = bound.factor * r.p99_vertex_step_m + bound.slack_m;
  for (std::uint32_t index : takeovers_) {
    TakeoverStep t;
    t.index = index;
    const auto it = std::find_if(steps_.begin(), steps_.end(), [&](const Step& s) { return s.index == index; });
    if (it != steps_.end()) {
      t.measured = true;
      t.root_step_m = it->root;
      t.vertex_step_m = it->vertex;
      t.ok = t.root_step_m <= r.root_bound_m && t.vertex_step_m <= r.vertex_bound_m;
      r.max_root_step_at_takeover_m = std::max(r.max_root_step_at_takeover_m, t.root_step_m);
      r.max_vertex_step_at_takeover_m = std::max(r.max_vertex_step_at_takeover_m, t.vertex_step_m);
      if (!t.ok) ++r.failures;
    }
    r.takeovers.push_back(t);
  }
  return r;
}

nlohmann::json ContinuityJson(const ContinuityReport& r) {
  nlohmann::json at = nlohmann::json::array();
  for (const TakeoverStep& t : r.takeovers)
    at.push_back({{"index", t.index},
                  {"root_step_m", t.root_step_m},
                  {"vertex_step_m", t.vertex_step_m},
                  {"measured", t.measured},
                  {"ok", t.ok}});
  return {{"steps", r.steps},
          {"max_root_step_m", r.max_root_step_m},
          {"max_vertex_step_m", r.max_vertex_step_m},
          {"p99_root_step_m", r.p99_root_step_m},
          {"p99_vertex_step_m", r.p99_vertex_step_m},
          {"root_bound_m", r.root_bound_m},
          {"vertex_bound_m", r.vertex_bound_m},
          {"max_root_step_at_takeover_m", r.max_root_step_at_takeover_m},
          {"max_vertex_step_at_takeover_m", r.max_vertex_step_at_takeover_m},
          {"failures", r.failures},
          {"ok", r.ok()},
          {"at_takeover", at}};
}

}  // namespace essgraph::client
