// Retargeting and skinning: exact answers on a tiny synthetic rig, error messages, the MakeHuman
// template, and real Bandai / CMU clips skinned onto it (read in place from ESSGRAPH_SHARED_DATA).
#include "essgraph/data/retarget.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

using ::testing::HasSubstr;
using Vec3 = Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

// ---- a synthetic rig: pelvis, spine, neck, two legs; one vertex per bone -------------------------

TemplateRig SyntheticRig() {
  TemplateRig rig;
  const auto add = [&rig](const std::string& name, int parent, Vec3 head, Vec3 tail) {
    rig.bones.push_back(TemplateBone{name, parent, head, tail});
  };
  add("pelvis", -1, {0, 1, 0}, {0, 1.1, 0});
  add("spine", 0, {0, 1.1, 0}, {0, 1.5, 0});
  add("neck", 1, {0, 1.5, 0}, {0, 1.7, 0});
  for (double side : {1.0, -1.0}) {
    const std::string s = side > 0 ? ".L" : ".R";
    const int thigh = static_cast<int>(rig.bones.size());
    add("thigh" + s, 0, {0.1 * side, 1, 0}, {0.1 * side, 0.5, 0});
    add("shin" + s, thigh, {0.1 * side, 0.5, 0}, {0.1 * side, 0.05, 0});
    add("foot" + s, thigh + 1, {0.1 * side, 0.05, 0}, {0.1 * side, 0, 0.15});
  }
  rig.landmarks = {"thigh.L", "thigh.R", "shin.L", "shin.R", "foot.L", "foot.R", "neck"};
  SkinnedMesh& m = rig.mesh;
  const auto nb = static_cast<Eigen::Index>(rig.bones.size());
  m.rest.resize(nb, 3);
  for (Eigen::Index b = 0; b < nb; ++b) {
    m.rest.row(b) = (0.5 * (rig.bones[b].head + rig.bones[b].tail) + Vec3(0, 0, 0.03)).transpose();
    m.bones.push_back(rig.bones[b].name);
    m.influence_bone.push_back({static_cast<std::uint16_t>(b), 0, 0, 0});
    m.influence_weight.push_back({1.0f, 0, 0, 0});
  }
  m.topology.num_vertices = static_cast<std::uint32_t>(nb);
  m.topology.triangles = {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}};
  return rig;
}

BoneMap SyntheticMap() {
  BoneMap m;
  m.name = "synthetic";
  m.template_to_bvh = {{"pelvis", "Hips"},  {"spine", "Spine"},  {"neck", "Neck"},
                       {"thigh.L", "LHip"}, {"shin.L", "LKnee"}, {"foot.L", "LAnkle"},
                       {"thigh.R", "RHip"}, {"shin.R", "RKnee"}, {"foot.R", "RAnkle"}};
  return m;
}

/// A BVH (metres) with the synthetic rig's geometry. bent_legs = false: the zero-channel pose stands
/// like the rig. bent_legs = true: the zero pose has the left leg along +X (its OFFSETs and end site
/// are the standing ones rotated by Rz(+90)), so LHip Zrotation -90 is needed to stand. `frames` are
/// the motion lines (30 values: Hips 6, then 3 per joint, all rotations Z X Y).
std::string SyntheticBvh(bool bent_legs, const std::vector<std::string>& frames) {
  std::ostringstream s;
  const char* rot = "CHANNELS 3 Zrotation Xrotation Yrotation";
  s << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 1 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
       "Yrotation\n"
    << " JOINT Spine\n {\n  OFFSET 0 0.1 0\n  " << rot << "\n"
    << "  JOINT Neck\n  {\n   OFFSET 0 0.4 0\n   " << rot << "\n   End Site\n   {\n    OFFSET 0 0.2 0\n   }\n  }\n }\n";
  for (const char* side : {"L", "R"}) {
    const double x = side[0] == 'L' ? 0.1 : -0.1;
    const bool bent = bent_legs && side[0] == 'L';
    s << " JOINT " << side << "Hip\n {\n  OFFSET " << x << " 0 0\n  " << rot << "\n"
      << "  JOINT " << side << "Knee\n  {\n   OFFSET " << (bent ? "0.5 0 0" : "0 -0.5 0") << "\n   " << rot << "\n"
      << "   JOINT " << side << "Ankle\n   {\n    OFFSET " << (bent ? "0.45 0 0" : "0 -0.45 0") << "\n    " << rot
      << "\n    End Site\n    {\n     OFFSET " << (bent ? "0.05 0 0.15" : "0 -0.05 0.15") << "\n    }\n   }\n  }\n }\n";
  }
  s << "}\nMOTION\nFrames: " << frames.size() << "\nFrame Time: 0.0333333333333333\n";
  for (const auto& f : frames) s << f << "\n";
  return s.str();
}

