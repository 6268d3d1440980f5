// Joint names -> body parts, and what follows from them: default radii, stature, the arms-out bind
// pose. Names follow the BVH conventions of CMU, Bandai-Namco, Mixamo and essgraph's own.
#include <cctype>
#include <initializer_list>
#include <numbers>
#include <string>

#include "body_internal.h"

namespace essgraph {
namespace body_detail {

/// Children of every joint, in joint order.
std::vector<std::vector<int>> ChildrenOf(const Skeleton& skel) {
  std::vector<std::vector<int>> ch(skel.size());
  for (std::uint32_t j = 0; j < skel.size(); ++j)
    if (skel.joints[j].parent >= 0) ch[skel.joints[j].parent].push_back(static_cast<int>(j));
  return ch;
}

namespace {

/// Body part of a joint, from its name; the bone that starts at the joint has this part's thickness.
enum class Part {
  kPelvis,
  kSpine,
  kChest,
  kNeck,
  kHead,
  kShoulder,
  kUpperArm,
  kLowerArm,
  kHand,
  kFinger,
  kUpperLeg,
  kLowerLeg,
  kFoot,
  kToe,
  kUnknown
};

std::string Lower(const std::string& s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool ContainsAny(const std::string& s, std::initializer_list<const char*> words) {
  for (const char* w : words)
    if (s.find(w) != std::string::npos) return true;
  return false;
}

/// Classifies a joint name (BVH conventions of CMU, Bandai-Namco, Mixamo and essgraph's own).
/// "hip" is ambiguous: CMU's LHipJoint is the pelvis side, other rigs call the thigh joint "Hip";
/// a short bone (under 12% of the stature) or the root makes it pelvis.
Part ClassifyName(const std::string& name, bool is_root, double bone_length, double stature) {
  const std::string n = Lower(name);
  if (ContainsAny(n, {"index", "middle", "ring", "pinky", "thumb", "finger"})) return Part::kFinger;
  if (ContainsAny(n, {"toe"})) return Part::kToe;
  if (ContainsAny(n, {"foot", "ankle"})) return Part::kFoot;
  if (ContainsAny(n, {"hand", "wrist", "palm"})) return Part::kHand;
  if (ContainsAny(n, {"forearm", "lowerarm", "lower_arm", "elbow"})) return Part::kLowerArm;
  if (ContainsAny(n, {"upperarm", "upper_arm", "humerus", "arm"})) return Part::kUpperArm;
  if (ContainsAny(n, {"shoulder", "clavicle", "collar"})) return Part::kShoulder;
  if (ContainsAny(n, {"upleg", "upperleg", "upper_leg", "thigh"})) return Part::kUpperLeg;
  if (ContainsAny(n, {"lowerleg", "lower_leg", "leg", "shin", "calf", "knee"})) return Part::kLowerLeg;
  if (ContainsAny(n, {"head", "skull"})) return Part::kHead;
  if (ContainsAny(n, {"neck"})) return Part::kNeck;
  if (ContainsAny(n, {"chest", "thorax", "spine1", "spine2", "spine3", "upperback"})) return Part::kChest;
  if (ContainsAny(n, {"spine", "back", "abdomen", "waist", "torso", "belly"})) return Part::kSpine;
  if (ContainsAny(n, {"hip", "pelvis"})) {
    if (is_root || bone_length < 0.12 * stature) return Part::kPelvis;
    return Part::kUpperLeg;
  }
  if (is_root) return Part::kPelvis;
  return Part::kUnknown;
}

/// Radius at the joint and at its end site, as fractions of the stature (a 1.75 m adult's build).
struct PartRadius {
  double joint, end;
};
PartRadius RadiusOf(Part p) {
  switch (p) {
    case Part::kPelvis:
      return {0.060, 0.050};
    case Part::kSpine:
      return {0.057, 0.050};
    case Part::kChest:
      return {0.064, 0.050};
    case Part::kNeck:
      return {0.029, 0.029};
    case Part::kHead:
      return {0.047, 0.052};
    case Part::kShoulder:
      return {0.034, 0.030};
    case Part::kUpperArm:
      return {0.029, 0.025};
    case Part::kLowerArm:
      return {0.023, 0.019};
    case Part::kHand:
      return {0.018, 0.016};
    case Part::kFinger:
      return {0.008, 0.007};
    case Part::kUpperLeg:
      return {0.047, 0.033};
    case Part::kLowerLeg:
      return {0.031, 0.025};
    case Part::kFoot:
      return {0.021, 0.018};
    case Part::kToe:
      return {0.016, 0.012};
    case Part::kUnknown:
      break;
  }
  return {0.0, 0.0};
}

/// Rest-pose global position of every joint.
std::vector<Vector3d> RestPositionsOf(const Skeleton& skel) {
  const std::vector<Eigen::Isometry3d> g = RestPoseGlobals(skel);
  std::vector<Vector3d> p(g.size());
  for (std::size_t j = 0; j < g.size(); ++j) p[j] = g[j].translation();
  return p;
}

/// Longest bone from a joint (to a child or its end site), metres.
double LongestBone(const Skeleton& skel, const std::vector<std::vector<int>>& children, int j) {
  double len = skel.joints[j].end_site.norm();
  for (int c : children[j]) len = std::max(len, skel.joints[c].offset.norm());
  return len;
}

/// Number of leaves (end effectors) below each joint, itself included when it is a leaf.
std::vector<int> LeafCounts(const Skeleton& skel, const std::vector<std::vector<int>>& children) {
  std::vector<int> n(skel.size(), 0);
  for (int j = static_cast<int>(skel.size()) - 1; j >= 0; --j) {
    if (children[j].empty()) n[j] = 1;
    for (int c : children[j]) n[j] += n[c];
  }
  return n;
}

/// Body part of every joint (parents first, so a "shoulder" below a collar becomes the upper arm).
std::vector<Part> ClassifyJoints(const Skeleton& skel, const std::vector<std::vector<int>>& children, double stature) {
  std::vector<Part> parts(skel.size(), Part::kUnknown);
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    const double bone = LongestBone(skel, children, static_cast<int>(j));
    const int parent = skel.joints[j].parent;
    Part part = ClassifyName(skel.joints[j].name, parent < 0, bone, stature);
    // CMU's cgspeed rigs name the upper-arm joint "LeftShoulder" below a "LeftCollar".
    if (part == Part::kShoulder && parent >= 0 && parts[parent] == Part::kShoulder) part = Part::kUpperArm;
    parts[j] = part;
  }
  return parts;
}

/// A root that only carries the trajectory (Bandai's joint_Root on the floor under Hips): one child,
/// and either the child is the pelvis or the root is named like a reference node. Its bone to the
/// pelvis would be a pillar between the legs, so it gets no geometry.
bool IsCarrierRoot(const Skeleton& skel, const std::vector<std::vector<int>>& children) {
  if (children[0].size() != 1 || HasEndSite(skel.joints[0])) return false;
  const std::string root = Lower(skel.joints[0].name), child = Lower(skel.joints[children[0][0]].name);
  return ContainsAny(child, {"hip", "pelvis"}) ||
         ContainsAny(root, {"root", "reference", "world", "origin", "master", "trajectory"});
}

}  // namespace

std::vector<Eigen::Quaterniond> ArmsOutBindRotations(const Skeleton& skel, double stature) {
  const auto children = ChildrenOf(skel);
  const std::vector<Part> parts = ClassifyJoints(skel, children, stature);
  const std::vector<Vector3d> pos = RestPositionsOf(skel);
  std::vector<Eigen::Quaterniond> rot(skel.size(), Eigen::Quaterniond::Identity());
  Vector3d up = Vector3d::UnitY();
  for (std::uint32_t j = 0; j < skel.size(); ++j)
    if (parts[j] == Part::kHead && (pos[j] - pos[0]).norm() > 1e-9) {
      up = (pos[j] - pos[0]).normalized();
      break;
    }
  const double c = std::cos(std::numbers::pi / 4), s = std::sin(std::numbers::pi / 4);
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    const int parent = skel.joints[j].parent;
    if (parts[j] != Part::kUpperArm || (parent >= 0 && parts[parent] == Part::kUpperArm)) continue;
    if (children[j].size() != 1) continue;
    int trunk = parent;
    while (trunk >= 0 && parts[trunk] != Part::kChest && parts[trunk] != Part::kSpine &&
           parts[trunk] != Part::kPelvis && parts[trunk] != Part::kNeck)
      trunk = skel.joints[trunk].parent;
    if (trunk < 0) continue;
    Vector3d out = pos[j] - pos[trunk];
    out -= up * up.dot(out);
    const Vector3d bone = pos[children[j][0]] - pos[j];
    if (out.norm() < 1e-6 || bone.norm() < 1e-6) continue;
    const Vector3d target = c * out.normalized() - s * up;
    rot[j] = Eigen::Quaterniond::FromTwoVectors(bone.normalized(), target);
  }
  return rot;
}

}  // namespace body_detail

