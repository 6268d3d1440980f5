// What the searches precompute once per dataset + graph (METHOD section 6): roots, velocities, foot
// contacts, junction placements and per-label lower bounds.
//
// Every frame of a plan has a world placement: a rigid motion on the floor (yaw about +Y, horizontal
// translation) applied to the clip's own coordinates. It changes only at junctions: a transition u -> v
// aligns the target clip so that the first target frame of the blend sits where the source frame u is
// (AlignOnFloor), and a cyclic wrap (last -> first) aligns the first frame one step ahead of the last.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"

namespace essgraph {

/// p -> R_y(yaw) p + t on the floor plane (x, z); R_y as in pose_distance.h.
struct FloorMotion {
  double c = 1, s = 0;  ///< cos and sin of the yaw
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  static FloorMotion FromYaw(double yaw, const Eigen::Vector2d& t);
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const {
    return {c * p.x() + s * p.y() + t.x(), -s * p.x() + c * p.y() + t.y()};
  }
  Eigen::Vector2d rotate(const Eigen::Vector2d& p) const { return {c * p.x() + s * p.y(), -s * p.x() + c * p.y()}; }
  FloorMotion then(const FloorMotion& inner) const;  ///< this ∘ inner
  double yaw() const;
};

/// Foot contact detection: a vertex is planted when it is at most this far above its clip's lowest
/// point (metres) and moves less than this horizontally (metres per second).
inline constexpr double kContactHeight = 0.03;
inline constexpr double kContactSpeed = 0.3;
/// A transition aligns the target clip on a foot planted through its whole blend (in every blended frame
/// of both clips) when at least this many vertices are: BuildSynthesisIndex's edge_motion.
inline constexpr std::size_t kMinPlantedVertices = 8;
/// The path search's look-ahead (SynthesisIndex::ahead): kLookAheadSteps samples kLookAheadStride frames
/// apart (1 s at 30 fps).
inline constexpr std::uint32_t kLookAheadSteps = 6, kLookAheadStride = 5;
/// Root speed (m/s) from which an acyclic clip counts as moving (SynthesisIndex::standing).
inline constexpr double kMovingSpeed = 0.2;

struct SynthesisIndex {
  /// Precomputed per dataset + graph: roots, junction alignments, label lower bounds.
  std::uint32_t n = 0;
  std::vector<Eigen::Vector2d> root;      ///< per frame: centroid on the floor (clip coordinates)
  std::vector<double> root_height;        ///< per frame: centroid height
  std::vector<Eigen::Vector2d> velocity;  ///< per frame: root velocity in m/frame (clip coordinates)
  std::vector<std::uint32_t> clip_of;
  std::vector<std::uint32_t> successor;           ///< original successor of each frame (kNoNode at an acyclic end)
  std::vector<FloorMotion> successor_motion;      ///< placement change along that original edge (wraps only)
  std::vector<FloorMotion> edge_motion;           ///< per graph edge: placement of the target clip (transitions)
  std::vector<std::string> labels;                ///< every label of the dataset
  std::vector<std::vector<bool>> clip_has_label;  ///< [label][clip]
  /// [label][frame]: min over frames g with the label of dist(frame, g) / distance_scale (0 if the
  /// frame has it): an exact lower bound on the realism cost of getting there.
  std::vector<std::vector<float>> dist_to_label;
  /// [frame]: vertices planted on the floor (within kContactHeight of the clip's floor and moving
  /// less than kContactSpeed horizontally), sorted.
  std::vector<std::vector<std::uint32_t>> contacts;
  double max_speed = 0;             ///< m per frame, over all frames
  std::vector<double> label_speed;  ///< [label]: mean root speed of its clips, m per frame
  double fps = 30;
  double distance_scale = 1;
  /// Path search, per frame f, [f * kLookAheadSteps + j]: the root, in f's clip coordinates, after
  /// playing the clip on for (j + 1) kLookAheadStride frames (following wraps; past an acyclic end, on
  /// at its last velocity): the ordering look-ahead.
  std::vector<Eigen::Vector2d> ahead;
  /// Per frame: no transition leaves it or any later frame of its (acyclic) clip: a plan that gets
  /// here ends at the clip's end.
  std::vector<std::uint8_t> trapped;
  /// Per frame: a moving clip's standing start or end (path plans take no transition into it).
  std::vector<std::uint8_t> standing;
  int label_index(const std::string& l) const;  ///< -1 if unknown
};

/// align_planted_feet: a transition's junction alignment (edge_motion: AlignOnFloor of the first target
/// frame onto the source frame) is then moved on the floor so that the foot planted through the whole
/// blend (PlantedThroughBlend, at least kMinPlantedVertices vertices) is where both clips put it: the
/// blend has nothing to slide from. Off only to measure what it does (essgraph synth --no-foot-align).
StatusOr<SynthesisIndex> BuildSynthesisIndex(const Dataset& ds, const BuiltGraph& g, bool align_planted_feet = true);

/// The vertices planted (SynthesisIndex::contacts) in every frame a transition blends, source and target
/// alike: a foot on the floor through the whole blend. Sorted. `scratch` is reused storage.
void PlantedThroughBlend(const SynthesisIndex& idx, const std::vector<WarpStep>& warp, std::vector<std::uint32_t>& out,
                         std::vector<std::uint32_t>& scratch);

}  // namespace essgraph
