// Continuity across steering takeovers (`essgraph-client drive`, `essgraph-load --steer-every`): a
// takeover must look like any other frame of the stream. For every frame after the first, the step from
// the previous frame is measured twice: the root step (distance between the centroids of the two decoded
// world frames) and the vertex step (the largest distance any vertex moved). A takeover is continuous
// when both of its steps are within `factor` times the 99th percentile of the stream's other steps plus
// `slack_m` (default 3x + 1 cm: a walk moves its root about 4 cm a frame at 30 fps, a run 10 cm).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

namespace essgraph::client {

struct ContinuityBound {
  double factor = 3;      ///< times the 99th percentile of the ordinary steps
  double slack_m = 0.01;  ///< metres added to it
};

/// One takeover as judged by ContinuityTracker::Evaluate.
struct TakeoverStep {
  std::uint32_t index = 0;  ///< output index of the takeover frame (its step is from index - 1)
  double root_step_m = 0, vertex_step_m = 0;
  bool measured = false;  ///< both frames were received (a takeover at the first frame or after the end is not)
  bool ok = true;
};

struct ContinuityReport {
  std::uint64_t steps = 0;                            ///< ordinary steps (every step but the takeovers')
  double max_root_step_m = 0;                         ///< over the ordinary steps
  double max_vertex_step_m = 0;                       ///< over the ordinary steps
  double p99_root_step_m = 0, p99_vertex_step_m = 0;  ///< over the ordinary steps
  double root_bound_m = 0, vertex_bound_m = 0;        ///< factor * p99 + slack
  double max_root_step_at_takeover_m = 0, max_vertex_step_at_takeover_m = 0;
  std::vector<TakeoverStep> takeovers;  ///< in the order they were marked
  std::uint32_t failures = 0;           ///< measured takeovers over a bound
  bool ok() const { return failures == 0; }
};

/// Fed with every frame of one stream in order; keeps the previous frame's positions and one pair of
/// floats per frame.
class ContinuityTracker {
 public:
  /// The frame of output index `index`, world positions x0, y0, z0, ... (#V by 3). Frames must come in
  /// increasing index order; a frame that does not follow the previous one starts no step.
  void AddFrame(std::uint32_t index, std::span<const float> world_xyz);
  /// The frame `index` is where a new plan takes over (SteerResult.takes_over_at); before or after its
  /// frame arrives.
  void MarkTakeover(std::uint32_t index) { takeovers_.push_back(index); }
  ContinuityReport Evaluate(const ContinuityBound& bound = {}) const;

 private:
  struct Step {
    std::uint32_t index;
    float root, vertex;
  };
  std::vector<Step> steps_;
  std::vector<std::uint32_t> takeovers_;
  std::vector<float> prev_;
  double prev_cx_ = 0, prev_cy_ = 0, prev_cz_ = 0;
  std::int64_t prev_index_ = -1;
};

/// {"steps", "max_root_step_m", "max_vertex_step_m", "p99_root_step_m", "p99_vertex_step_m",
/// "root_bound_m", "vertex_bound_m", "max_root_step_at_takeover_m", "max_vertex_step_at_takeover_m",
/// "failures", "ok", "at_takeover": [{"index", "root_step_m", "vertex_step_m", "measured", "ok"}]}.
nlohmann::json ContinuityJson(const ContinuityReport& r);

}  // namespace essgraph::client