/// A motion line: root position, then (column, value) overrides on zeros.
std::string FrameLine(Vec3 root, std::vector<std::pair<int, double>> set = {}) {
  std::vector<double> v(30, 0.0);
  v[0] = root.x();
  v[1] = root.y();
  v[2] = root.z();
  for (auto [c, x] : set) v[c] = x;
  std::ostringstream s;
  for (double x : v) s << x << " ";
  return s.str();
}

// Columns: Hips 0-5 (Zrot 3, Xrot 4, Yrot 5), Spine 6-8, Neck 9-11, LHip 12-14, LKnee 15-17, ...
constexpr int kHipsYrot = 5, kLHipZrot = 12, kLKneeXrot = 16, kLKneeYrot = 17;

StatusOr<Clip> SkinSynthetic(const std::string& bvh_text, int reference_frame = 0) {
  auto bvh = ParseBvhText(bvh_text, "synthetic.bvh");
  if (!bvh.ok()) return bvh.status();
  RetargetOptions opt;
  opt.floor_at_zero = false;
  opt.reference_frame = reference_frame;
  return SkinBvhOntoTemplate(*bvh, SyntheticRig(), SyntheticMap(), opt);
}

void ExpectFrame(const Clip& clip, std::uint32_t f, const std::function<Vec3(int, Vec3)>& want) {
  const TemplateRig rig = SyntheticRig();
  for (Eigen::Index v = 0; v < rig.mesh.rest.rows(); ++v) {
    const Vec3 rest = rig.mesh.rest.row(v).transpose();
    const Vec3 got = clip.frame(f).row(v).transpose().cast<double>();
    EXPECT_LT((got - want(static_cast<int>(v), rest)).norm(), 1e-5)
        << "frame " << f << " vertex " << v << " (" << rig.bones[v].name << "): got " << got.transpose() << ", want "
        << want(static_cast<int>(v), rest).transpose();
  }
}

