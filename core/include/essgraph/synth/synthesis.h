// Turning the essential graph into motion a user asked for (METHOD section 6): plans that follow a
// behavioural path or reach poses at given times, found by search over the essential graph with the
// exact all-pairs distances as lower bounds. One header per part, included here for the callers that
// use all of them.
#pragma once

#include "essgraph/synth/constraints.h"
#include "essgraph/synth/path_search.h"
#include "essgraph/synth/plan.h"
#include "essgraph/synth/plan_report.h"
#include "essgraph/synth/pose_search.h"
#include "essgraph/synth/resolve_constraints.h"
#include "essgraph/synth/synthesis_index.h"
