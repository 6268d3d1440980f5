// Following a behavioural path (METHOD section 6): a receding-horizon branch and bound over segments of
// the essential graph, with the exact all-pairs distances as lower bounds.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/plan.h"
#include "essgraph/synth/synthesis_index.h"

namespace essgraph {

/// Where a plan continues another (steering): the frame it starts from and the placement of its clip.
struct PlanContinuation {
  std::uint32_t node = 0;
  FloorMotion w;
};

struct PlannerState;

/// The path search one horizon at a time, so that a server can stream the frames of each committed
/// horizon while it plans the next (METHOD section 6: the search is a receding horizon). Stepping a
/// planner to the end gives exactly PlanPath's plan: the budget is work (SearchOptions::max_work),
/// shared out per horizon the same way, and the wall clock (SearchOptions::budget_ms, summed over the
/// time spent in Step) is only a backstop, reported as Plan::cut when it ends a horizon early.
class PathPlanner {
 public:
  /// Validates `path` and picks the start: the best frame for the path's beginning, or `from` (the
  /// plan then continues that frame and placement; its frame 0 is `from.node`).
  static StatusOr<PathPlanner> Create(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx,
                                      PathConstraint path, const SearchOptions& opt = {},
                                      std::optional<PlanContinuation> from = std::nullopt);
  PathPlanner(PathPlanner&&) noexcept;
  PathPlanner& operator=(PathPlanner&&) noexcept;
  ~PathPlanner();

  /// Searches the next horizon and commits its first steps (SearchOptions::commit_frames). Does nothing
  /// once done(). CANCELLED when SearchOptions::cancel is set.
  Status Step();
  /// The path's end is reached, or the plan cannot go on (frame cap, a dead end).
  bool done() const;
  /// The plan so far: steps, frames, segments, cost and the path figures over the committed frames.
  const Plan& plan() const;
  /// World root (x, z) of every committed output frame.
  const std::vector<Eigen::Vector2d>& trajectory() const;
  /// The search's progress along the path (metres of arc length) at committed output frame `index`.
  double progress_at(std::uint32_t index) const;
  const PathConstraint& path() const;

 private:
  explicit PathPlanner(std::unique_ptr<PlannerState> s);
  std::unique_ptr<PlannerState> s_;
};

/// Plans a walk that follows `path` (validated against the dataset) with the requested behaviours.
StatusOr<Plan> PlanPath(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const PathConstraint& path,
                        const SearchOptions& opt = {});

}  // namespace essgraph
