// A parsed constraint checked against the dataset it is planned on: the path's labels exist in some
// clip, pose frames are in range, and mesh poses are read and matched to their nearest frame by pose
// distance. Separate from parsing, which needs no dataset (essgraph/synth/constraints.h).
#pragma once

#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/metric/pose_distance.h"
#include "essgraph/synth/constraints.h"

namespace essgraph {

/// Labels of the path's behaviours exist in some clip of `ds`; INVALID_ARGUMENT listing the dataset's
/// labels otherwise.
Status ValidatePath(const PathConstraint& path, const Dataset& ds);

/// Frames are in range; each mesh pose (a file relative to `base_dir`) is read, checked for the
/// dataset's topology and resolved to its nearest frame by pose distance. Fills PoseTarget::frame.
Status ResolvePoses(PoseConstraint& poses, const Dataset& ds, const std::string& base_dir = ".");

/// The frame of `ds` nearest to `mesh` by pose distance; INVALID_ARGUMENT "does not have the dataset's
/// topology (V vertices, same faces)" when its vertex count or faces differ. `frame_features` caches the
/// dataset's per-frame features across calls (filled on first use; pass the same vector for every pose of
/// a request).
StatusOr<std::uint32_t> NearestFrame(const Dataset& ds, const MeshFile& mesh,
                                     std::vector<PoseFeatures>& frame_features);

}  // namespace essgraph
