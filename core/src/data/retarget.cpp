// Template loading (OBJ + armature/weights JSON), built-in bone maps, BVH -> template retargeting and
// skinning. See retarget.h for the method.
#include "essgraph/data/retarget.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <queue>
#include <sstream>
#include <unordered_map>

#include "util/json_read.h"
#include "util/text_guard.h"
#include "util/text_number.h"

namespace essgraph {
namespace {

using json = nlohmann::json;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// ---------------------------------------------------------------------------------------------------
// Minimal OBJ reader for the template mesh: "v x y z" and "f a b c ..." (a = i, i/t, i//n or i/t/n;
// negative = relative), polygons fanned into triangles.
//
// It is not mesh_io's ReadMeshFile, which reads animation frames, because the template needs what that
// reader does not give: (1) positions in double precision (MeshFile holds float32 frames; rounding the
// template's rest positions to float before the unit scale would change every retargeted vertex), and
// (2) negative face indices counted back from the vertices read so far, the OBJ rule (ReadMeshFile
// resolves them against the file's total, which is what frame files with trailing faces mean). Its
// errors say "line N" and give the vertices read so far. Numbers go through the shared text_number
// scanner; only the token and index rules are its own.

struct ObjMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
};

std::vector<std::string_view> SplitWs(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while ((pos = line.find_first_not_of(" \t\r", pos)) != std::string_view::npos) {
    std::size_t end = line.find_first_of(" \t\r", pos);
    if (end == std::string_view::npos) end = line.size();
    out.push_back(line.substr(pos, end - pos));
    pos = end;
  }
  return out;
}

StatusOr<std::string> ReadWholeFile(const std::filesystem::path& path, std::string_view what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return NotFoundError(std::string(what) + " not found: " + path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("cannot open " + std::string(what) + ": " + path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

StatusOr<ObjMesh> ReadObj(const std::filesystem::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string file_text, ReadWholeFile(path, "OBJ file"));
  const std::string_view text = text_guard::SkipUtf8Bom(file_text);
  ObjMesh mesh;
  std::size_t start = 0;
  int line_no = 0;
  const auto error = [&](const std::string& m) {
    return InvalidArgumentError(path.string() + ": line " + std::to_string(line_no) + ": " + m);
  };
  std::vector<std::uint32_t> poly;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line(text.data() + start, end - start);
    start = end + 1;
    ++line_no;
    const auto tok = SplitWs(line);
    if (tok.empty()) continue;
    if (tok[0] == "v") {
      if (tok.size() < 4) return error("vertex needs 3 coordinates");
      Vec3 p;
      for (int k = 0; k < 3; ++k) {
        const auto x = text_number::ParseNumber<double>(tok[1 + k]);
        if (!x || !std::isfinite(*x)) return error("bad vertex coordinate '" + text_guard::Printable(tok[1 + k]) + "'");
        p[k] = *x;
      }
      mesh.vertices.push_back(p);
    } else if (tok[0] == "f") {
      if (tok.size() < 4) return error("face needs at least 3 vertices");
      poly.clear();
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const std::string_view idx = tok[k].substr(0, tok[k].find('/'));
        const std::optional<long long> parsed = text_number::ParseNumber<long long>(idx);
        if (!parsed || *parsed == 0) return error("bad face index '" + text_guard::Printable(tok[k]) + "'");
        const long long i = *parsed;
        const long long n = static_cast<long long>(mesh.vertices.size());
        const long long zero_based = i > 0 ? i - 1 : n + i;
        if (zero_based < 0 || zero_based >= n)
          return error("face index " + std::to_string(i) + " out of range (" + std::to_string(n) + " vertices so far)");
        poly.push_back(static_cast<std::uint32_t>(zero_based));
      }
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) mesh.triangles.push_back({poly[0], poly[k], poly[k + 1]});
    }
  }
  if (mesh.vertices.empty() || mesh.triangles.empty())
    return InvalidArgumentError(path.string() + ": no vertices or no faces");
  return mesh;
}

StatusOr<json> ReadJson(const std::filesystem::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(path, "JSON file"));
  std::string syntax_error;
  std::optional<json> j = ParseJsonText(text, &syntax_error);
  if (!j) return InvalidArgumentError(path.string() + ": " + syntax_error);
  return std::move(*j);
}

StatusOr<Vec3> JsonVec3(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3) return InvalidArgumentError(what + " must be an array of 3 numbers");
  Vec3 v;
  for (int k = 0; k < 3; ++k) {
    if (!j[k].is_number()) return InvalidArgumentError(what + " must be an array of 3 numbers");
    v[k] = j[k].get<double>();
    if (!std::isfinite(v[k])) return InvalidArgumentError(what + " is not finite");
  }
  return v;
}

