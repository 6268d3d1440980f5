// Retargeting BVH motion onto a skinned template (the MakeHuman body) and skinning it into a Clip.
//
// Owner: the mocap/retargeting work (retarget.cpp). Inputs come from essgraph/bvh.h (a BvhData already
// scaled to metres) and from a template directory; the output is an essgraph::Clip whose topology is
// the template's (TemplateRig::mesh.topology), so many BVH clips skinned onto one template make one
// Dataset of one character.
//
// Conventions: metres, Y up, column vectors; rotations are 3x3 orthonormal matrices or quaternions; a
// skinning transform maps a rest-pose point of the template to its posed position (x' = R x + t).
// The output lives in the BVH's world axes (Bandai and CMU are Y up; the template's rest pose faces +Z
// but the skinned body faces wherever the BVH body faces), with horizontal positions scaled by the
// leg-length ratio (see RetargetBvhToTemplate) and, by default, the floor at y = 0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/bvh.h"
#include "essgraph/data/dataset.h"
#include "essgraph/data/skeleton.h"

namespace essgraph {

/// One bone of a template armature, in the rest pose.
struct TemplateBone {
  std::string name;
  int parent = -1;                                 ///< index into TemplateRig::bones, -1 for the root
  Eigen::Vector3d head = Eigen::Vector3d::Zero();  ///< joint the bone rotates about, metres
  Eigen::Vector3d tail = Eigen::Vector3d::Zero();  ///< end of the bone, metres
};

/// Template bones whose rest HEADS are the body landmarks used by retargeting: hips give the lateral
/// axis (right hip -> left hip) and the pelvis centre, hip -> neck the up axis, hip -> knee -> ankle the
/// leg length. Defaults are MakeHuman's (default.mhskel) names.
struct TemplateLandmarks {
  std::string left_hip = "upperleg01.L", right_hip = "upperleg01.R";
  std::string left_knee = "lowerleg01.L", right_knee = "lowerleg01.R";
  std::string left_ankle = "foot.L", right_ankle = "foot.R";
  std::string neck = "neck01";
};

/// A skinned template: mesh + armature.
struct TemplateRig {
  /// Rest mesh (metres, Y up), triangles, up to 4 influences per vertex with weights summing to 1.
  /// mesh.bones[i] == bones[i].name: influence indices index `bones`.
  SkinnedMesh mesh;
  std::vector<TemplateBone> bones;  ///< parents before children; exactly one root, bones[0]
  TemplateLandmarks landmarks;
  int find(std::string_view name) const;  ///< bone index, -1 if absent
};

/// Loads a template from three files: a triangle OBJ (v and f lines; polygons are fan-triangulated;
/// other lines ignored), an armature JSON {"bones": {name: {"parent": name|null, "head": [x,y,z],
/// "tail": [x,y,z]}}} and a weights JSON {"weights": {bone: [[vertex, weight], ...]}}. Every length is
/// multiplied by units_to_metres. Per vertex the 4 largest weights are kept and renormalised to sum 1.
/// Errors: NotFound (missing file), InvalidArgument (malformed file, unknown parent or weight bone,
/// vertex index out of range, a vertex without weights, cycles / several roots in the armature).
StatusOr<TemplateRig> LoadTemplateRig(const std::filesystem::path& obj, const std::filesystem::path& armature_json,
                                      const std::filesystem::path& weights_json, double units_to_metres);

/// The MakeHuman template directory: body_only_tri.obj, skeleton_rest.json, body_weights.json.
/// Units come from skeleton_rest.json's "units" ("decimetres ...", MakeHuman's base.obj units) and are
/// converted to metres; the default TemplateLandmarks apply.
StatusOr<TemplateRig> LoadMakeHumanTemplate(const std::filesystem::path& dir);

/// Which BVH joint drives which template bone. Template bones not in the map follow their parent
/// rigidly. Several template bones may map to one BVH joint (they then move as one rigid group).
/// The template root and every TemplateLandmarks bone must be mapped.
struct BoneMap {
  std::string name;                                    ///< "bandai", "cmu", "cmu-asf" or the caller's
  std::map<std::string, std::string> template_to_bvh;  ///< template bone -> BVH joint
  /// Mapped template bones that keep their template rest angle to their parent in the reference pose
  /// (and then follow their joint's rotation relative to it) instead of being aligned with the BVH
  /// bone's direction. For joints the two skeletons place differently: CMU's collar starts mid-chest,
  /// so its direction rises 30 degrees where MakeHuman's clavicle is level, and aligning hunches the
  /// shoulders.
  std::set<std::string> keep_rest_angle;
};

/// The built-in maps from MakeHuman bone names to:
///  "bandai"  Bandai Namco Research Motion Dataset (Hips, Spine, Chest, Neck, Head, Shoulder_L,
///            UpperArm_L, LowerArm_L, Hand_L, UpperLeg_L, LowerLeg_L, Foot_L, Toes_L, ..._R),
///  "cmu"     CMU database, cgspeed BVH naming (Hips, LHipJoint, LeftUpLeg, LeftLeg, LeftFoot,
///            LeftToeBase, LowerBack, Spine, Spine1, Neck, Neck1, Head, LeftShoulder, LeftArm,
///            LeftForeArm, LeftHand, LeftFingerBase, ...; e.g. assimp's 01_01.bvh),
///  "cmu-asf" CMU database with ASF-like names (Hips, LHipJoint, LeftHip, LeftKnee, LeftAnkle, LeftToe,
///            lowerback, Chest, Chest2, lowerneck, Neck, Head, LeftCollar, LeftShoulder, LeftElbow,
///            LeftWrist, lhand, ...; e.g. 131_01.bvh).
const std::vector<BoneMap>& BuiltinBoneMaps();
/// A built-in map by name; NotFound otherwise. Copy it and edit template_to_bvh to override entries.
StatusOr<BoneMap> BuiltinBoneMap(std::string_view name);
/// The first built-in map all of whose BVH joint names exist in the skeleton; FailedPrecondition
/// (naming the closest map and its missing joints) if none fits.
StatusOr<BoneMap> SelectBoneMap(const Skeleton& bvh_skeleton);

struct RetargetOptions {
  /// Output frame rate; the BVH motion is resampled with essgraph::Resample when it differs.
  double target_fps = 30.0;
  /// The BVH pose matched to the template's rest pose: a frame index of the INPUT motion, or
  /// kZeroChannelRest for the pose with every channel zero (offsets only). Default: frame 0. The
  /// zero-channel pose is only meaningful for files whose zero pose is anatomical (CMU); Bandai's
  /// zero pose has every bone along +-X and, compared with its own frames, thighs rolled by 180
  /// degrees about the bone, which the body axes cannot see. A captured frame has anatomical roll.
  int reference_frame = 0;
  static constexpr int kZeroChannelRest = -1;
  /// Shift the clip vertically so that its lowest vertex over all frames is at y = 0 (in
  /// SkinBvhOntoTemplate; RetargetBvhToTemplate leaves heights as BVH heights times
  /// trajectory_scale). Estimating the floor from the ankle joints instead (lowest ankle at its rest
  /// height above the soles) was tried and is worse: in Bandai's run the ankle is lowest while the
  /// toes strike, which put the toes 9 cm into the floor.
  bool floor_at_zero = true;
  std::string clip_name;  ///< empty: the BVH source's file stem
};

/// Per-frame skinning transforms of every template bone (rest space -> posed space, metres).
struct BoneAnimation {
  double fps = 30.0;
  std::uint32_t num_frames = 0;
  std::uint32_t num_bones = 0;
  std::vector<Eigen::Isometry3d> skinning;  ///< skinning[f * num_bones + b]
  /// Factor applied to the BVH hip-centre trajectory: template leg length / BVH leg length.
  double trajectory_scale = 1.0;

