// A parsed constraint checked against the dataset it is planned on: the path's labels exist in some
// clip, pose frames are in range, and mesh poses are read and matched to their nearest frame by pose
// distance. Separate from parsing, which needs no dataset (essgraph/synth/constraints.h).
#pragma once

#include <string>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/synth/constraints.h"

namespace essgraph {

/// Labels of the path's behaviours exist in some clip of `ds`; INVALID_ARGUMENT listing the dataset's
/// labels otherwise.
Status ValidatePath(const PathConstraint& path, const Dataset& ds);

/// Frames are in range; each mesh pose (a file relative to `base_dir`) is read, checked for the
/// dataset's topology and resolved to its nearest frame by pose distance. Fills PoseTarget::frame.
Status ResolvePoses(PoseConstraint& poses, const Dataset& ds, const std::string& base_dir = ".");

}  // namespace essgraph