/// Armature JSON -> bones sorted parents-first (breadth-first from the single root).
StatusOr<std::vector<TemplateBone>> ReadArmature(const json& doc, const std::string& src, double scale) {
  if (!doc.is_object() || !doc.contains("bones") || !doc["bones"].is_object())
    return InvalidArgumentError(src + ": expected an object with \"bones\"");
  struct Raw {
    std::string name, parent;
    Vec3 head, tail;
  };
  std::vector<Raw> raw;
  std::unordered_map<std::string, std::size_t> index;
  for (const auto& [name, b] : doc["bones"].items()) {
    if (!b.is_object()) return InvalidArgumentError(src + ": bone '" + name + "' is not an object");
    Raw r;
    r.name = name;
    if (b.contains("parent") && b["parent"].is_string())
      r.parent = b["parent"].get<std::string>();
    else if (b.contains("parent") && !b["parent"].is_null())
      return InvalidArgumentError(src + ": bone '" + name + "': parent must be a name or null");
    ESSGRAPH_ASSIGN_OR_RETURN(r.head, JsonVec3(b.value("head", json()), src + ": bone '" + name + "' head"));
    ESSGRAPH_ASSIGN_OR_RETURN(r.tail, JsonVec3(b.value("tail", json()), src + ": bone '" + name + "' tail"));
    index[name] = raw.size();
    raw.push_back(std::move(r));
  }
  std::vector<std::vector<std::size_t>> children(raw.size());
  std::vector<std::size_t> roots;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (raw[i].parent.empty()) {
      roots.push_back(i);
      continue;
    }
    const auto it = index.find(raw[i].parent);
    if (it == index.end())
      return InvalidArgumentError(src + ": bone '" + raw[i].name + "' has unknown parent '" + raw[i].parent + "'");
    children[it->second].push_back(i);
  }
  if (roots.size() != 1)
    return InvalidArgumentError(src + ": armature must have exactly one root bone, found " +
                                std::to_string(roots.size()));
  std::vector<TemplateBone> bones;
  std::vector<int> new_index(raw.size(), -1);
  std::queue<std::size_t> todo;
  todo.push(roots[0]);
  while (!todo.empty()) {
    const std::size_t i = todo.front();
    todo.pop();
    new_index[i] = static_cast<int>(bones.size());
    const int parent = raw[i].parent.empty() ? -1 : new_index[index.at(raw[i].parent)];
    bones.push_back(TemplateBone{raw[i].name, parent, raw[i].head * scale, raw[i].tail * scale});
    for (std::size_t c : children[i]) todo.push(c);
  }
  if (bones.size() != raw.size())
    return InvalidArgumentError(src + ": armature has a cycle (" + std::to_string(raw.size() - bones.size()) +
                                " bones not reachable from the root)");
  return bones;
}

