// Reaching poses at given times (METHOD section 6): an exact dynamic programme over (frame, time).
#pragma once

#include <cstdint>
#include <optional>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/plan.h"
#include "essgraph/synth/synthesis_index.h"

namespace essgraph {

/// Plans a walk that shows each pose (resolved to frames) at its time, within the tolerance: an exact
/// dynamic programme over (frame, time) between consecutive targets, pruned with the all-pairs
/// distances. Timing errors that the graph cannot avoid are reported, not hidden. With `start` the walk
/// begins at that frame (output frame 0, time 0; steering), else wherever is best.
StatusOr<Plan> PlanPoses(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const PoseConstraint& poses,
                         const SearchOptions& opt = {}, std::optional<std::uint32_t> start = std::nullopt);

}  // namespace essgraph
