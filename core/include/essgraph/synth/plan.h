// What the searches return: a plan is a walk in the essential graph, original steps (f -> f+1, one
// frame) and transitions (u -> v, L frames of blend whose last frame is v), placed on the floor from
// its start (synthesis_index.h). Also the options both searches take.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/synthesis_index.h"

namespace essgraph {

enum class StepKind : std::uint8_t { kOriginal = 1, kTransition = 2 };

struct PlanStep {
  StepKind kind = StepKind::kOriginal;
  std::uint32_t from = 0, to = 0;
  long long edge = -1;       ///< index into graph.edges for transitions
  std::uint32_t frames = 1;  ///< frames this step outputs (1 for original steps, L for transitions)
};

/// A contiguous part of a plan for reports: a run of original frames or one transition.
struct PlanSegment {
  StepKind kind = StepKind::kOriginal;
  std::string clip;
  std::string label;              ///< the clip's first label (target clip's for transitions)
  std::uint32_t first_frame = 0;  ///< global frame id where it starts (source frame u for transitions)
  std::uint32_t last_frame = 0;   ///< global frame id where it ends (v for transitions)
  std::uint32_t frames = 0;       ///< frames output
  std::uint32_t start_index = 0;  ///< index of its first output frame in the plan
};

struct Plan {
  std::uint32_t start = 0;   ///< first frame (output as frame 0)
  FloorMotion start_motion;  ///< placement of the start frame's clip
  std::vector<PlanStep> steps;
  std::uint32_t frames = 0;  ///< total output frames (1 + sum of step frames)
  double cost = 0;           ///< realism: sum of edge costs E, in units of the distance scale
  double cost_absolute = 0;  ///< the same in pose-distance units
  /// Distance of each frame's root to the path polyline (within 2 m of arc length of the plan's own
  /// travelled distance, so a path that crosses itself is measured against the right part).
  double path_error_mean_m = 0, path_error_max_m = 0;
  /// Path constraints: metres of the path's length not reached (0: the plan gets to its end). A plan
  /// cut short (an acyclic clip's end, the frame cap) has its deviation measured over what it did.
  double path_remaining_m = 0;
  std::uint32_t label_mismatch_frames = 0;
  double timing_error_max_frames = 0;       ///< pose constraints: worst |arrival - requested|
  std::vector<double> timing_error_frames;  ///< per pose target
  bool optimal = false;                     ///< the search finished within its budget (see docs/synthesis.md)
  /// The wall-clock backstop (SearchOptions::budget_ms) ended a search before its work budget: only
  /// then can the same request give another plan on another machine or under another load.
  bool cut = false;
  double search_ms = 0;
  std::uint64_t expansions = 0;
  std::uint64_t work = 0;  ///< path search: frames scored (SearchOptions::max_work's unit)
  std::vector<PlanSegment> segments;
  std::vector<Eigen::Vector2d> requested;  ///< path points (for pictures), empty for pose plans
};

struct SearchOptions {
  /// Wall clock for the whole search: the budget when no work budget is set (then the plan depends on
  /// the machine and its load), else only a backstop (Plan::cut says when it fired).
  double budget_ms = 2000;
  /// Path search: a work budget, in search-node expansions (0: none). Unlike the wall clock it does
  /// not depend on the machine or its load, so the same request gives the same plan everywhere; with
  /// both set, whichever ends first ends the search. Pose plans are exact and ignore it.
  std::uint64_t max_expansions = 0;
  /// Path search: a work budget in frames scored (0: none), the unit SearchOptionsForBudget uses: a
  /// search's time is about proportional to it on any graph (an expansion scores every transition
  /// of its frame, so its cost grows with the graph's out-degree). Deterministic like max_expansions;
  /// the first of the limits reached ends the search.
  std::uint64_t max_work = 0;
  std::uint32_t horizon_frames = 60;  ///< path search: plan this far ahead...
  std::uint32_t commit_frames = 20;   ///< ...then keep this much and search again
  std::uint32_t run_frames = 12;      ///< path search: original frames played between decisions
  /// Path search: children kept per decision, best first by cost + lower bound (0: all, exhaustive).
  std::size_t max_children = 5;
  double w_path = 3.0;     ///< per frame, per metre of deviation from the path
  double w_heading = 0.5;  ///< per frame, times (1 - cos) of the angle to the path's direction
  double w_time = 0.02;    ///< per frame: shorter plans are better
  /// Per frame, per metre the plan is behind a schedule that advances at the requested behaviour's
  /// natural speed (its clips' mean speed, or speed_mps): stopping is not a way to follow a path.
  double w_lag = 1.0;
  double w_label = 1.0;  ///< per frame of the wrong behaviour
  double w_speed = 0.3;  ///< per frame, per m/s off the target speed
  /// Per transition, on top of its realism cost E(u, v): fewer, longer runs of original frames (E of
  /// the transitions plans take is often 0.2-0.5 here, less than a few frames of deviation).
  double w_transition = 0.5;
  /// Off the path (by more than 0.1 m) the heading term measures the angle to the path point this far
  /// ahead instead of the path's direction, so a plan that overshoots a bend turns back (0: off).
  double pursuit_m = 1.0;
  const std::atomic<bool>* cancel = nullptr;
  /// Path search: prune children whose cost + lower bound cannot beat the best leaf (the branch and
  /// bound). false enumerates every leaf: for tests that check pruning never removes the optimum.
  bool prune = true;
};

/// Frames scored per millisecond of the path search on the reference machine (2 vCPU EPYC, one
/// thread): how a budget in milliseconds becomes a work budget. Measured 23,100 on the built-in
/// character and 20,600 on the 3,020-frame Bandai graph (BENCHMARKS.md "Plan search budget"); the
/// lower figure, so that a budget holds on large graphs too. (A budget in expansions instead makes a
/// 50 ms budget take 150 ms on the Bandai graph: its frames have 4x the transitions.)
inline constexpr double kSearchWorkPerMs = 20000;

/// How much slower than the reference machine a build runs by design: 50 in the sanitizer tree
/// (ESSGRAPH_SANITIZE: ASan, UBSan and coverage make the search 20-40x slower), else 1. It widens the
/// wall-clock backstop below, so that a sanitized build makes the plans a release build makes.
#ifdef ESSGRAPH_SANITIZED
inline constexpr double kBuildSlowdown = 50;
#else
inline constexpr double kBuildSlowdown = 1;
#endif

/// Search options for a budget of `ms` milliseconds as a deterministic work budget: max_work =
/// kSearchWorkPerMs x ms, so the same request gives the same plan on any machine and under any load;
/// the wall clock ((10 ms + 1 s) x kBuildSlowdown of search time) only stops a search on a machine many
/// times slower or busier than the reference, and says so (Plan::cut). Both essgraph synth and the
/// service use it, so their plans agree.
inline SearchOptions SearchOptionsForBudget(double ms) {
  SearchOptions o;
  o.max_work = static_cast<std::uint64_t>(std::max(1.0, ms * kSearchWorkPerMs));
  o.budget_ms = (10 * ms + 1000) * kBuildSlowdown;
  return o;
}

/// Fills plan.frames, segments and the realism cost from the steps.
void SummarisePlan(const Dataset& ds, const BuiltGraph& g, Plan& plan);

/// The world root position (x, z) of every output frame of a plan, and the label each frame shows.
std::vector<Eigen::Vector2d> PlanRootTrajectory(const BuiltGraph& g, const SynthesisIndex& idx, const Plan& plan,
                                                std::vector<std::uint32_t>* clip_per_frame = nullptr);

/// Appends the world root (x, z) of the frames of `steps` to `out` (and their clips to `clips`), `w`
/// being the placement of the clip before the first step; leaves `w` at the placement after the last.
void AppendRootTrajectory(const BuiltGraph& g, const SynthesisIndex& idx, std::span<const PlanStep> steps,
                          FloorMotion& w, std::vector<Eigen::Vector2d>& out, std::vector<std::uint32_t>* clips);

/// The shortest prefix of a plan that has at least `min_frames` output frames and ends on a step
/// boundary (a transition is never cut), or the whole plan: how many steps and frames it keeps, and the
/// frame and clip placement it ends on (where a continuation starts: PlanContinuation).
struct PlanPrefix {
  std::size_t steps = 0;
  std::uint32_t frames = 1;
  std::uint32_t node = 0;
  FloorMotion w;
};
PlanPrefix PlanPrefixAt(const SynthesisIndex& idx, const Plan& plan, std::uint32_t min_frames);

/// Blend weight of step t = 1..L of a transition: smoothstep(t / L), so the last frame is the target.
double BlendWeight(std::uint32_t t, std::uint32_t L);

}  // namespace essgraph