/// Weights JSON -> per-vertex 4 largest influences, renormalised.
Status ReadWeights(const json& doc, const std::string& src, const std::vector<TemplateBone>& bones, SkinnedMesh& mesh) {
  if (!doc.is_object() || !doc.contains("weights") || !doc["weights"].is_object())
    return InvalidArgumentError(src + ": expected an object with \"weights\"");
  std::unordered_map<std::string, std::uint16_t> bone_index;
  for (std::size_t b = 0; b < bones.size(); ++b) bone_index[bones[b].name] = static_cast<std::uint16_t>(b);
  const std::size_t nv = mesh.rest.rows();
  std::vector<std::vector<std::pair<float, std::uint16_t>>> per_vertex(nv);
  for (const auto& [name, list] : doc["weights"].items()) {
    const auto it = bone_index.find(name);
    if (it == bone_index.end()) return InvalidArgumentError(src + ": weights for unknown bone '" + name + "'");
    if (!list.is_array()) return InvalidArgumentError(src + ": weights of '" + name + "' must be an array");
    for (const auto& e : list) {
      if (!e.is_array() || e.size() != 2 || !e[0].is_number_integer() || !e[1].is_number())
        return InvalidArgumentError(src + ": weights of '" + name + "' must be [vertex, weight] pairs");
      const auto v = e[0].get<long long>();
      const double w = e[1].get<double>();
      if (v < 0 || static_cast<std::size_t>(v) >= nv)
        return InvalidArgumentError(src + ": bone '" + name + "' weights vertex " + std::to_string(v) + " of " +
                                    std::to_string(nv));
      if (!std::isfinite(w) || w < 0)
        return InvalidArgumentError(src + ": bone '" + name + "' has weight " + std::to_string(w));
      if (w > 0) per_vertex[v].emplace_back(static_cast<float>(w), it->second);
    }
  }
  mesh.influence_bone.assign(nv, {});
  mesh.influence_weight.assign(nv, {});
  for (std::size_t v = 0; v < nv; ++v) {
    auto& inf = per_vertex[v];
    if (inf.empty()) return InvalidArgumentError(src + ": vertex " + std::to_string(v) + " has no skin weights");
    std::sort(inf.begin(), inf.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    const std::size_t k = std::min<std::size_t>(inf.size(), SkinnedMesh::kMaxInfluences);
    double sum = 0;
    for (std::size_t i = 0; i < k; ++i) sum += inf[i].first;
    for (std::size_t i = 0; i < k; ++i) {
      mesh.influence_bone[v][i] = inf[i].second;
      mesh.influence_weight[v][i] = static_cast<float>(inf[i].first / sum);
    }
  }
  return Status::Ok();
}

/// "decimetres (base.obj units)" -> 0.1; also short names understood by UnitsToMetres.
StatusOr<double> ParseUnitsWord(const std::string& units) {
  const std::string word = units.substr(0, units.find_first_of(" \t("));
  static const std::pair<const char*, double> kLong[] = {
      {"metres", 1.0},       {"meters", 1.0},       {"decimetres", 0.1},   {"decimeters", 0.1}, {"centimetres", 0.01},
      {"centimeters", 0.01}, {"millimetres", 1e-3}, {"millimeters", 1e-3}, {"inches", 0.0254}};
  for (const auto& [name, f] : kLong)
    if (word == name) return f;
  return UnitsToMetres(word);
}

// ---------------------------------------------------------------------------------------------------
// Retargeting helpers.

/// Orthonormal frame with columns (primary, secondary made orthogonal, primary x secondary).
/// \pre primary and secondary are not parallel.
Mat3 FrameFromTwoVectors(const Vec3& primary, const Vec3& secondary) {
  const Vec3 e1 = primary.normalized();
  const Vec3 e2 = (secondary - secondary.dot(e1) * e1).normalized();
  Mat3 f;
  f.col(0) = e1;
  f.col(1) = e2;
  f.col(2) = e1.cross(e2);
  return f;
}

/// Body axes: columns lateral (right hip -> left hip), up (pelvis centre -> neck, orthogonal to
/// lateral), forward (lateral x up, i.e. left x up).
struct BodyFrame {
  Vec3 pelvis = Vec3::Zero();  ///< mid-point of the hips
  Mat3 axes = Mat3::Identity();
  Vec3 lateral() const { return axes.col(0); }
  Vec3 forward() const { return axes.col(2); }
};

StatusOr<BodyFrame> MakeBodyFrame(const Vec3& left_hip, const Vec3& right_hip, const Vec3& neck,
                                  const std::string& who) {
  BodyFrame b;
  b.pelvis = 0.5 * (left_hip + right_hip);
  const Vec3 lat = left_hip - right_hip;
  const Vec3 up = neck - b.pelvis;
  if (lat.norm() < 1e-9 || up.norm() < 1e-9 || lat.normalized().cross(up.normalized()).norm() < 0.1)
    return InvalidArgumentError(who + ": degenerate body axes (hips coincide or neck in line with the hips)");
  b.axes = FrameFromTwoVectors(lat, up);  // columns: lateral, up, lateral x up = forward
  return b;
}

/// A template bone's plan: which BVH joint drives it and with which constant.
struct BonePlan {
  int joint = -1;             ///< BVH joint, -1 = unmapped (inherits its parent's rotation)
  Mat3 k = Mat3::Identity();  ///< Q_j(ref)^T * C_b, so that dR_b(t) = Q_j(t) * k
};

bool IsBvhDescendant(const Skeleton& s, int k, int j) {
  for (int p = s.joints[k].parent; p >= 0; p = s.joints[p].parent)
    if (p == j) return true;
  return false;
}

/// Mapped template bones -> BVH joint index; validates names.
StatusOr<std::vector<int>> ResolveMap(const TemplateRig& rig, const Skeleton& skel, const BoneMap& map) {
  for (const std::string& bone : map.keep_rest_angle)
    if (!map.template_to_bvh.count(bone))
      return InvalidArgumentError("bone map '" + map.name + "': keep_rest_angle names '" + bone +
                                  "', which is not mapped");
  std::vector<int> joint_of(rig.bones.size(), -1);
  for (const auto& [bone, joint] : map.template_to_bvh) {
    const int b = rig.find(bone);
    if (b < 0) return InvalidArgumentError("bone map '" + map.name + "': template has no bone '" + bone + "'");
    const int j = skel.find(joint);
    if (j < 0) return InvalidArgumentError("bone map '" + map.name + "': BVH has no joint '" + joint + "'");
    joint_of[b] = j;
  }
  const TemplateLandmarks& l = rig.landmarks;
  for (const std::string* name : {&rig.bones[0].name, &l.left_hip, &l.right_hip, &l.left_knee, &l.right_knee,
                                  &l.left_ankle, &l.right_ankle, &l.neck}) {
    const int b = rig.find(*name);
    if (b < 0) return InvalidArgumentError("template has no landmark bone '" + *name + "'");
    if (joint_of[b] < 0)
      return InvalidArgumentError("bone map '" + map.name + "' must map the template bone '" + *name + "'");
  }
  return joint_of;
}

/// The head of the group of bones around b that are mapped to the same joint: b's highest ancestor
/// reachable through bones mapped to joint_of[b].
int GroupTop(const TemplateRig& rig, const std::vector<int>& joint_of, int b) {
  int a = b;
  while (rig.bones[a].parent >= 0 && joint_of[rig.bones[a].parent] == joint_of[b]) a = rig.bones[a].parent;
  return a;
}

/// The nearest descendant of `top` (fewest generations, then head nearest to top's tail) mapped to a
/// BVH joint that is a strict BVH descendant of j. -1 if none.
int NextMappedBone(const TemplateRig& rig, const std::vector<std::vector<int>>& children,
                   const std::vector<int>& joint_of, const Skeleton& skel, int top, int j) {
  std::vector<int> level = children[top];
  while (!level.empty()) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (int c : level) {
      const int k = joint_of[c];
      if (k < 0 || k == j || !IsBvhDescendant(skel, k, j)) continue;
      const double d = (rig.bones[c].head - rig.bones[top].tail).norm();
      if (d < best_d) {
        best_d = d;
        best = c;
      }
    }
    if (best >= 0) return best;
    std::vector<int> next;
    for (int c : level) next.insert(next.end(), children[c].begin(), children[c].end());
    level = std::move(next);
  }
  return -1;
}