using namespace body_detail;

double EstimateStature(const Skeleton& skel) {
  if (skel.size() == 0) return 0;
  const auto children = ChildrenOf(skel);
  // Longest leaf-to-leaf path: for each joint, the two deepest downward branches.
  std::vector<double> down(skel.size(), 0.0);
  double best = 0;
  for (int j = static_cast<int>(skel.size()) - 1; j >= 0; --j) {
    double first = skel.joints[j].end_site.norm(), second = 0;
    for (int c : children[j]) {
      const double branch = down[c] + skel.joints[c].offset.norm();
      if (branch > first) {
        second = first;
        first = branch;
      } else if (branch > second) {
        second = branch;
      }
    }
    down[j] = first;
    if (j == 0 && IsCarrierRoot(skel, children)) continue;  // its bone to the pelvis is not body
    best = std::max(best, first + second);
  }
  return best / 1.4;
}

BoneRadii DefaultBoneRadii(const Skeleton& skel, const BodyOptions& opt) {
  const double stature = opt.stature > 0 ? opt.stature : EstimateStature(skel);
  const auto children = ChildrenOf(skel);
  const std::vector<int> leaves = LeafCounts(skel, children);
  const std::vector<Part> parts = ClassifyJoints(skel, children, stature);
  BoneRadii r;
  r.joint.resize(skel.size());
  r.end.resize(skel.size());
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    PartRadius pr = RadiusOf(parts[j]);
    if (parts[j] == Part::kUnknown) {
      // Unknown names: trunk-like if three or more end effectors hang below, else a limb whose
      // thickness follows its length.
      if (leaves[j] >= 3) {
        pr = {0.05, 0.045};
      } else {
        const double bone = LongestBone(skel, children, static_cast<int>(j));
        const double frac = std::clamp(0.15 * bone / std::max(stature, 1e-9), 0.008, 0.035);
        pr = {frac, 0.8 * frac};
      }
    }
    r.joint[j] = pr.joint * stature * opt.radius_scale;
    r.end[j] = pr.end * stature * opt.radius_scale;
    if (j == 0 && IsCarrierRoot(skel, children)) r.joint[j] = r.end[j] = 0;
    if (j < opt.joint_radius.size() && opt.joint_radius[j] > 0) r.joint[j] = opt.joint_radius[j];
    if (j < opt.end_radius.size() && opt.end_radius[j] > 0) r.end[j] = opt.end_radius[j];
  }
  return r;
}

}  // namespace essgraph