TEST(MakeHumanRetarget, SyntheticRigFollowsTheBvhExactly) {
  const Vec3 knee(0.1, 0.5, 0);
  const Eigen::Matrix3d rx = Eigen::AngleAxisd(kPi / 2, Vec3::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(kPi / 2, Vec3::UnitY()).toRotationMatrix();
  const auto lower_left_leg = [](int v) { return v == 4 || v == 5; };  // shin.L, foot.L
  // The same three poses from a BVH standing in its zero pose and from one whose zero pose has the left
  // leg sideways (the knee flexion is then about the knee's local Y).
  for (bool bent : {false, true}) {
    SCOPED_TRACE(bent ? "zero pose with the left leg along +X" : "zero pose standing");
    const double hip_z = bent ? -90 : 0;
    const std::vector<std::string> frames = {
        FrameLine({0, 1, 0}, {{kLHipZrot, hip_z}}),
        FrameLine({0, 1, 0}, {{kLHipZrot, hip_z}, {bent ? kLKneeYrot : kLKneeXrot, 90}}),
        FrameLine({1, 1, 2}, {{kLHipZrot, hip_z}, {kHipsYrot, 90}})};
    const auto clip = SkinSynthetic(SyntheticBvh(bent, frames));
    ASSERT_TRUE(clip.ok()) << clip.status().ToString();
    ASSERT_EQ(clip->num_frames, 3u);
    ASSERT_EQ(clip->num_vertices, 9u);
    ExpectFrame(*clip, 0, [](int, Vec3 x) { return x; });  // frame 0 is the reference: the rest pose
    ExpectFrame(*clip, 1, [&](int v, Vec3 x) -> Vec3 { return lower_left_leg(v) ? Vec3(knee + rx * (x - knee)) : x; });
    ExpectFrame(*clip, 2, [&](int, Vec3 x) -> Vec3 { return ry * (x - Vec3(0, 1, 0)) + Vec3(1, 1, 2); });
  }
}

TEST(MakeHumanRetarget, ZeroChannelReferenceWhenTheZeroPoseIsAnatomical) {
  const std::vector<std::string> frames = {FrameLine({0, 1, 0}, {{kLHipZrot, -90}}),
                                           FrameLine({0, 1, 0}, {{kLHipZrot, -90}, {kLKneeYrot, 90}})};
  const auto clip = SkinSynthetic(SyntheticBvh(true, frames), RetargetOptions::kZeroChannelRest);
  ASSERT_TRUE(clip.ok()) << clip.status().ToString();
  ExpectFrame(*clip, 0, [](int, Vec3 x) { return x; });
}

TEST(MakeHumanRetarget, BoneAnimationScalesTheTrajectoryByLegLength) {
  // A BVH twice the rig's size: the rig keeps its own size, the trajectory is halved.
  auto bvh = ParseBvhText(SyntheticBvh(false, {FrameLine({0, 1, 0}), FrameLine({1, 1, 0})}), "big");
  ASSERT_TRUE(bvh.ok());
  ScaleBvh(*bvh, 2.0);
  RetargetOptions opt;
  opt.floor_at_zero = false;
  const TemplateRig rig = SyntheticRig();
  const auto anim = RetargetBvhToTemplate(*bvh, rig, SyntheticMap(), opt);
  ASSERT_TRUE(anim.ok()) << anim.status().ToString();
  EXPECT_DOUBLE_EQ(anim->trajectory_scale, 0.5);
  EXPECT_EQ(anim->num_bones, rig.bones.size());
  const Vec3 pelvis0 = anim->frame(0)[0] * rig.bones[0].head;
  const Vec3 pelvis1 = anim->frame(1)[0] * rig.bones[0].head;
  EXPECT_LT((pelvis1 - pelvis0 - Vec3(1, 0, 0)).norm(), 1e-9);  // 2 m in the BVH, 1 m on the rig
  EXPECT_LT((pelvis0 - Vec3(0, 1, 0)).norm(), 1e-9);
}

TEST(MakeHumanRetarget, ErrorsNameTheProblem) {
  auto bvh = ParseBvhText(SyntheticBvh(false, {FrameLine({0, 1, 0})}), "synthetic.bvh");
  ASSERT_TRUE(bvh.ok());
  const TemplateRig rig = SyntheticRig();
  const RetargetOptions opt;
  const auto fails = [&](const BoneMap& map, const RetargetOptions& o, StatusCode code, const std::string& piece) {
    const auto r = SkinBvhOntoTemplate(*bvh, rig, map, o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), code) << r.status().ToString();
    EXPECT_THAT(r.status().message(), HasSubstr(piece));
  };
  BoneMap m = SyntheticMap();
  m.template_to_bvh["tail"] = "Hips";
  fails(m, opt, StatusCode::kInvalidArgument, "template has no bone 'tail'");
  m = SyntheticMap();
  m.template_to_bvh["neck"] = "Neck1";
  fails(m, opt, StatusCode::kInvalidArgument, "BVH has no joint 'Neck1'");
  m = SyntheticMap();
  m.template_to_bvh.erase("shin.R");
  fails(m, opt, StatusCode::kInvalidArgument, "must map the template bone 'shin.R'");
  m = SyntheticMap();
  m.keep_rest_angle.insert("toe");
  fails(m, opt, StatusCode::kInvalidArgument, "keep_rest_angle names 'toe'");
  RetargetOptions o = opt;
  o.reference_frame = 5;
  fails(SyntheticMap(), o, StatusCode::kInvalidArgument, "reference frame 5 is not in 0..0");
  o = opt;
  o.target_fps = 0;
  fails(SyntheticMap(), o, StatusCode::kInvalidArgument, "target fps must be positive");
  m = SyntheticMap();
  m.template_to_bvh["thigh.R"] = "LHip";  // both hips on one joint: no lateral axis
  fails(m, opt, StatusCode::kInvalidArgument, "degenerate body axes");
  BvhData empty = *bvh;
  empty.motion.num_frames = 0;
  empty.motion.local.clear();
  const auto r = SkinBvhOntoTemplate(empty, rig, SyntheticMap(), opt);
  EXPECT_THAT(r.status(), StatusIs(StatusCode::kFailedPrecondition));
  EXPECT_THAT(r.status().message(), HasSubstr("no frames"));
}