Vec3 LandmarkHead(const TemplateRig& rig, const std::string& name) { return rig.bones[rig.find(name)].head; }

/// Everything constant over the clip.
struct RetargetPlan {
  std::vector<BonePlan> bones;
  int pelvis_joint = -1;
  int left_hip_joint = -1, right_hip_joint = -1;
  Vec3 template_pelvis = Vec3::Zero();
  double scale = 1.0;
};

double LegLength(const Vec3& hip, const Vec3& knee, const Vec3& ankle) {
  return (knee - hip).norm() + (ankle - knee).norm();
}

/// Global joint transforms of the BVH's reference pose (a frame, or all channels zero).
StatusOr<std::vector<Eigen::Isometry3d>> ReferenceGlobals(const BvhData& bvh, int reference_frame) {
  if (reference_frame == RetargetOptions::kZeroChannelRest) return RestPoseGlobals(bvh.skeleton);
  if (reference_frame < 0 || static_cast<std::uint32_t>(reference_frame) >= bvh.motion.num_frames)
    return InvalidArgumentError("reference frame " + std::to_string(reference_frame) + " is not in 0.." +
                                std::to_string(bvh.motion.num_frames - 1) + " (or kZeroChannelRest)");
  const std::size_t nj = bvh.motion.num_joints;
  return ForwardKinematics(bvh.skeleton,
                           std::span<const LocalPose>(bvh.motion.local.data() + std::size_t(reference_frame) * nj, nj));
}

/// C_b for a bone aligned by direction: template frame (dir_t, secondary) -> BVH frame (dir_b, secondary),
/// the secondary axis being lateral, or forward for bones within 60 degrees of the lateral axis.
Mat3 AlignBone(const Vec3& dir_t, const Vec3& dir_b, const BodyFrame& body_t, const BodyFrame& body_b) {
  const double along_lateral =
      std::max(std::abs(dir_t.normalized().dot(body_t.lateral())), std::abs(dir_b.normalized().dot(body_b.lateral())));
  const bool use_forward = along_lateral > 0.5;
  const Vec3 sec_t = use_forward ? body_t.forward() : body_t.lateral();
  const Vec3 sec_b = use_forward ? body_b.forward() : body_b.lateral();
  return FrameFromTwoVectors(dir_b, sec_b) * FrameFromTwoVectors(dir_t, sec_t).transpose();
}

/// Tops of the groups that keep their template rest angle (a group keeps it if any member is listed).
std::vector<bool> KeepRestAngleGroups(const TemplateRig& rig, const BoneMap& map, const std::vector<int>& joint_of) {
  std::vector<bool> keep(rig.bones.size(), false);
  for (const std::string& name : map.keep_rest_angle) keep[GroupTop(rig, joint_of, rig.find(name))] = true;
  return keep;
}

