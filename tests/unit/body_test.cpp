#include "essgraph/data/body.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>

#include "status_matchers.h"

namespace essgraph {
namespace {

using Eigen::Vector3d;

int Add(Skeleton& s, const std::string& name, int parent, const Vector3d& offset,
        const Vector3d& end_site = Vector3d::Zero()) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.end_site = end_site;
  s.joints.push_back(j);
  return static_cast<int>(s.joints.size()) - 1;
}

/// Three joints in a bent chain, 0.7 m long, generic names.
Skeleton TinyChain() {
  Skeleton s;
  const int a = Add(s, "base", -1, Vector3d(0, 0, 0));
  const int b = Add(s, "middle", a, Vector3d(0, 0.3, 0));
  Add(s, "tip", b, Vector3d(0.15, 0.2, 0), Vector3d(0.1, 0.05, 0));
  return s;
}

/// Bandai-Namco-like 22 joints (joint_Root, Hips, ..., zero end sites), T-pose, metres, Y up, facing +Z.
Skeleton BandaiLikeTPose() {
  Skeleton s;
  const int root = Add(s, "joint_Root", -1, Vector3d(0, 0, 0));
  const int hips = Add(s, "Hips", root, Vector3d(0, 0.94, -0.03));
  const int spine = Add(s, "Spine", hips, Vector3d(0, 0.157, 0));
  const int chest = Add(s, "Chest", spine, Vector3d(0, 0.09, 0));
  const int neck = Add(s, "Neck", chest, Vector3d(0, 0.164, 0));
  Add(s, "Head", neck, Vector3d(0, 0.065, 0));
  for (const double side : {1.0, -1.0}) {
    const std::string sfx = side > 0 ? "_L" : "_R";
    const int sh = Add(s, "Shoulder" + sfx, chest, Vector3d(side * 0.05, 0.13, 0));
    const int ua = Add(s, "UpperArm" + sfx, sh, Vector3d(side * 0.1, 0, 0));
    const int la = Add(s, "LowerArm" + sfx, ua, Vector3d(side * 0.243, 0, 0));
    Add(s, "Hand" + sfx, la, Vector3d(side * 0.223, 0, 0));
  }
  for (const double side : {1.0, -1.0}) {
    const std::string sfx = side > 0 ? "_L" : "_R";
    const int ul = Add(s, "UpperLeg" + sfx, hips, Vector3d(side * 0.09, -0.065, 0));
    const int ll = Add(s, "LowerLeg" + sfx, ul, Vector3d(0, -0.39, 0));
    const int ft = Add(s, "Foot" + sfx, ll, Vector3d(0, -0.41, 0));
    Add(s, "Toes" + sfx, ft, Vector3d(0, -0.05, 0.11));
  }
  return s;
}

/// CMU (cgspeed) 31-joint naming with zero-length bones (LHipJoint, lowerback, LeftCollar, lhand, LThumb
/// start at their parent), arms in a T-pose, metres.
Skeleton CmuLikeTPose() {
  const double u = 0.07;  // metres per cgspeed unit, for a ~1.7 m subject
  Skeleton s;
  const int hips = Add(s, "Hips", -1, Vector3d(0, 16.5, 0) * u);
  for (const double side : {1.0, -1.0}) {
    const std::string lr = side > 0 ? "L" : "R", left = side > 0 ? "Left" : "Right";
    const int hj = Add(s, lr + "HipJoint", hips, Vector3d::Zero());
    const int hip = Add(s, left + "Hip", hj, Vector3d(side * 1.25, -1.64, 0.0) * u);
    const int knee = Add(s, left + "Knee", hip, Vector3d(0, -7.29, 0) * u);
    const int ankle = Add(s, left + "Ankle", knee, Vector3d(0, -6.92, 0) * u);
    Add(s, left + "Toe", ankle, Vector3d(0, -0.43, 2.2) * u, Vector3d(0, 0, 1.1) * u);
  }
  const int lowerback = Add(s, "lowerback", hips, Vector3d::Zero());
  const int chest = Add(s, "Chest", lowerback, Vector3d(0, 1.99, 0) * u);
  const int chest2 = Add(s, "Chest2", chest, Vector3d(0, 1.99, 0) * u);
  const int lowerneck = Add(s, "lowerneck", chest2, Vector3d::Zero());
  const int neck = Add(s, "Neck", lowerneck, Vector3d(0, 1.61, 0.1) * u);
  Add(s, "Head", neck, Vector3d(0, 1.6, 0) * u, Vector3d(0, 1.63, 0) * u);
  for (const double side : {1.0, -1.0}) {
    const std::string lr = side > 0 ? "L" : "R", left = side > 0 ? "Left" : "Right";
    const int collar = Add(s, left + "Collar", chest2, Vector3d::Zero());
    const int shoulder = Add(s, left + "Shoulder", collar, Vector3d(side * 3.05, 1.47, 0) * u);
    const int elbow = Add(s, left + "Elbow", shoulder, Vector3d(side * 4.25, 0, 0) * u);
    const int wrist = Add(s, left + "Wrist", elbow, Vector3d(side * 3.28, 0, 0) * u);
    const int hand = Add(s, std::string(side > 0 ? "l" : "r") + "hand", wrist, Vector3d::Zero());
    Add(s, lr + "Fingers", hand, Vector3d(side * 0.66, 0, 0) * u, Vector3d(side * 0.53, 0, 0) * u);
    Add(s, lr + "Thumb", hand, Vector3d::Zero(), Vector3d(side * 0.54, 0, 0.54) * u);
  }
  return s;
}

/// CMU's real rest pose (cgspeed 131_01 offsets): arms hanging with the hands against the thighs,
/// legs splayed. Its rest pose alone gives no genus-0 surface; the arms-out bind pose does.
Skeleton CmuRealRest() {
  const double u = 0.0564;
  Skeleton s;
  const int hips = Add(s, "Hips", -1, Vector3d(0, 16.5, 0) * u);
  for (const double side : {1.0, -1.0}) {
    const std::string lr = side > 0 ? "L" : "R", left = side > 0 ? "Left" : "Right";
    const int hj = Add(s, lr + "HipJoint", hips, Vector3d::Zero());
    const int hip = Add(s, left + "Hip", hj, Vector3d(side * 1.2, -1.64261, 0.71711) * u);
    const int knee = Add(s, left + "Knee", hip, Vector3d(side * 2.48, -6.81, 0) * u);
    const int ankle = Add(s, left + "Ankle", knee, Vector3d(side * 2.37, -6.53, 0) * u);
    Add(s, left + "Toe", ankle, Vector3d(side * 0.16, -0.44, 2.12) * u, Vector3d(0, 0, 1.09) * u);
  }
  const int lowerback = Add(s, "lowerback", hips, Vector3d::Zero());
  const int chest = Add(s, "Chest", lowerback, Vector3d(-0.02305, 1.98660, 0.00319) * u);
  const int chest2 = Add(s, "Chest2", chest, Vector3d(-0.00718, 1.99033, -0.00533) * u);
  const int lowerneck = Add(s, "lowerneck", chest2, Vector3d::Zero());
  const int neck = Add(s, "Neck", lowerneck, Vector3d(0.00095, 1.61015, 0.10698) * u);
  Add(s, "Head", neck, Vector3d(-0.0106, 1.59924, 0.01317) * u, Vector3d(-0.00458, 1.63304, -0.00592) * u);
  for (const double side : {1.0, -1.0}) {
    const std::string lr = side > 0 ? "L" : "R", left = side > 0 ? "Left" : "Right";
    const int collar = Add(s, left + "Collar", chest2, Vector3d::Zero());
    const int shoulder = Add(s, left + "Shoulder", collar, Vector3d(side * 2.95, 1.39, -0.1) * u);
    const int elbow = Add(s, left + "Elbow", shoulder, Vector3d(0, -4.36, 0) * u);
    const int wrist = Add(s, left + "Wrist", elbow, Vector3d(0, -3.36, 0) * u);
    const int hand = Add(s, std::string(side > 0 ? "l" : "r") + "hand", wrist, Vector3d::Zero());
    Add(s, lr + "Fingers", hand, Vector3d(0, -0.64, 0) * u, Vector3d(0, -0.51, 0) * u);
    Add(s, lr + "Thumb", hand, Vector3d::Zero(), Vector3d(0, -0.52, 0.52) * u);
  }
  return s;
}

std::vector<LocalPose> RestLocal(const Skeleton& s) {
  std::vector<LocalPose> p(s.size());
  for (std::uint32_t j = 0; j < s.size(); ++j) p[j].translation = s.joints[j].offset;
  return p;
}

SurfaceStats ExpectValidBody(const SkinnedMesh& body, const Skeleton& skel) {
  const StatusOr<SurfaceStats> st = ValidateClosedGenus0Surface(body.topology, body.rest, 0.02);
  EXPECT_TRUE(st.ok()) << st.status().ToString();
  if (!st.ok()) return {};
  EXPECT_EQ(st->components, 1);
  EXPECT_EQ(st->euler, 2);
  EXPECT_GT(st->volume, 0.0);
  EXPECT_GT(st->min_area, 0.02 * st->mean_area);
  EXPECT_EQ(body.bones.size(), skel.size());
  EXPECT_TRUE(ValidateSkinnedMesh(body).ok()) << ValidateSkinnedMesh(body).ToString();
  std::printf("  V %u  F %u  volume %.4f m^3  area %.3f m^2  min area / mean %.3f  min angle %.1f deg\n", st->vertices,
              st->triangles, st->volume, st->area, st->min_area / st->mean_area, st->min_angle_deg);
  return *st;
}

double Millis(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

TEST(Body, TinyChainIsClosedGenus0AndOutward) {
  const Skeleton s = TinyChain();
  BodyOptions opt;
  opt.target_triangles = 1500;
  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<SkinnedMesh> body = GenerateBody(s, opt);
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  std::printf("  tiny chain: %.1f ms\n", Millis(t0));
  const SurfaceStats st = ExpectValidBody(*body, s);
  EXPECT_GT(st.triangles, 1300u);
  EXPECT_LE(st.triangles, 1500u);
  EXPECT_GT(st.min_angle_deg, 10.0);
}

TEST(Body, TwoJointsAndASingleJoint) {
  Skeleton two;
  Add(two, "a", -1, Vector3d(0, 1, 0));
  Add(two, "b", 0, Vector3d(0.4, 0, 0));
  BodyOptions opt;
  opt.target_triangles = 800;
  StatusOr<SkinnedMesh> body = GenerateBody(two, opt);
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  ExpectValidBody(*body, two);
  // A lone joint with an explicit radius is a sphere: volume close to 4/3 pi r^3.
  Skeleton one;
  Add(one, "blob", -1, Vector3d(0, 0, 0));
  opt.joint_radius = {0.1};
  body = GenerateBody(one, opt);
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  const SurfaceStats st = ExpectValidBody(*body, one);
  EXPECT_NEAR(st.volume, 4.0 / 3.0 * std::numbers::pi * 1e-3, 0.1e-3);
}

TEST(Body, BandaiLikeHumanoidHasTargetTriangleCount) {
  const Skeleton s = BandaiLikeTPose();
  ASSERT_EQ(s.size(), 22u);
  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<SkinnedMesh> body = GenerateBody(s, {});
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  std::printf("  bandai-like, 8000 wanted: %.1f ms\n", Millis(t0));
  const SurfaceStats st = ExpectValidBody(*body, s);
  EXPECT_GT(st.triangles, 7200u);
  EXPECT_LE(st.triangles, 8000u);
  // The carrier root (joint_Root on the floor) adds no pillar between the legs: nothing between
  // the knees on the midline.
  for (Eigen::Index v = 0; v < body->rest.rows(); ++v)
    if (std::abs(body->rest(v, 0)) < 0.02) {
      EXPECT_GT(body->rest(v, 1), 0.75) << "vertex " << v;
    }
}

TEST(Body, CmuLikeHumanoidWithZeroLengthBones) {
  const Skeleton s = CmuLikeTPose();
  ASSERT_EQ(s.size(), 31u);
  StatusOr<SkinnedMesh> body = GenerateBody(s, {});
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  ExpectValidBody(*body, s);
}

TEST(Body, RestPoseWithArmsAgainstTheBodyUsesAnArmsOutBindPose) {
  const Skeleton s = CmuRealRest();
  BodyOptions no_fallback;
  no_fallback.auto_arms_out = false;
  no_fallback.max_attempts = 1;
  const StatusOr<SkinnedMesh> bad = GenerateBody(s, no_fallback);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status(), StatusIs(StatusCode::kFailedPrecondition));
  EXPECT_NE(bad.status().message().find("Euler characteristic"), std::string::npos) << bad.status().message();

  BodyOptions fallback;
  fallback.max_attempts = 1;  // straight to the arms-out bind pose
  StatusOr<SkinnedMesh> body = GenerateBody(s, fallback);
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  ExpectValidBody(*body, s);
  // The rest mesh is in the rest pose: the hands hang at thigh height, beside the body.
  const int hand = s.find("lhand");
  const Vector3d wrist = RestPoseGlobals(s)[hand].translation();
  int near_wrist = 0;
  for (Eigen::Index v = 0; v < body->rest.rows(); ++v)
    if ((body->rest.row(v).transpose() - wrist).norm() < 0.08) ++near_wrist;
  EXPECT_GT(near_wrist, 10);
}

TEST(Body, RestPoseAgnosticLyingAlongX) {
  // The Bandai-like skeleton rotated to lie along +X, with its root offset rotated too.
  Skeleton s = BandaiLikeTPose();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(-std::numbers::pi / 2, Vector3d::UnitZ()).toRotationMatrix();
  for (Joint& j : s.joints) {
    j.offset = r * j.offset;
    j.end_site = r * j.end_site;
  }
  StatusOr<SkinnedMesh> body = GenerateBody(s, {});
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  ExpectValidBody(*body, s);
  const Vector3d lo = body->rest.colwise().minCoeff(), hi = body->rest.colwise().maxCoeff();
  EXPECT_GT(hi.x() - lo.x(), 1.4);  // the body now extends along X
  EXPECT_LT(hi.y() - lo.y(), 1.6);
}

TEST(Body, WeightsSumToOneWithAtMostFourBones) {
  const Skeleton s = CmuLikeTPose();
  StatusOr<SkinnedMesh> body = GenerateBody(s, {});
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  double worst = 0;
  int multi = 0;
  for (std::size_t v = 0; v < body->influence_weight.size(); ++v) {
    double sum = 0;
    int used = 0;
    for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k) {
      const float w = body->influence_weight[v][k];
      EXPECT_GE(w, 0.0f);
      if (w > 0) {
        ++used;
        EXPECT_LT(body->influence_bone[v][k], s.size());
      }
      sum += w;
    }
    worst = std::max(worst, std::abs(sum - 1.0));
    if (used > 1) ++multi;
  }
  EXPECT_LT(worst, 1e-5);
  // Blending happens around joints, not everywhere and not nowhere.
  EXPECT_GT(multi, int(body->influence_weight.size() / 10));
  EXPECT_LT(multi, int(body->influence_weight.size()));
}