TEST(MakeHumanRetarget, BoneMapSelectionByJointNames) {
  Skeleton bandai, cmu, asf, other;
  for (const auto& m : BuiltinBoneMaps()) {
    Skeleton& s = m.name == "bandai" ? bandai : m.name == "cmu" ? cmu : asf;
    for (const auto& [bone, joint] : m.template_to_bvh)
      if (s.find(joint) < 0) s.joints.push_back(Joint{joint, -1, Vec3::Zero(), Vec3::Zero()});
  }
  ASSERT_EQ(BuiltinBoneMaps().size(), 3u);
  EXPECT_EQ(SelectBoneMap(bandai)->name, "bandai");
  EXPECT_EQ(SelectBoneMap(cmu)->name, "cmu");
  EXPECT_EQ(SelectBoneMap(asf)->name, "cmu-asf");
  other = bandai;
  other.joints.erase(other.joints.begin() + other.find("Toes_R"));
  const auto none = SelectBoneMap(other);
  ASSERT_FALSE(none.ok());
  EXPECT_THAT(none.status(), StatusIs(StatusCode::kFailedPrecondition));
  EXPECT_THAT(none.status().message(), HasSubstr("closest is 'bandai', missing joints: Toes_R"));
  EXPECT_EQ(BuiltinBoneMap("cmu")->name, "cmu");
  EXPECT_THAT(BuiltinBoneMap("mixamo").status(), StatusIs(StatusCode::kNotFound));
}

// ---- the MakeHuman template -------------------------------------------------------------------------

std::filesystem::path MakeHumanDir() { return testing::SharedData() / "template" / "makehuman"; }

/// Loaded once for the whole test binary (about 0.1 s).
const StatusOr<TemplateRig>& MakeHuman() {
  static const auto* rig = new StatusOr<TemplateRig>(LoadMakeHumanTemplate(MakeHumanDir()));
  return *rig;
}

#define REQUIRE_MAKEHUMAN()                                         \
  ESSGRAPH_REQUIRE_PATH(MakeHumanDir());                            \
  ASSERT_TRUE(MakeHuman().ok()) << MakeHuman().status().ToString(); \
  const TemplateRig& rig = *MakeHuman()

