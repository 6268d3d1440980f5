// The built-in character: essgraph's embedded default dataset, generated in code (no files).
//
// A 21-joint humanoid skeleton (Y up, metres, facing +Z, left = +X, about 1.75 m tall, feet on
// y = 0, A-pose rest), a body generated around it (GenerateBody, several thousand triangles), and
// six procedurally animated clips at 30 fps, skinned into a Dataset named "builtin":
//   walk        cyclic, 1.3 m/s, two gait cycles          labels walk, locomotion
//   run         cyclic, 3.0 m/s, two cycles, flight phase  labels run, locomotion
//   turn_left   walking while turning 90 degrees left      labels turn_left, turn, walk
//   turn_right  the mirror: 90 degrees right               labels turn_right, turn, walk
//   jump        acyclic: stand, crouch, take off, flight, land, recover   labels jump
//   idle        cyclic, 4 s: breathing, weight shift, look around         labels idle, stand
// Legs are solved by two-bone IK onto planted footprints (heel and toe rockers pivot about the
// ankle and the ball, so stance feet do not slide); pelvis, spine, arms and head follow
// phase-coupled joint-angle curves; root trajectories are integrated from speed and heading.
// Deterministic: no randomness, no unordered iteration; the same bytes on every run.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/body.h"
#include "essgraph/data/dataset.h"
#include "essgraph/data/skeleton.h"

namespace essgraph {

struct BuiltinOptions {
  /// Triangle budget of the generated body.
  int target_triangles = 8000;
};

/// Everything the built-in dataset was made from, for later stages that want joints (foot contacts).
struct BuiltinCharacter {
  Skeleton skeleton;
  SkinnedMesh body;  ///< bone b == skeleton joint b
  /// One motion per dataset clip, same order; dataset.clips[c] frame f is the skinned motions[c] frame f.
  std::vector<Motion> motions;
  /// Per clip: for a cyclic clip, the root translation (metres) from frame 0 to the frame after the
  /// last, i.e. frame N would be frame 0 moved by this (walk, run: the clip's forward distance; idle:
  /// zero). Zero for acyclic clips.
  std::vector<Eigen::Vector3d> cycle_offsets;
  Dataset dataset;  ///< name "builtin"

  /// Index of a clip by name, -1 if absent.
  int clip_index(std::string_view name) const;
};

/// Builds the character from scratch (about 0.3 s in Release: body ~0.2 s, six clips ~0.1 s).
/// Deterministic: the same bytes on every run.
StatusOr<BuiltinCharacter> MakeBuiltinCharacter(const BuiltinOptions& options = {});

/// The built-in character with default options, built once on first use (thread-safe) and kept.
/// Aborts with a message if it cannot be built (a bug; the unit tests build it).
const BuiltinCharacter& GetBuiltinCharacter();
/// Shorthands for GetBuiltinCharacter().dataset / .skeleton.
const Dataset& BuiltinDataset();
const Skeleton& BuiltinSkeleton();
/// Motion of a built-in clip by name, nullptr if there is no such clip.
const Motion* BuiltinMotion(std::string_view clip);

/// Names of the built-in clips, in dataset order.
std::vector<std::string> BuiltinClipNames();

}  // namespace essgraph