TEST(Body, RestPoseSkinsToRest) {
  const Skeleton s = BandaiLikeTPose();
  StatusOr<SkinnedMesh> body = GenerateBody(s, {});
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  const std::vector<LocalPose> rest = RestLocal(s);
  const std::vector<Eigen::Isometry3d> m = SkinningTransforms(s, rest);
  for (const auto& t : m) EXPECT_TRUE(t.isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  FramePositions out(body->rest.rows(), 3);
  LinearBlendSkin(*body, m, MutableFrameView(out.data(), out.rows(), 3));
  EXPECT_LT((out.cast<double>() - body->rest).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(Body, RotatingTheElbowMovesTheForearmOnly) {
  const Skeleton s = BandaiLikeTPose();
  StatusOr<SkinnedMesh> body = GenerateBody(s, {});
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  const int elbow = s.find("LowerArm_L"), hand = s.find("Hand_L");
  std::vector<LocalPose> pose = RestLocal(s);
  pose[elbow].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Vector3d::UnitY()));
  const std::vector<Eigen::Isometry3d> m = SkinningTransforms(s, pose);
  FramePositions out(body->rest.rows(), 3);
  LinearBlendSkin(*body, m, MutableFrameView(out.data(), out.rows(), 3));
  int rigid = 0, still = 0;
  for (Eigen::Index v = 0; v < body->rest.rows(); ++v) {
    double w_arm = 0;
    for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k)
      if (body->influence_bone[v][k] == elbow || body->influence_bone[v][k] == hand)
        w_arm += body->influence_weight[v][k];
    const Vector3d x = body->rest.row(v).transpose(), y = out.row(v).cast<double>().transpose();
    if (w_arm > 0.999) {
      EXPECT_LT((y - m[elbow] * x).norm(), 1e-4);
      EXPECT_GT((y - x).norm(), 0.02);  // a quarter turn about the elbow moves every forearm vertex
      ++rigid;
    } else if (w_arm == 0) {
      EXPECT_LT((y - x).norm(), 1e-5);
      ++still;
    }
  }
  EXPECT_GT(rigid, 80);    // forearm and hand
  EXPECT_GT(still, 3000);  // everything away from the left arm
}