TEST(MakeHumanTemplate, LoadsInMetresWithFourNormalisedInfluences) {
  REQUIRE_MAKEHUMAN();
  EXPECT_EQ(rig.mesh.topology.num_vertices, 13380u);
  EXPECT_EQ(rig.mesh.topology.num_triangles(), 26756u);
  EXPECT_EQ(rig.mesh.rest.rows(), 13380);
  ASSERT_EQ(rig.bones.size(), 163u);
  EXPECT_EQ(rig.bones[0].name, "root");
  EXPECT_EQ(rig.bones[0].parent, -1);
  for (std::size_t b = 1; b < rig.bones.size(); ++b) EXPECT_LT(rig.bones[b].parent, static_cast<int>(b));
  EXPECT_EQ(rig.mesh.bones.size(), rig.bones.size());
  EXPECT_TRUE(ValidateSkinnedMesh(rig.mesh).ok()) << ValidateSkinnedMesh(rig.mesh).ToString();
  // 16.66 decimetres in the file.
  EXPECT_NEAR(rig.mesh.rest.col(1).maxCoeff() - rig.mesh.rest.col(1).minCoeff(), 1.666, 0.002);
  const int hip = rig.find("upperleg01.L");
  ASSERT_GE(hip, 0);
  EXPECT_NEAR(rig.bones[hip].head.x(), 0.110, 0.002);  // left is +X: the body faces +Z
  // The built-in maps only name bones the template has.
  for (const auto& m : BuiltinBoneMaps())
    for (const auto& [bone, joint] : m.template_to_bvh) EXPECT_GE(rig.find(bone), 0) << m.name << ": " << bone;
}

TEST(MakeHumanTemplate, MissingDirectoryIsNotFound) {
  const auto r = LoadMakeHumanTemplate("/nonexistent/makehuman");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(StatusCode::kNotFound));
  EXPECT_THAT(r.status().message(), HasSubstr("skeleton_rest.json"));
}

TEST(MakeHumanTemplate, ObjErrorsNameTheLine) {
  ESSGRAPH_REQUIRE_PATH(MakeHumanDir());
  const auto dir = testing::ScratchDir();
  std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n";
  const auto r = LoadTemplateRig(dir / "bad.obj", MakeHumanDir() / "skeleton_rest.json",
                                 MakeHumanDir() / "body_weights.json", 0.1);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(r.status().message(), HasSubstr("bad.obj: line 4: face index 4 out of range (3 vertices so far)"));
}

// ---- real clips skinned onto MakeHuman ------------------------------------------------------------

StatusOr<BvhData> LoadMetres(const std::filesystem::path& p) {
  auto r = ParseBvhFile(p);
  if (r.ok()) ScaleBvh(*r, GuessBvhUnitsToMetres(*r));
  return r;
}

/// Mean over frames of the mean |edge length / rest length - 1|: 0 for a rigid motion.
double MeanEdgeStrain(const Clip& clip, const TemplateRig& rig) {
  double sum = 0;
  for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
    const auto p = clip.frame(f);
    double s = 0;
    for (const auto& t : rig.mesh.topology.triangles)
      for (int k = 0; k < 3; ++k) {
        const double l0 = (rig.mesh.rest.row(t[k]) - rig.mesh.rest.row(t[(k + 1) % 3])).norm();
        const double l = (p.row(t[k]) - p.row(t[(k + 1) % 3])).norm();
        s += std::abs(l / l0 - 1);
      }
    sum += s / (3.0 * rig.mesh.topology.num_triangles());
  }
  return sum / clip.num_frames;
}

struct ClipStats {
  float lowest = 0, median_frame_min = 0, worst_frame_min = 0;  // per-frame lowest vertex y
  double tallest = 0;                                           // largest y extent of a frame
  double centroid_travel = 0;                                   // first -> last frame, metres
};

ClipStats Stats(const Clip& clip) {
  ClipStats s;
  std::vector<float> mins;
  for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
    const auto y = clip.frame(f).col(1);
    mins.push_back(y.minCoeff());
    s.tallest = std::max(s.tallest, double(y.maxCoeff() - y.minCoeff()));
  }
  std::vector<float> sorted = mins;
  std::sort(sorted.begin(), sorted.end());
  s.lowest = sorted.front();
  s.median_frame_min = sorted[sorted.size() / 2];
  s.worst_frame_min = sorted.back();
  s.centroid_travel = (FrameCentroid(clip.frame(clip.num_frames - 1)) - FrameCentroid(clip.frame(0))).norm();
  return s;
}