StatusOr<RetargetPlan> MakePlan(const BvhData& bvh, const TemplateRig& rig, const BoneMap& map,
                                const RetargetOptions& opt) {
  const Skeleton& skel = bvh.skeleton;
  ESSGRAPH_ASSIGN_OR_RETURN(const std::vector<int> joint_of, ResolveMap(rig, skel, map));
  ESSGRAPH_ASSIGN_OR_RETURN(const std::vector<Eigen::Isometry3d> ref, ReferenceGlobals(bvh, opt.reference_frame));
  const TemplateLandmarks& lm = rig.landmarks;
  const auto joint_at = [&](const std::string& bone) { return joint_of[rig.find(bone)]; };
  const auto pos = [&](int j) -> Vec3 { return ref[j].translation(); };
  const auto head = [&](const std::string& bone) { return LandmarkHead(rig, bone); };

  RetargetPlan plan;
  plan.pelvis_joint = joint_of[0];
  plan.left_hip_joint = joint_at(lm.left_hip);
  plan.right_hip_joint = joint_at(lm.right_hip);
  ESSGRAPH_ASSIGN_OR_RETURN(const BodyFrame body_t,
                            MakeBodyFrame(head(lm.left_hip), head(lm.right_hip), head(lm.neck), "template"));
  ESSGRAPH_ASSIGN_OR_RETURN(const BodyFrame body_b,
                            MakeBodyFrame(pos(plan.left_hip_joint), pos(plan.right_hip_joint), pos(joint_at(lm.neck)),
                                          bvh.source + " (reference pose)"));
  plan.template_pelvis = body_t.pelvis;
  const double leg_t = 0.5 * (LegLength(head(lm.left_hip), head(lm.left_knee), head(lm.left_ankle)) +
                              LegLength(head(lm.right_hip), head(lm.right_knee), head(lm.right_ankle)));
  const double leg_b =
      0.5 * (LegLength(pos(plan.left_hip_joint), pos(joint_at(lm.left_knee)), pos(joint_at(lm.left_ankle))) +
             LegLength(pos(plan.right_hip_joint), pos(joint_at(lm.right_knee)), pos(joint_at(lm.right_ankle))));
  if (!(leg_b > 1e-9)) return InvalidArgumentError(bvh.source + ": legs of length 0 in the reference pose");
  plan.scale = leg_t / leg_b;

  std::vector<std::vector<int>> children(rig.bones.size());
  for (std::size_t b = 1; b < rig.bones.size(); ++b) children[rig.bones[b].parent].push_back(static_cast<int>(b));
  const std::vector<bool> keep = KeepRestAngleGroups(rig, map, joint_of);
  const Mat3 c_body = body_b.axes * body_t.axes.transpose();
  std::vector<Mat3> dr_ref(rig.bones.size(), Mat3::Identity());  // dR_b at the reference pose (= C_b)
  plan.bones.resize(rig.bones.size());
  for (std::size_t b = 0; b < rig.bones.size(); ++b) {  // parents first
    const int j = joint_of[b];
    if (j < 0) {  // unmapped (never the root): rigid with the parent
      dr_ref[b] = dr_ref[rig.bones[b].parent];
      continue;
    }
    const int top = GroupTop(rig, joint_of, static_cast<int>(b));
    const int next = j == plan.pelvis_joint ? -1 : NextMappedBone(rig, children, joint_of, skel, top, j);
    const Vec3 dir_t = next >= 0 ? Vec3(rig.bones[next].head - rig.bones[top].head) : Vec3::Zero();
    const Vec3 dir_b = next >= 0 ? Vec3(pos(joint_of[next]) - pos(j)) : Vec3::Zero();
    if (j == plan.pelvis_joint)
      dr_ref[b] = c_body;
    else if (dir_t.norm() < 1e-9 || dir_b.norm() < 1e-9 || keep[top])  // keep the rest angle to the parent
      dr_ref[b] = dr_ref[rig.bones[top].parent];
    else
      dr_ref[b] = AlignBone(dir_t, dir_b, body_t, body_b);
    plan.bones[b].joint = j;
    plan.bones[b].k = ref[j].linear().transpose() * dr_ref[b];
  }
  return plan;
}

}  // namespace

int TemplateRig::find(std::string_view name) const {
  for (std::size_t i = 0; i < bones.size(); ++i)
    if (bones[i].name == name) return static_cast<int>(i);
  return -1;
}