TEST(Body, Deterministic) {
  const Skeleton s = CmuLikeTPose();
  BodyOptions opt;
  opt.target_triangles = 3000;
  StatusOr<SkinnedMesh> a = GenerateBody(s, opt), b = GenerateBody(s, opt);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->topology, b->topology);
  ASSERT_EQ(a->rest.size(), b->rest.size());
  EXPECT_EQ(std::memcmp(a->rest.data(), b->rest.data(), sizeof(double) * a->rest.size()), 0);
  EXPECT_EQ(a->influence_bone, b->influence_bone);
  EXPECT_EQ(a->influence_weight, b->influence_weight);
}

TEST(Body, RejectsBadInput) {
  EXPECT_THAT(GenerateBody(Skeleton{}, {}).status(), StatusIs(StatusCode::kInvalidArgument));
  Skeleton unordered = TinyChain();
  unordered.joints[1].parent = 2;
  EXPECT_THAT(GenerateBody(unordered, {}).status(), StatusIs(StatusCode::kInvalidArgument));
  BodyOptions few;
  few.target_triangles = 10;
  EXPECT_THAT(GenerateBody(TinyChain(), few).status(), StatusIs(StatusCode::kInvalidArgument));
  BodyOptions radii;
  radii.joint_radius = {0.1};  // one entry for three joints
  EXPECT_THAT(GenerateBody(TinyChain(), radii).status(), StatusIs(StatusCode::kInvalidArgument));
  Skeleton flat;
  Add(flat, "p", -1, Vector3d::Zero());
  Add(flat, "q", 0, Vector3d::Zero());
  EXPECT_EQ(GenerateBody(flat, {}).status().code(), StatusCode::kInvalidArgument);  // no extent, no radii
}

