// BVH clips as one dataset: every clip skinned onto one template (MakeHuman, or a body generated
// around the first clip's skeleton), so the dataset has one topology.
#include <algorithm>
#include <cmath>

#include "data/dataset_loader_internal.h"
#include "essgraph/data/body.h"
#include "essgraph/data/builtin.h"
#include "essgraph/data/bvh.h"
#include "essgraph/data/retarget.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;

StatusOr<BvhData> LoadClipMotion(const ManifestClip& mc, const std::string& units) {
  ESSGRAPH_ASSIGN_OR_RETURN(BvhData bvh, ParseBvhFile(mc.source));
  double scale = 1.0;
  if (units.empty() || units == "auto") {
    scale = GuessBvhUnitsToMetres(bvh);
  } else {
    ESSGRAPH_ASSIGN_OR_RETURN(scale, UnitsToMetres(units));
  }
  ScaleBvh(bvh, scale);
  const long long frames = bvh.motion.num_frames;
  if (mc.first_frame > 0 || mc.last_frame >= 0) {
    const long long last = mc.last_frame >= 0 ? mc.last_frame : frames - 1;
    if (mc.first_frame < 0 || mc.first_frame > last || last >= frames)
      return InvalidArgumentError(mc.source.string() + ": frame range " + std::to_string(mc.first_frame) + ".." +
                                  std::to_string(last) + " outside 0.." + std::to_string(frames - 1));
    const std::size_t j = bvh.motion.num_joints;
    std::vector<LocalPose> sliced(bvh.motion.local.begin() + mc.first_frame * j,
                                  bvh.motion.local.begin() + (last + 1) * j);
    bvh.motion.local = std::move(sliced);
    bvh.motion.num_frames = static_cast<std::uint32_t>(last - mc.first_frame + 1);
  }
  return bvh;
}

/// Pose in which to generate a body: the zero-channel pose or the first frame, whichever keeps the
/// leaf joints (hands, feet, head) furthest apart: a T-pose beats a walking frame, and a walking frame
/// beats a zero pose with every bone along one axis (Bandai).
std::vector<LocalPose> BodyReferencePose(const BvhData& bvh) {
  const Skeleton& s = bvh.skeleton;
  std::vector<LocalPose> zero(s.size()), first(s.size());
  for (std::uint32_t j = 0; j < s.size(); ++j) {
    zero[j].translation = s.joints[j].offset;
    first[j] = bvh.motion.at(0, j);
  }
  zero[0].translation = first[0].translation;
  std::vector<bool> has_child(s.size(), false);
  for (const Joint& jt : s.joints)
    if (jt.parent >= 0) has_child[jt.parent] = true;
  auto spread = [&](const std::vector<LocalPose>& pose) {
    const auto g = ForwardKinematics(s, pose);
    double best = std::numeric_limits<double>::infinity();
    for (std::uint32_t a = 0; a < s.size(); ++a)
      for (std::uint32_t b = a + 1; b < s.size(); ++b)
        if (!has_child[a] && !has_child[b]) {
          const Eigen::Vector3d pa = g[a] * s.joints[a].end_site, pb = g[b] * s.joints[b].end_site;
          best = std::min(best, (pa - pb).norm());
        }
    return best;
  };
  return spread(zero) > spread(first) ? zero : first;
}

/// A skeleton whose rest pose (offsets, identity rotations) is `pose`, in world axes.
Skeleton PosedSkeleton(const Skeleton& s, const std::vector<Eigen::Isometry3d>& g) {
  Skeleton out = s;
  for (std::uint32_t j = 0; j < s.size(); ++j) {
    const int p = s.joints[j].parent;
    out.joints[j].offset = p < 0 ? g[j].translation() : Eigen::Vector3d(g[j].translation() - g[p].translation());
    out.joints[j].end_site = g[j].linear() * s.joints[j].end_site;
  }
  return out;
}

Status SameHierarchy(const Skeleton& a, const Skeleton& b, const std::string& where) {
  if (a.size() != b.size())
    return InvalidArgumentError(where + ": skeleton has " + std::to_string(b.size()) +
                                " joints, the dataset's first clip has " + std::to_string(a.size()) +
                                " (one skeleton per dataset)");
  for (std::uint32_t j = 0; j < a.size(); ++j)
    if (a.joints[j].name != b.joints[j].name || a.joints[j].parent != b.joints[j].parent)
      return InvalidArgumentError(where + ": joint " + std::to_string(j) + " is '" + b.joints[j].name +
                                  "', the dataset's first clip has '" + a.joints[j].name +
                                  "' (one skeleton per dataset)");
  return Status::Ok();
}

