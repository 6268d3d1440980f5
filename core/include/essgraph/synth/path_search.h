// Following a behavioural path (METHOD section 6): a receding-horizon branch and bound over segments of
// the essential graph, with the exact all-pairs distances as lower bounds.
#pragma once

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/plan.h"
#include "essgraph/synth/synthesis_index.h"

namespace essgraph {

/// Plans a walk that follows `path` (validated against the dataset) with the requested behaviours.
StatusOr<Plan> PlanPath(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const PathConstraint& path,
                        const SearchOptions& opt = {});

}  // namespace essgraph