StatusOr<TemplateRig> LoadTemplateRig(const std::filesystem::path& obj, const std::filesystem::path& armature_json,
                                      const std::filesystem::path& weights_json, double units_to_metres) {
  if (!(units_to_metres > 0) || !std::isfinite(units_to_metres))
    return InvalidArgumentError("units_to_metres must be positive, got " + std::to_string(units_to_metres));
  ESSGRAPH_ASSIGN_OR_RETURN(ObjMesh m, ReadObj(obj));
  ESSGRAPH_ASSIGN_OR_RETURN(const json arm, ReadJson(armature_json));
  ESSGRAPH_ASSIGN_OR_RETURN(const json wts, ReadJson(weights_json));
  TemplateRig rig;
  ESSGRAPH_ASSIGN_OR_RETURN(rig.bones, ReadArmature(arm, armature_json.string(), units_to_metres));
  if (rig.bones.size() > std::numeric_limits<std::uint16_t>::max())
    return InvalidArgumentError(armature_json.string() + ": too many bones");
  SkinnedMesh& mesh = rig.mesh;
  mesh.topology.num_vertices = static_cast<std::uint32_t>(m.vertices.size());
  mesh.topology.triangles = std::move(m.triangles);
  mesh.rest.resize(static_cast<Eigen::Index>(m.vertices.size()), 3);
  for (std::size_t v = 0; v < m.vertices.size(); ++v) mesh.rest.row(v) = m.vertices[v].transpose() * units_to_metres;
  for (const TemplateBone& b : rig.bones) mesh.bones.push_back(b.name);
  ESSGRAPH_RETURN_IF_ERROR(ReadWeights(wts, weights_json.string(), rig.bones, mesh));
  ESSGRAPH_RETURN_IF_ERROR(ValidateSkinnedMesh(mesh));
  return rig;
}

StatusOr<TemplateRig> LoadMakeHumanTemplate(const std::filesystem::path& dir) {
  const auto armature = dir / "skeleton_rest.json";
  ESSGRAPH_ASSIGN_OR_RETURN(const json arm, ReadJson(armature));
  double scale = 0.1;  // MakeHuman base.obj units
  if (arm.is_object() && arm.contains("units") && arm["units"].is_string()) {
    auto s = ParseUnitsWord(arm["units"].get<std::string>());
    if (!s.ok())
      return InvalidArgumentError(armature.string() + ": unknown units '" + arm["units"].get<std::string>() + "'");
    scale = *s;
  }
  return LoadTemplateRig(dir / "body_only_tri.obj", armature, dir / "body_weights.json", scale);
}

// ---------------------------------------------------------------------------------------------------
// Built-in maps.

