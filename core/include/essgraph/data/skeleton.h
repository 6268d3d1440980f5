// Skeletons, motions (local joint transforms per frame), forward kinematics, resampling, and linear
// blend skinning. Shared by the BVH loader, the generated body and the built-in character.
// Conventions: metres, Y up, column vectors (p_parent = T_local * p_child), quaternions (w, x, y, z).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"

namespace essgraph {

struct Joint {
  std::string name;
  int parent = -1;                                   ///< index into Skeleton::joints, -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< rest translation from the parent, metres
  /// End-site offset of a leaf joint (zero if none), so that leaf bones have a length.
  Eigen::Vector3d end_site = Eigen::Vector3d::Zero();
};

/// Joints in topological order: a parent always comes before its children.
struct Skeleton {
  std::vector<Joint> joints;
  int find(const std::string& name) const;  ///< -1 if absent
  std::uint32_t size() const { return static_cast<std::uint32_t>(joints.size()); }
};

/// Local transform of a joint relative to its parent.
struct LocalPose {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

/// A motion on a skeleton: num_frames * num_joints local poses, frame-major.
struct Motion {
  double fps = 30.0;
  std::uint32_t num_joints = 0;
  std::uint32_t num_frames = 0;
  std::vector<LocalPose> local;  ///< local[f * num_joints + j]

  const LocalPose& at(std::uint32_t f, std::uint32_t j) const { return local[std::size_t(f) * num_joints + j]; }
  LocalPose& at(std::uint32_t f, std::uint32_t j) { return local[std::size_t(f) * num_joints + j]; }
};

/// Global (world) transforms of every joint for one frame. out.size() == skel.size().
std::vector<Eigen::Isometry3d> ForwardKinematics(const Skeleton& skel, std::span<const LocalPose> local);
/// Global transforms of the rest pose (translation = offset, identity rotations).
std::vector<Eigen::Isometry3d> RestPoseGlobals(const Skeleton& skel);

/// Most frames Resample makes (about 1.9 hours at 30 fps): a longer result is refused (InvalidArgument)
/// before it is allocated. Documented in README.md ("Dataset manifests").
inline constexpr std::uint32_t kMaxResampledFrames = 200'000;

/// Resamples to target_fps: translations linearly, rotations by slerp. Frame k sits at time k/target_fps;
/// the last output frame is at or before the last input frame. \pre motion.num_frames >= 1.
StatusOr<Motion> Resample(const Motion& motion, double target_fps);

/// A mesh bound to bones for linear blend skinning: at most kMaxInfluences bones per vertex.
struct SkinnedMesh {
  static constexpr int kMaxInfluences = 4;
  Topology topology;
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> rest;  ///< #V by 3, metres, Y up
  std::vector<std::string> bones;                                  ///< bone names (for diagnostics)
  /// Per vertex, bone indices and weights (weights sum to 1; unused slots have weight 0).
  std::vector<std::array<std::uint16_t, kMaxInfluences>> influence_bone;
  std::vector<std::array<float, kMaxInfluences>> influence_weight;
};

/// x' = sum_b w_b * M_b * x, with M_b the skinning transform of bone b (rest space to posed space).
/// \pre skinning.size() == mesh.bones.size(). Writes #V by 3 into out.
void LinearBlendSkin(const SkinnedMesh& mesh, std::span<const Eigen::Isometry3d> skinning, MutableFrameView out);

/// Checks influence indices are in range, weights finite, non-negative and summing to 1 (1e-3).
Status ValidateSkinnedMesh(const SkinnedMesh& mesh);

}  // namespace essgraph