bool AllFinite(const Clip& clip) {
  return std::all_of(clip.positions.begin(), clip.positions.end(), [](float x) { return std::isfinite(x); });
}

TEST(MakeHumanSkin, BandaiWalkAndRun) {
  REQUIRE_MAKEHUMAN();
  const auto dir = testing::SharedData() / "mocap" / "bandai";
  struct Case {
    const char* file;
    float median_frame_min_below;  // measured 0.015 (walk), 0.031 (run: flight phases)
    float worst_frame_min_below;   // measured 0.026 (walk), 0.124 (run)
    double strain_below;           // measured 0.014 (walk), 0.023 (run)
  };
  for (const Case& c : {Case{"dataset-2_walk_normal_001.bvh", 0.03f, 0.05f, 0.025},
                        Case{"dataset-2_run_normal_001.bvh", 0.06f, 0.20f, 0.035}}) {
    SCOPED_TRACE(c.file);
    ESSGRAPH_REQUIRE_PATH(dir / c.file);
    const auto bvh = LoadMetres(dir / c.file);
    ASSERT_TRUE(bvh.ok()) << bvh.status().ToString();
    const auto map = SelectBoneMap(bvh->skeleton);
    ASSERT_TRUE(map.ok()) << map.status().ToString();
    EXPECT_EQ(map->name, "bandai");
    const auto t0 = std::chrono::steady_clock::now();
    const auto clip = SkinBvhOntoTemplate(*bvh, rig, *map, RetargetOptions{});
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(clip.ok()) << clip.status().ToString();
    std::cout << "[ timing ] " << c.file << ": skinned " << clip->num_frames << " frames x " << clip->num_vertices
              << " vertices in " << ms << " ms\n";
    EXPECT_EQ(clip->name, std::filesystem::path(c.file).stem().string());
    EXPECT_EQ(clip->num_vertices, 13380u);
    EXPECT_EQ(clip->num_frames, bvh->motion.num_frames);  // 30.00003 fps in the file: used as is
    EXPECT_DOUBLE_EQ(clip->fps, 30.0);
    EXPECT_EQ(clip->positions.size(), std::size_t(clip->num_frames) * 13380 * 3);
    ASSERT_TRUE(AllFinite(*clip));
    Dataset ds;
    ds.topology = rig.mesh.topology;
    ds.clips.push_back(*clip);
    EXPECT_TRUE(ValidateDataset(ds).ok()) << ValidateDataset(ds).ToString();

    const ClipStats s = Stats(*clip);
    EXPECT_NEAR(s.lowest, 0.0f, 1e-6f);
    EXPECT_LT(s.median_frame_min, c.median_frame_min_below);  // a foot on the floor most frames
    EXPECT_LT(s.worst_frame_min, c.worst_frame_min_below);
    EXPECT_GT(s.tallest, 1.6);  // measured 1.72 (walk: the aligned spine is straighter than
    EXPECT_LT(s.tallest, 1.9);  // MakeHuman's rest S-curve, 1.666 m), 1.66 (run)
    EXPECT_LT(MeanEdgeStrain(*clip, rig), c.strain_below);

    // The mesh travels with the hips (scaled by the leg-length ratio, 1.003 for Bandai).
    const auto hips = BvhJointTrajectory(*bvh, "Hips");
    ASSERT_TRUE(hips.ok());
    const double hips_travel = (hips->back() - hips->front()).norm();
    EXPECT_GT(hips_travel, 7.0);  // measured 10.1 m (walk), 8.2 m (run)
    EXPECT_NEAR(s.centroid_travel / hips_travel, 1.0, 0.05);
  }
}

