// Poses at times: dynamic programme over (frame, time).
#include "essgraph/synth/pose_search.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "synth/synthesis_internal.h"

namespace essgraph {

using synth_internal::Clock;
using synth_internal::MsSince;

StatusOr<Plan> PlanPoses(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const PoseConstraint& poses,
                         const SearchOptions& opt, std::optional<std::uint32_t> start) {
  if (poses.poses.empty()) return InvalidArgumentError("poses: nothing to reach");
  for (const PoseTarget& t : poses.poses)
    if (t.frame < 0 || t.frame >= idx.n) return InvalidArgumentError("poses: unresolved or out-of-range frame");
  const auto t0 = Clock::now();
  const std::uint32_t n = idx.n;
  const double alpha_rel = g.params.alpha / idx.distance_scale;
  const auto tol = static_cast<long long>(std::llround(poses.tolerance_s * idx.fps));
  const long long slack = std::max<long long>(30, tol);  // how far past the window a late arrival may go
  Plan plan;
  plan.optimal = true;
  if (start && *start >= idx.n) return InvalidArgumentError("poses: start frame out of range");
  std::uint32_t current = start.value_or(kNoNode);  // kNoNode: free start
  if (start) plan.start = *start;
  std::uint64_t expanded = 0;
  long long now = 0;  // frames output so far, minus one (frame index of `current`)
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (std::size_t target_i = 0; target_i < poses.poses.size(); ++target_i) {
    const auto target = static_cast<std::uint32_t>(poses.poses[target_i].frame);
    const long long want = std::llround(poses.poses[target_i].time_s * idx.fps);
    const long long delta = want - now;
    if (current == kNoNode && delta <= 0) {  // the first pose at time 0: start there
      current = target;
      plan.start = target;
      plan.timing_error_frames.push_back(double(-delta));
      now = 0;
      continue;
    }
    // The window ends `extra` frames past the tolerance; when the target cannot be reached in it (it
    // is further away in frames), the window grows until it can: the closest arrival is returned with
    // its timing error, as documented, rather than an error.
    long long T = 0;
    std::vector<float> cost;
    std::vector<std::uint32_t> prev_node;
    std::vector<std::int64_t> prev_edge;  // -1 original, >= 0 transition edge
    std::vector<std::uint32_t> prev_time;
    auto at = [&](long long t, std::uint32_t v) { return std::size_t(t) * n + v; };
    double best = std::numeric_limits<double>::infinity();
    long long best_t = -1;
    const bool reachable = current == kNoNode || std::isfinite(g.graph.dist(current, target));
    for (long long extra = slack;; extra *= 4) {
      T = std::max<long long>(1, delta + tol + extra);
      if (T > 200000 || std::uint64_t(T) * n > 400000000ULL) {
        if (extra == slack)
          return ResourceExhaustedError("poses: a gap of " + std::to_string(delta) + " frames over " +
                                        std::to_string(n) + " frames is too large to plan exactly");
        break;  // reported below as unreachable
      }
      cost.assign(std::size_t(T + 1) * n, kInf);
      prev_node.assign(std::size_t(T + 1) * n, kNoNode);
      prev_edge.assign(std::size_t(T + 1) * n, -1);
      prev_time.assign(std::size_t(T + 1) * n, 0);
      if (current == kNoNode) {
        for (std::uint32_t v = 0; v < n; ++v) cost[at(0, v)] = 0;
      } else {
        cost[at(0, current)] = 0;
      }
      // Best objective so far, for pruning: cost + dist(v, target) is a lower bound of any completion.
      best = std::numeric_limits<double>::infinity();
      best_t = -1;
      auto objective = [&](long long t, double c) {
        const long long err = std::llabs(t - delta);
        return c + (err > tol ? 0.5 * double(err - tol) : 0.0) + 1e-6 * double(err);
      };
      for (long long t = 0; t <= T; ++t) {
        if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return CancelledError("search cancelled");
        for (std::uint32_t v = 0; v < n; ++v) {
          const float c = cost[at(t, v)];
          if (c == kInf) continue;
          if (v == target && t >= 1) {
            const double o = objective(t, c);
            if (o < best) best = o, best_t = t;
          }
          const double lb = g.graph.dist(v, target) / idx.distance_scale;
          if (!(c + lb < best)) continue;
          ++expanded;
          auto relax = [&](std::uint32_t w, long long dt, double add, std::int64_t edge) {
            const long long t2 = t + dt;
            if (t2 > T) return;
            const float c2 = static_cast<float>(c + add);
            if (c2 < cost[at(t2, w)]) {
              cost[at(t2, w)] = c2;
              prev_node[at(t2, w)] = v;
              prev_edge[at(t2, w)] = edge;
              prev_time[at(t2, w)] = static_cast<std::uint32_t>(t);
            }
          };
          if (idx.successor[v] != kNoNode) relax(idx.successor[v], 1, alpha_rel, -1);
          for (std::uint32_t k = g.graph.out_begin[v]; k < g.graph.out_begin[v + 1]; ++k)
            if (g.details[k].kind == EdgeKind::kTransition)
              relax(g.graph.edges[k].v, g.details[k].warp_len, g.graph.edges[k].cost / idx.distance_scale, k);
        }
      }
      if (best_t >= 0 || !reachable) break;
    }
    if (best_t < 0)
      return FailedPreconditionError("poses: frame " + std::to_string(target) + " cannot be reached" +
                                     (current == kNoNode ? std::string() : " from frame " + std::to_string(current)) +
                                     " in the essential graph");
    // Read the walk back.
    std::vector<PlanStep> steps;
    long long t = best_t;
    std::uint32_t v = target;
    while (t > 0) {
      const std::size_t k = at(t, v);
      const std::uint32_t u = prev_node[k];
      const std::int64_t e = prev_edge[k];
      if (e < 0)
        steps.push_back({StepKind::kOriginal, u, v, -1, 1});
      else
        steps.push_back({StepKind::kTransition, u, v, e, g.details[e].warp_len});
      t = prev_time[k];
      v = u;
    }
    std::reverse(steps.begin(), steps.end());
    if (current == kNoNode) plan.start = v;
    plan.steps.insert(plan.steps.end(), steps.begin(), steps.end());
    plan.timing_error_frames.push_back(double(std::llabs(best_t - delta)));
    current = target;
    now += best_t;
  }
  plan.expansions = expanded;  // (frame, time) states expanded by the dynamic programme
  plan.start_motion = FloorMotion{};
  SummarisePlan(ds, g, plan);
  plan.timing_error_max_frames = 0;
  for (double e : plan.timing_error_frames) plan.timing_error_max_frames = std::max(plan.timing_error_max_frames, e);
  plan.search_ms = MsSince(t0);
  return plan;
}

}  // namespace essgraph