  std::span<const Eigen::Isometry3d> frame(std::uint32_t f) const {
    return {skinning.data() + std::size_t(f) * num_bones, num_bones};
  }
};

/// Retargets a BVH motion (in metres) onto the template's armature.
///
/// Rotations. Per mapped template bone b driven by BVH joint j, with Q_j(t) the BVH joint's global
/// rotation and "ref" the reference pose (RetargetOptions::reference_frame):
///     dR_b(t) = Q_j(t) * Q_j(ref)^T * C_b,
/// C_b a constant rotation taking b's template rest frame to j's BVH frame in the reference pose. Both
/// frames are built from two vectors by Gram-Schmidt: primary = the bone direction (template: from the
/// head of b's group, i.e. the bones around b mapped to j, to the head of the nearest descendant bone
/// mapped to a BVH descendant of j; BVH: from j to that joint), secondary = the body's lateral axis
/// (right hip -> left hip), or the forward axis (left x up, up = pelvis centre -> neck) for bones
/// within 60 degrees of the lateral axis in either skeleton (clavicles, arms in an A- or T-pose).
/// Bones mapped to the pelvis joint (the template root's) use the body frames themselves. Mapped
/// bones with no mapped descendant (hands, head, toes in Bandai, whose end sites have length 0) and
/// the map's keep_rest_angle bones keep their template rest angle to their parent at ref and then
/// follow j's rotation relative to ref: C_b = dR_parent(ref). Unmapped bones inherit their parent's
/// dR (rigid).
///
/// Positions. Bone heads chain down the template, head_b(t) = head_p(t) + dR_p(t) (head_b_rest -
/// head_p_rest), so the template keeps its own bone lengths; the template's pelvis centre (mid hips)
/// follows the BVH's mid-hip point times trajectory_scale = template leg length / BVH leg length
/// (hip-knee-ankle, mean of both legs: pose-independent, unlike hip height in Bandai's zero pose).
/// Skinning transform of b: x -> dR_b(t) (x - head_b_rest) + head_b(t). No floor shift here.
///
/// Frames. When the BVH frame rate equals target_fps within 1e-4 the frames are used as they are
/// (files round the frame time: Bandai's 0.0333333 s is 30.00003 fps), otherwise the motion is
/// resampled first (essgraph::Resample).
///
/// Errors: InvalidArgument (the map names a bone or joint that does not exist, leaves the root or a
/// landmark unmapped, or names an unmapped keep_rest_angle bone; bad fps or reference frame;
/// degenerate body axes), FailedPrecondition (a motion without frames).
StatusOr<BoneAnimation> RetargetBvhToTemplate(const BvhData& bvh_in_metres, const TemplateRig& rig, const BoneMap& map,
                                              const RetargetOptions& opt);

/// RetargetBvhToTemplate, then LinearBlendSkin per frame: a Clip with num_vertices = the template's,
/// fps = opt.target_fps, frames at k / target_fps, and (opt.floor_at_zero) the lowest vertex of the
/// clip at y = 0. The Clip's topology is rig.mesh.topology. About 0.55 ms per frame (13380
/// vertices, 4 influences, one core): Bandai's 273-frame walk in 150 ms.
StatusOr<Clip> SkinBvhOntoTemplate(const BvhData& bvh_in_metres, const TemplateRig& rig, const BoneMap& map,
                                   const RetargetOptions& opt);

}  // namespace essgraph