namespace {

/// Adds `bones` (MakeHuman names, ".L"/".R" suffix added for sided entries) -> joint.
void Put(BoneMap& m, std::initializer_list<const char*> bones, const std::string& joint) {
  for (const char* b : bones) m.template_to_bvh[b] = joint;
}

void PutSided(BoneMap& m, std::initializer_list<const char*> bones, const std::string& left, const std::string& right) {
  for (const char* b : bones) {
    m.template_to_bvh[std::string(b) + ".L"] = left;
    m.template_to_bvh[std::string(b) + ".R"] = right;
  }
}

constexpr std::initializer_list<const char*> kToes = {"toe1-1", "toe1-2", "toe2-1", "toe2-2", "toe2-3",
                                                      "toe3-1", "toe3-2", "toe3-3", "toe4-1", "toe4-2",
                                                      "toe4-3", "toe5-1", "toe5-2", "toe5-3"};

std::vector<BoneMap> MakeBuiltinMaps() {
  std::vector<BoneMap> maps;
  {
    // Bandai: Hips drives the pelvis and the lower spine up to the Spine joint (15.7 cm up); Spine at a
    // third of hips->neck matches spine02, Chest matches spine01.
    BoneMap m;
    m.name = "bandai";
    Put(m, {"root", "spine05", "spine04", "spine03", "pelvis.L", "pelvis.R"}, "Hips");
    Put(m, {"spine02"}, "Spine");
    Put(m, {"spine01"}, "Chest");
    Put(m, {"neck01", "neck02", "neck03"}, "Neck");
    Put(m, {"head"}, "Head");
    PutSided(m, {"clavicle", "shoulder01"}, "Shoulder_L", "Shoulder_R");
    PutSided(m, {"upperarm01", "upperarm02"}, "UpperArm_L", "UpperArm_R");
    PutSided(m, {"lowerarm01", "lowerarm02"}, "LowerArm_L", "LowerArm_R");
    PutSided(m, {"wrist"}, "Hand_L", "Hand_R");
    PutSided(m, {"upperleg01", "upperleg02"}, "UpperLeg_L", "UpperLeg_R");
    PutSided(m, {"lowerleg01", "lowerleg02"}, "LowerLeg_L", "LowerLeg_R");
    PutSided(m, {"foot"}, "Foot_L", "Foot_R");
    PutSided(m, kToes, "Toes_L", "Toes_R");
    maps.push_back(std::move(m));
  }
  {
    // CMU, cgspeed names. Zero-length BVH bones (Spine1 -> Neck, LeftHand -> LeftFingerBase) are
    // skipped by mapping to the child joint, whose global rotation includes the parent's.
    BoneMap m;
    m.name = "cmu";
    Put(m, {"root"}, "Hips");
    PutSided(m, {"pelvis"}, "LHipJoint", "RHipJoint");
    Put(m, {"spine05", "spine04", "spine03"}, "LowerBack");
    Put(m, {"spine02"}, "Spine");
    Put(m, {"spine01"}, "Neck");
    Put(m, {"neck01", "neck02", "neck03"}, "Neck1");
    Put(m, {"head"}, "Head");
    PutSided(m, {"clavicle", "shoulder01"}, "LeftShoulder", "RightShoulder");
    m.keep_rest_angle = {"clavicle.L", "clavicle.R"};  // the collar starts mid-chest
    PutSided(m, {"upperarm01", "upperarm02"}, "LeftArm", "RightArm");
    PutSided(m, {"lowerarm01", "lowerarm02"}, "LeftForeArm", "RightForeArm");
    PutSided(m, {"wrist"}, "LeftFingerBase", "RightFingerBase");
    PutSided(m, {"upperleg01", "upperleg02"}, "LeftUpLeg", "RightUpLeg");
    PutSided(m, {"lowerleg01", "lowerleg02"}, "LeftLeg", "RightLeg");
    PutSided(m, {"foot"}, "LeftFoot", "RightFoot");
    PutSided(m, kToes, "LeftToeBase", "RightToeBase");
    maps.push_back(std::move(m));
  }
  {
    // CMU with ASF-like names (131_01.bvh). Chest2 and LeftWrist have zero-length bones: map to
    // lowerneck and lhand.
    BoneMap m;
    m.name = "cmu-asf";
    Put(m, {"root"}, "Hips");
    PutSided(m, {"pelvis"}, "LHipJoint", "RHipJoint");
    Put(m, {"spine05", "spine04", "spine03"}, "lowerback");
    Put(m, {"spine02"}, "Chest");
    Put(m, {"spine01"}, "lowerneck");
    Put(m, {"neck01", "neck02", "neck03"}, "Neck");
    Put(m, {"head"}, "Head");
    PutSided(m, {"clavicle", "shoulder01"}, "LeftCollar", "RightCollar");
    m.keep_rest_angle = {"clavicle.L", "clavicle.R"};  // the collar starts mid-chest
    PutSided(m, {"upperarm01", "upperarm02"}, "LeftShoulder", "RightShoulder");
    PutSided(m, {"lowerarm01", "lowerarm02"}, "LeftElbow", "RightElbow");
    PutSided(m, {"wrist"}, "lhand", "rhand");
    PutSided(m, {"upperleg01", "upperleg02"}, "LeftHip", "RightHip");
    PutSided(m, {"lowerleg01", "lowerleg02"}, "LeftKnee", "RightKnee");
    PutSided(m, {"foot"}, "LeftAnkle", "RightAnkle");
    PutSided(m, kToes, "LeftToe", "RightToe");
    maps.push_back(std::move(m));
  }
  return maps;
}

}  // namespace

const std::vector<BoneMap>& BuiltinBoneMaps() {
  static const std::vector<BoneMap> maps = MakeBuiltinMaps();
  return maps;
}

StatusOr<BoneMap> BuiltinBoneMap(std::string_view name) {
  for (const BoneMap& m : BuiltinBoneMaps())
    if (m.name == name) return m;
  return NotFoundError("no built-in bone map named '" + std::string(name) + "' (bandai, cmu, cmu-asf)");
}

StatusOr<BoneMap> SelectBoneMap(const Skeleton& bvh_skeleton) {
  const BoneMap* closest = nullptr;
  std::vector<std::string> closest_missing;
  for (const BoneMap& m : BuiltinBoneMaps()) {
    std::vector<std::string> missing;
    for (const auto& [bone, joint] : m.template_to_bvh)
      if (bvh_skeleton.find(joint) < 0 && std::find(missing.begin(), missing.end(), joint) == missing.end())
        missing.push_back(joint);
    if (missing.empty()) return m;
    if (!closest || missing.size() < closest_missing.size()) {
      closest = &m;
      closest_missing = std::move(missing);
    }
  }
  std::string list;
  for (std::size_t i = 0; i < closest_missing.size() && i < 8; ++i) list += (i ? ", " : "") + closest_missing[i];
  if (closest_missing.size() > 8) list += ", ...";
  return FailedPreconditionError("no built-in bone map fits this skeleton; closest is '" +
                                 (closest ? closest->name : std::string("?")) + "', missing joints: " + list +
                                 " (pass a BoneMap)");
}