void FloorAtZero(Clip& c) {
  float lo = std::numeric_limits<float>::infinity();
  for (std::size_t i = 1; i < c.positions.size(); i += 3) lo = std::min(lo, c.positions[i]);
  for (std::size_t i = 1; i < c.positions.size(); i += 3) c.positions[i] -= lo;
}

}  // namespace

StatusOr<Dataset> LoadBvhManifest(const ManifestSpec& spec) {
  Dataset ds;
  ds.name = spec.name;
  ds.source = spec.path.string();
  ds.source_units = spec.units.empty() ? "auto" : spec.units;
  if (!spec.up.empty() && spec.up != "y")
    return InvalidArgumentError(spec.path.string() + ": BVH is Y up; 'up' must be y");
  if (!spec.makehuman.empty()) {
    ESSGRAPH_ASSIGN_OR_RETURN(const TemplateRig rig, LoadMakeHumanTemplate(spec.makehuman));
    ds.topology = rig.mesh.topology;
    for (const ManifestClip& mc : spec.clips) {
      ESSGRAPH_ASSIGN_OR_RETURN(BvhData bvh, LoadClipMotion(mc, spec.units));
      ESSGRAPH_ASSIGN_OR_RETURN(const BoneMap map, SelectBoneMap(bvh.skeleton));
      RetargetOptions ro;
      ro.target_fps = mc.fps;
      ro.clip_name = mc.name;
      auto clip = SkinBvhOntoTemplate(bvh, rig, map, ro);
      if (!clip.ok()) return clip.status().WithContext(mc.source.string());
      clip->name = mc.name;
      clip->labels = mc.labels;
      clip->cyclic = mc.cyclic;
      ds.clips.push_back(std::move(*clip));
    }
    return ds;
  }
  // Generated body around the first clip's skeleton, in its most spread-out pose.
  Skeleton reference;
  std::vector<Eigen::Isometry3d> reference_globals;
  SkinnedMesh body;
  for (const ManifestClip& mc : spec.clips) {
    ESSGRAPH_ASSIGN_OR_RETURN(BvhData bvh, LoadClipMotion(mc, spec.units));
    if (reference.joints.empty()) {
      reference = bvh.skeleton;
      reference_globals = ForwardKinematics(reference, BodyReferencePose(bvh));
      auto generated = GenerateBody(PosedSkeleton(reference, reference_globals));
      if (!generated.ok()) return generated.status().WithContext(mc.source.string() + ": generating a body");
      body = std::move(*generated);
      ds.topology = body.topology;
    } else {
      ESSGRAPH_RETURN_IF_ERROR(SameHierarchy(reference, bvh.skeleton, mc.source.string()));
    }
    if (std::abs(bvh.motion.fps - mc.fps) > 1e-4 * mc.fps) {
      ESSGRAPH_ASSIGN_OR_RETURN(bvh.motion, Resample(bvh.motion, mc.fps));
    }
    Clip clip;
    clip.name = mc.name;
    clip.fps = mc.fps;
    clip.labels = mc.labels;
    clip.cyclic = mc.cyclic;
    clip.num_vertices = body.topology.num_vertices;
    clip.positions.resize(std::size_t(bvh.motion.num_frames) * clip.num_vertices * 3);
    clip.num_frames = bvh.motion.num_frames;
    std::vector<Eigen::Isometry3d> skinning(reference.size());
    for (std::uint32_t f = 0; f < bvh.motion.num_frames; ++f) {
      const auto g = ForwardKinematics(
          bvh.skeleton, std::span(bvh.motion.local).subspan(std::size_t(f) * reference.size(), reference.size()));
      for (std::uint32_t b = 0; b < reference.size(); ++b) skinning[b] = g[b] * reference_globals[b].inverse();
      LinearBlendSkin(body, skinning, clip.frame(f));
    }
    FloorAtZero(clip);
    ds.clips.push_back(std::move(clip));
  }
  return ds;
}

}  // namespace essgraph

namespace essgraph {

StatusOr<Dataset> LoadBuiltin(const LoadOptions& opt) {
  // Built once per process (about 0.3 s), then copied: callers own their dataset.
  static const StatusOr<BuiltinCharacter> character = MakeBuiltinCharacter();
  if (!character.ok()) return character.status().WithContext("building the built-in character");
  Dataset ds = character->dataset;
  if (!opt.name.empty()) ds.name = opt.name;
  return ds;
}

}  // namespace essgraph
