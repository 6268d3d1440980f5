#include "essgraph/data/skeleton.h"

#include <cmath>

namespace essgraph {

int Skeleton::find(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<Eigen::Isometry3d> ForwardKinematics(const Skeleton& skel, std::span<const LocalPose> local) {
  std::vector<Eigen::Isometry3d> g(skel.size());
  for (std::size_t j = 0; j < skel.size(); ++j) {
    Eigen::Isometry3d l = Eigen::Isometry3d::Identity();
    l.linear() = local[j].rotation.toRotationMatrix();
    l.translation() = local[j].translation;
    const int p = skel.joints[j].parent;
    g[j] = p < 0 ? l : g[p] * l;
  }
  return g;
}

std::vector<Eigen::Isometry3d> RestPoseGlobals(const Skeleton& skel) {
  std::vector<LocalPose> local(skel.size());
  for (std::size_t j = 0; j < skel.size(); ++j) local[j].translation = skel.joints[j].offset;
  return ForwardKinematics(skel, local);
}

StatusOr<Motion> Resample(const Motion& motion, double target_fps) {
  if (!(target_fps > 0) || !std::isfinite(target_fps))
    return InvalidArgumentError("target frame rate must be positive, got " + std::to_string(target_fps));
  if (motion.num_frames == 0) return InvalidArgumentError("cannot resample an empty motion");
  if (!(motion.fps > 0)) return InvalidArgumentError("motion has frame rate " + std::to_string(motion.fps));
  const double duration = (motion.num_frames - 1) / motion.fps;
  const double frames = std::floor(duration * target_fps + 1e-9) + 1;
  if (!(frames <= kMaxResampledFrames))
    return InvalidArgumentError("resampling " + std::to_string(motion.num_frames) + " frames at " +
                                std::to_string(motion.fps) + " fps to " + std::to_string(target_fps) +
                                " fps makes more than the limit of " + std::to_string(kMaxResampledFrames) + " frames");
  const auto out_frames = static_cast<std::uint32_t>(frames);
  Motion out;
  out.fps = target_fps;
  out.num_joints = motion.num_joints;
  out.num_frames = out_frames;
  out.local.resize(std::size_t(out_frames) * motion.num_joints);
  for (std::uint32_t k = 0; k < out_frames; ++k) {
    const double src = k / target_fps * motion.fps;
    auto f0 = static_cast<std::uint32_t>(std::floor(src));
    if (f0 >= motion.num_frames - 1) f0 = motion.num_frames - 1;
    const std::uint32_t f1 = std::min(f0 + 1, motion.num_frames - 1);
    const double t = f1 == f0 ? 0.0 : src - f0;
    for (std::uint32_t j = 0; j < motion.num_joints; ++j) {
      const LocalPose& a = motion.at(f0, j);
      const LocalPose& b = motion.at(f1, j);
      LocalPose& o = out.at(k, j);
      o.translation = (1 - t) * a.translation + t * b.translation;
      o.rotation = a.rotation.slerp(t, b.rotation).normalized();
    }
  }
  return out;
}

void LinearBlendSkin(const SkinnedMesh& mesh, std::span<const Eigen::Isometry3d> skinning, MutableFrameView out) {
  const Eigen::Index nv = mesh.rest.rows();
  for (Eigen::Index v = 0; v < nv; ++v) {
    const Eigen::Vector3d x = mesh.rest.row(v).transpose();
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    const auto& bi = mesh.influence_bone[v];
    const auto& wi = mesh.influence_weight[v];
    for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k) {
      if (wi[k] == 0.0f) continue;
      y += double(wi[k]) * (skinning[bi[k]] * x);
    }
    out.row(v) = y.transpose().cast<float>();
  }
}

Status ValidateSkinnedMesh(const SkinnedMesh& mesh) {
  const std::size_t nv = mesh.rest.rows();
  if (mesh.topology.num_vertices != nv)
    return InvalidArgumentError("skinned mesh: topology has " + std::to_string(mesh.topology.num_vertices) +
                                " vertices, rest pose has " + std::to_string(nv));
  if (mesh.influence_bone.size() != nv || mesh.influence_weight.size() != nv)
    return InvalidArgumentError("skinned mesh: influences do not cover every vertex");
  for (std::size_t v = 0; v < nv; ++v) {
    double sum = 0;
    for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k) {
      const float w = mesh.influence_weight[v][k];
      if (!std::isfinite(w) || w < 0)
        return InvalidArgumentError("skinned mesh: vertex " + std::to_string(v) + " has weight " + std::to_string(w));
      if (w > 0 && mesh.influence_bone[v][k] >= mesh.bones.size())
        return InvalidArgumentError("skinned mesh: vertex " + std::to_string(v) + " names bone " +
                                    std::to_string(mesh.influence_bone[v][k]) + " of " +
                                    std::to_string(mesh.bones.size()));
      sum += w;
    }
    if (std::abs(sum - 1.0) > 1e-3)
      return InvalidArgumentError("skinned mesh: weights of vertex " + std::to_string(v) + " sum to " +
                                  std::to_string(sum));
  }
  return Status::Ok();
}

}  // namespace essgraph