/// An octahedron, and variants broken in one way each.
Topology Octahedron(RestPositions& p) {
  p.resize(6, 3);
  p << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  Topology t;
  t.num_vertices = 6;
  t.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return t;
}

TEST(Body, SurfaceChecksCatchEachDefect) {
  RestPositions p;
  const Topology oct = Octahedron(p);
  StatusOr<SurfaceStats> ok = ValidateClosedGenus0Surface(oct, p, 0.5);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->euler, 2);
  EXPECT_EQ(ok->edges, 12u);
  EXPECT_NEAR(ok->volume, 4.0 / 3.0, 1e-12);

  Topology open = oct;
  open.triangles.pop_back();
  EXPECT_NE(CheckClosedSurface(open, p).status().message().find("boundary"), std::string::npos);

  Topology flipped = oct;
  std::swap(flipped.triangles[0][0], flipped.triangles[0][1]);
  EXPECT_NE(CheckClosedSurface(flipped, p).status().message().find("inconsistently oriented"), std::string::npos);

  Topology inside_out = oct;
  for (Triangle& t : inside_out.triangles) std::swap(t[0], t[1]);
  EXPECT_NE(ValidateClosedGenus0Surface(inside_out, p, 0.5).status().message().find("outwards"), std::string::npos);

  // Two octahedra: two components.
  RestPositions p2(12, 3);
  p2 << p, (p.array() + 5.0).matrix();
  Topology two = oct;
  two.num_vertices = 12;
  for (Triangle t : oct.triangles) two.triangles.push_back({t[0] + 6, t[1] + 6, t[2] + 6});
  EXPECT_NE(ValidateClosedGenus0Surface(two, p2, 0.5).status().message().find("2 connected components"),
            std::string::npos);

  // A torus (4 x 4 grid of quads): Euler characteristic 0.
  const int n = 4;
  RestPositions pt(n * n, 3);
  Topology torus;
  torus.num_vertices = n * n;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double a = 2 * std::numbers::pi * i / n, b = 2 * std::numbers::pi * j / n;
      pt.row(i * n + j) << (2 + std::cos(b)) * std::cos(a), (2 + std::cos(b)) * std::sin(a), std::sin(b);
      const std::uint32_t v00 = i * n + j, v10 = ((i + 1) % n) * n + j, v01 = i * n + (j + 1) % n,
                          v11 = ((i + 1) % n) * n + (j + 1) % n;
      torus.triangles.push_back({v00, v10, v11});
      torus.triangles.push_back({v00, v11, v01});
    }
  const StatusOr<SurfaceStats> ts = CheckClosedSurface(torus, pt);
  ASSERT_TRUE(ts.ok()) << ts.status().ToString();
  EXPECT_EQ(ts->euler, 0);
  EXPECT_NE(ValidateClosedGenus0Surface(torus, pt, 0.01).status().message().find("genus 1"), std::string::npos);

  // Minimum area: all octahedron faces equal the mean, so a ratio above 1 must fail.
  EXPECT_NE(ValidateClosedGenus0Surface(oct, p, 1.01).status().message().find("smallest triangle"), std::string::npos);
}

}  // namespace
}  // namespace essgraph