TEST(MakeHumanSkin, FirstFrameReferenceBeatsBandaisZeroPose) {
  // Bandai's zero-channel pose has every bone along +-X with the thighs rolled 180 degrees; matching
  // it to the A-pose twists the legs. Measured mean edge strain: 0.065 (zero pose) vs 0.014 (frame 0).
  REQUIRE_MAKEHUMAN();
  const auto path = testing::SharedData() / "mocap" / "bandai" / "dataset-2_walk_normal_001.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  auto bvh = LoadMetres(path);
  ASSERT_TRUE(bvh.ok());
  bvh->motion.num_frames = 60;
  bvh->motion.local.resize(std::size_t(60) * bvh->motion.num_joints);
  const BoneMap map = *BuiltinBoneMap("bandai");
  RetargetOptions zero;
  zero.reference_frame = RetargetOptions::kZeroChannelRest;
  const auto a = SkinBvhOntoTemplate(*bvh, rig, map, RetargetOptions{});
  const auto b = SkinBvhOntoTemplate(*bvh, rig, map, zero);
  ASSERT_TRUE(a.ok() && b.ok());
  const double good = MeanEdgeStrain(*a, rig), bad = MeanEdgeStrain(*b, rig);
  EXPECT_LT(good, 0.025);
  EXPECT_GT(bad, 3 * good);
}

TEST(MakeHumanSkin, RotatingTheBvhRootRotatesTheMesh) {
  REQUIRE_MAKEHUMAN();
  const auto path = testing::SharedData() / "mocap" / "bandai" / "dataset-2_walk_normal_001.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  auto bvh = LoadMetres(path);
  ASSERT_TRUE(bvh.ok());
  bvh->motion.num_frames = 30;
  bvh->motion.local.resize(std::size_t(30) * bvh->motion.num_joints);
  BvhData turned = *bvh;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(kPi / 2, Vec3::UnitY()));
  for (std::uint32_t f = 0; f < turned.motion.num_frames; ++f) {
    LocalPose& root = turned.motion.at(f, 0);
    root.rotation = q * root.rotation;
    root.translation = q * root.translation;
  }
  for (int reference : {0, RetargetOptions::kZeroChannelRest}) {
    SCOPED_TRACE(reference);
    RetargetOptions opt;
    opt.reference_frame = reference;
    const auto a = SkinBvhOntoTemplate(*bvh, rig, *BuiltinBoneMap("bandai"), opt);
    const auto b = SkinBvhOntoTemplate(turned, rig, *BuiltinBoneMap("bandai"), opt);
    ASSERT_TRUE(a.ok() && b.ok());
    double worst = 0;
    for (std::uint32_t f = 0; f < a->num_frames; ++f) {
      const Eigen::MatrixXd want = (q.toRotationMatrix() * a->frame(f).cast<double>().transpose()).transpose();
      worst = std::max(worst, (want - b->frame(f).cast<double>()).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-4);  // metres (float storage)
  }
}

TEST(MakeHumanSkin, BandaiBodyFacesWhereItWalksAndArmsHang) {
  REQUIRE_MAKEHUMAN();
  const auto path = testing::SharedData() / "mocap" / "bandai" / "dataset-2_walk_normal_001.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  const auto bvh = LoadMetres(path);
  ASSERT_TRUE(bvh.ok());
  const auto anim = RetargetBvhToTemplate(*bvh, rig, *BuiltinBoneMap("bandai"), RetargetOptions{});
  ASSERT_TRUE(anim.ok()) << anim.status().ToString();
  // The walk goes along +Z; the template's forward (+Z at rest) must turn with the pelvis to match.
  const std::uint32_t mid = anim->num_frames / 2;
  const Vec3 forward = anim->frame(mid)[0].linear() * Vec3::UnitZ();
  EXPECT_GT(forward.z(), 0.9);
  // Frame 0 stands with the arms down: wrists near hip height, well below the shoulders.
  const auto posed = [&](std::uint32_t f, const char* bone) {
    const int b = rig.find(bone);
    return Vec3(anim->frame(f)[b] * rig.bones[b].head);
  };
  for (const char* side : {".L", ".R"}) {
    const std::string s(side);
    const double wrist = posed(0, ("wrist" + s).c_str()).y(), shoulder = posed(0, ("upperarm01" + s).c_str()).y();
    const double hip = posed(0, ("upperleg01" + s).c_str()).y();
    EXPECT_LT(wrist, shoulder - 0.35) << side;
    EXPECT_NEAR(wrist, hip, 0.15) << side;
  }
}

