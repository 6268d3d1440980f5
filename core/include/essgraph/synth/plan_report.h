// What is measured and drawn of a plan once it is found: a picture from above and the foot sliding of
// its frames.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/plan.h"
#include "essgraph/synth/synthesis_index.h"

namespace essgraph {

/// SVG seen from above: the requested path (grey, with behaviour intervals labelled), the achieved root
/// trajectory coloured by the clip each frame shows, transitions marked with dots.
std::string PlanSvg(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const Plan& plan,
                    const PathConstraint* path);

/// Foot sliding of a sequence of frames (#V x 3 each, world): over every frame k > 0, the vertices
/// within kContactHeight of the lowest point of the sequence in frames k-1 and k count as in contact;
/// returns the mean, over frames with contacts, of their mean horizontal displacement, in cm.
/// With `only` (one flag per frame), counts only frames k whose flag is set (e.g. transition frames).
double FootSlidingCm(const std::vector<FramePositions>& frames, std::uint32_t* contact_frames = nullptr,
                     const std::vector<bool>* only = nullptr);

}  // namespace essgraph