// ---------------------------------------------------------------------------------------------------
// Retargeting and skinning.

StatusOr<BoneAnimation> RetargetBvhToTemplate(const BvhData& bvh, const TemplateRig& rig, const BoneMap& map,
                                              const RetargetOptions& opt) {
  if (bvh.skeleton.size() == 0) return InvalidArgumentError(bvh.source + ": empty skeleton");
  if (bvh.motion.num_frames == 0) return FailedPreconditionError(bvh.source + ": motion has no frames");
  if (rig.bones.empty() || rig.mesh.bones.size() != rig.bones.size())
    return InvalidArgumentError("template rig has no bones or its mesh bones do not match");
  if (!(opt.target_fps > 0) || !std::isfinite(opt.target_fps))
    return InvalidArgumentError("target fps must be positive, got " + std::to_string(opt.target_fps));
  ESSGRAPH_ASSIGN_OR_RETURN(const RetargetPlan plan, MakePlan(bvh, rig, map, opt));

  Motion resampled;
  const Motion* motion = &bvh.motion;
  if (std::abs(bvh.motion.fps - opt.target_fps) > 1e-4 * opt.target_fps) {
    ESSGRAPH_ASSIGN_OR_RETURN(resampled, Resample(bvh.motion, opt.target_fps));
    motion = &resampled;
  }

  const std::size_t nb = rig.bones.size();
  BoneAnimation out;
  out.fps = opt.target_fps;
  out.num_frames = motion->num_frames;
  out.num_bones = static_cast<std::uint32_t>(nb);
  out.trajectory_scale = plan.scale;
  out.skinning.resize(std::size_t(out.num_frames) * nb);
  std::vector<Mat3> dr(nb);
  std::vector<Vec3> head(nb);
  for (std::uint32_t f = 0; f < out.num_frames; ++f) {
    const auto g = ForwardKinematics(
        bvh.skeleton,
        std::span<const LocalPose>(motion->local.data() + std::size_t(f) * motion->num_joints, motion->num_joints));
    const Vec3 pelvis_b = 0.5 * (g[plan.left_hip_joint].translation() + g[plan.right_hip_joint].translation());
    for (std::size_t b = 0; b < nb; ++b) {
      const TemplateBone& bone = rig.bones[b];
      const BonePlan& bp = plan.bones[b];
      const int p = bone.parent;
      dr[b] = bp.joint >= 0 ? Mat3(g[bp.joint].linear() * bp.k) : dr[p];  // the root is always mapped
      head[b] = p < 0 ? Vec3(plan.scale * pelvis_b + dr[b] * (bone.head - plan.template_pelvis))
                      : Vec3(head[p] + dr[p] * (bone.head - rig.bones[p].head));
      Eigen::Isometry3d& m = out.skinning[std::size_t(f) * nb + b];
      m.setIdentity();
      m.linear() = dr[b];
      m.translation() = head[b] - dr[b] * bone.head;
    }
  }
  return out;
}

StatusOr<Clip> SkinBvhOntoTemplate(const BvhData& bvh, const TemplateRig& rig, const BoneMap& map,
                                   const RetargetOptions& opt) {
  ESSGRAPH_ASSIGN_OR_RETURN(const BoneAnimation anim, RetargetBvhToTemplate(bvh, rig, map, opt));
  Clip clip;
  clip.name = opt.clip_name.empty() ? std::filesystem::path(bvh.source).stem().string() : opt.clip_name;
  clip.fps = anim.fps;
  clip.num_vertices = rig.mesh.topology.num_vertices;
  clip.num_frames = anim.num_frames;
  clip.positions.resize(std::size_t(clip.num_frames) * clip.num_vertices * 3);
  for (std::uint32_t f = 0; f < clip.num_frames; ++f) LinearBlendSkin(rig.mesh, anim.frame(f), clip.frame(f));
  if (opt.floor_at_zero && !clip.positions.empty()) {
    float lowest = std::numeric_limits<float>::infinity();
    for (std::size_t i = 1; i < clip.positions.size(); i += 3) lowest = std::min(lowest, clip.positions[i]);
    for (std::size_t i = 1; i < clip.positions.size(); i += 3) clip.positions[i] -= lowest;
  }
  return clip;
}

}  // namespace essgraph