TEST(MakeHumanSkin, Cmu0101TPoseLiftsTheArms) {
  REQUIRE_MAKEHUMAN();
  const std::filesystem::path path = "/usr/share/assimp/models/BVH/01_01.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  auto bvh = LoadMetres(path);
  ASSERT_TRUE(bvh.ok());
  const auto map = SelectBoneMap(bvh->skeleton);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_EQ(map->name, "cmu");
  bvh->motion.num_frames = 1;
  bvh->motion.local.resize(bvh->motion.num_joints);
  const auto anim = RetargetBvhToTemplate(*bvh, rig, *map, RetargetOptions{});
  ASSERT_TRUE(anim.ok()) << anim.status().ToString();
  // Frame 0 of 01_01 is a T-pose: the A-pose arms come up to shoulder height, straight out.
  for (const char* side : {".L", ".R"}) {
    const std::string s(side);
    const int w = rig.find("wrist" + s), u = rig.find("upperarm01" + s);
    const Vec3 wrist = anim->frame(0)[w] * rig.bones[w].head, shoulder = anim->frame(0)[u] * rig.bones[u].head;
    EXPECT_NEAR(wrist.y(), shoulder.y(), 0.1) << side;
    EXPECT_GT((wrist - shoulder).norm(), 0.4) << side;  // arm length 0.45 m
  }
}

TEST(MakeHumanSkin, Cmu131ResampledTo30Fps) {
  REQUIRE_MAKEHUMAN();
  const auto path = testing::SharedData() / "mocap" / "cmu" / "131_01.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  const auto bvh = LoadMetres(path);
  ASSERT_TRUE(bvh.ok());
  const auto map = SelectBoneMap(bvh->skeleton);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_EQ(map->name, "cmu-asf");
  RetargetOptions opt;
  opt.clip_name = "cmu_131_01";
  const auto t0 = std::chrono::steady_clock::now();
  const auto clip = SkinBvhOntoTemplate(*bvh, rig, *map, opt);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(clip.ok()) << clip.status().ToString();
  std::cout << "[ timing ] 131_01.bvh: 994 frames at 120 fps resampled and skinned to " << clip->num_frames
            << " frames in " << ms << " ms\n";
  EXPECT_EQ(clip->name, "cmu_131_01");
  EXPECT_EQ(clip->num_frames, 249u);
  EXPECT_EQ(clip->num_vertices, 13380u);
  ASSERT_TRUE(AllFinite(*clip));
  const ClipStats s = Stats(*clip);
  EXPECT_NEAR(s.lowest, 0.0f, 1e-6f);
  EXPECT_LT(s.median_frame_min, 0.07f);  // measured 0.048: CMU's ankles sit higher than MakeHuman's
  EXPECT_GT(s.tallest, 1.6);             // measured 1.73 (and 1.0 in the squat)
  EXPECT_LT(s.tallest, 1.9);
  const auto hips = BvhJointTrajectory(*bvh, "Hips");
  ASSERT_TRUE(hips.ok());
  const double hips_travel = (hips->back() - hips->front()).norm();  // measured 2.6 m
  EXPECT_GT(hips_travel, 2.0);
  EXPECT_NEAR(s.centroid_travel / hips_travel, 1.0, 0.05);
}

}  // namespace
}  // namespace essgraph
