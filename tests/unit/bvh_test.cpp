// BVH parsing: FK answers on tiny files built in code, every error message, units, trajectories, and
// the real Bandai / CMU files (read in place from ESSGRAPH_SHARED_DATA).
#include "essgraph/data/bvh.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

/// A root with 6 channels (position + `order` rotations) and one child B at (1, 0, 0) with an end site.
std::string Chain(const std::string& order, const std::string& frames) {
  return "HIERARCHY\n"
         "ROOT A\n"
         "{\n"
         "  OFFSET 0 0 0\n"
         "  CHANNELS 6 Xposition Yposition Zposition " +
         order +
         "\n"
         "  JOINT B\n"
         "  {\n"
         "    OFFSET 1 0 0\n"
         "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
         "    End Site\n"
         "    {\n"
         "      OFFSET 0 2 0\n"
         "    }\n"
         "  }\n"
         "}\n"
         "MOTION\n" +
         frames;
}

std::vector<Eigen::Isometry3d> Globals(const BvhData& b, std::uint32_t f) {
  return ForwardKinematics(
      b.skeleton, std::span<const LocalPose>(b.motion.local.data() + f * b.motion.num_joints, b.motion.num_joints));
}

void ExpectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-9) {
  EXPECT_LT((a - b).norm(), tol) << "got (" << a.transpose() << "), want (" << b.transpose() << ")";
}

TEST(BvhParse, TwoJointChainFk) {
  // Frame 0: root at (1, 2, 3), rotated 90 degrees about Z: the child offset (1, 0, 0) becomes (0, 1, 0).
  // Frame 1: root still, child rotated 90 degrees about Z: its end site (0, 2, 0) becomes (-2, 0, 0).
  const auto r = ParseBvhText(Chain("Zrotation Xrotation Yrotation",
                                    "Frames: 2\nFrame Time: 0.04\n"
                                    "1 2 3 90 0 0 0 0 0\n"
                                    "0 0 0 0 0 0 90 0 0\n"),
                              "chain.bvh");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const BvhData& b = *r;
  ASSERT_EQ(b.skeleton.size(), 2u);
  EXPECT_EQ(b.skeleton.joints[0].name, "A");
  EXPECT_EQ(b.skeleton.joints[1].parent, 0);
  EXPECT_EQ(b.num_channels, 9u);
  EXPECT_EQ(b.channels[1].first_column, 6u);
  EXPECT_EQ(b.motion.num_frames, 2u);
  EXPECT_DOUBLE_EQ(b.frame_time, 0.04);
  EXPECT_DOUBLE_EQ(b.motion.fps, 25.0);
  EXPECT_EQ(b.source, "chain.bvh");

  auto g = Globals(b, 0);
  ExpectNear(g[0].translation(), {1, 2, 3});
  ExpectNear(g[1].translation(), {1, 3, 3});
  ExpectNear(g[1] * b.skeleton.joints[1].end_site, {-1, 3, 3});
  g = Globals(b, 1);
  ExpectNear(g[1].translation(), {1, 0, 0});
  ExpectNear(g[1] * b.skeleton.joints[1].end_site, {-1, 0, 0});
}

TEST(BvhParse, RotationOrderIsTheListedOrderIntrinsic) {
  // Same numbers, different channel order. ZXY with Z=90, X=90, Y=0: R = Rz Rx, and the child (1,0,0)
  // -> Rx -> (1,0,0) -> Rz -> (0,1,0). XYZ with X=90, Y=0, Z=90: R = Rx Rz: (1,0,0) -> Rz -> (0,1,0)
  // -> Rx -> (0,0,1).
  const auto zxy =
      ParseBvhText(Chain("Zrotation Xrotation Yrotation", "Frames: 1\nFrame Time: 0.1\n0 0 0 90 90 0 0 0 0\n"), "zxy");
  const auto xyz =
      ParseBvhText(Chain("Xrotation Yrotation Zrotation", "Frames: 1\nFrame Time: 0.1\n0 0 0 90 0 90 0 0 0\n"), "xyz");
  ASSERT_TRUE(zxy.ok()) << zxy.status().ToString();
  ASSERT_TRUE(xyz.ok()) << xyz.status().ToString();
  ExpectNear(Globals(*zxy, 0)[1].translation(), {0, 1, 0});
  ExpectNear(Globals(*xyz, 0)[1].translation(), {0, 0, 1});

  // General angles against an independent composition.
  const auto any = ParseBvhText(
      Chain("Yrotation Zrotation Xrotation", "Frames: 1\nFrame Time: 0.1\n0 0 0 30 -45 60 0 0 0\n"), "yzx");
  ASSERT_TRUE(any.ok());
  const double d = kPi / 180;
  const Eigen::Matrix3d want =
      (Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-45 * d, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(60 * d, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  EXPECT_LT((any->motion.at(0, 0).rotation.toRotationMatrix() - want).norm(), 1e-12);
}

TEST(BvhParse, ThreeChannelJointsUseTheirOffsetAndEndSitesOnlyOnLeaves) {
  const std::string text =
      "HIERARCHY\nROOT R\n{\n OFFSET 1 2 3\n CHANNELS 3 Yrotation Xrotation Zrotation\n"
      " JOINT C\n {\n  OFFSET 0 0 4\n  CHANNELS 3 Xrotation Yrotation Zrotation\n"
      "  End Site\n  {\n   OFFSET 0 0 1\n  }\n }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.5\n90 0 0 0 0 0\n";
  const auto r = ParseBvhText(text, "three.bvh");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->channels[0].has_position());
  EXPECT_TRUE(r->channels[0].has_rotation());
  ExpectNear(r->motion.at(0, 0).translation, {1, 2, 3});  // no position channels: the offset
  EXPECT_EQ(r->skeleton.joints[0].end_site, Eigen::Vector3d::Zero());
  ExpectNear(r->skeleton.joints[1].end_site, {0, 0, 1});
  const auto g = Globals(*r, 0);
  ExpectNear(g[0].translation(), {1, 2, 3});
  ExpectNear(g[1].translation(), {5, 2, 3});  // Ry(90) (0,0,4) = (4,0,0)
  ExpectNear(g[1] * r->skeleton.joints[1].end_site, {6, 2, 3});
}

TEST(BvhParse, PositionChannelsReplaceTheOffsetAxisByAxis) {
  const std::string text =
      "HIERARCHY\nROOT R\n{\n OFFSET 5 6 7\n CHANNELS 4 Zrotation Yposition Xrotation Yrotation\n"
      " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n0 -2 0 0\n";
  const auto r = ParseBvhText(text, "partial.bvh");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectNear(r->motion.at(0, 0).translation, {5, -2, 7});
}

TEST(BvhParse, AcceptsBlankLinesCrlfAndGluedBraces) {
  const std::string text =
      "HIERARCHY\r\nROOT R{\r\n OFFSET 0 0 0\r\n CHANNELS 3 Xposition Yposition Zposition\r\n"
      " End Site{ OFFSET 0 1 0 }\r\n}\r\nMOTION\r\nFrames:\t2\r\nFrame Time:\t.5\r\n1 2 3\r\n\r\n4 5 6\r\n\r\n";
  const auto r = ParseBvhText(text, "crlf.bvh");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->motion.num_frames, 2u);
  ExpectNear(r->motion.at(1, 0).translation, {4, 5, 6});
}

// ---- errors -----------------------------------------------------------------------------------------

struct ErrorCase {
  std::string text;
  StatusCode code;
  std::vector<std::string> pieces;  ///< substrings the message must contain
};

void ExpectError(const ErrorCase& c) {
  const auto r = ParseBvhText(c.text, "bad.bvh");
  ASSERT_FALSE(r.ok()) << "parsed: " << c.text;
  EXPECT_EQ(r.status().code(), c.code) << r.status().ToString();
  EXPECT_THAT(r.status().message(), HasSubstr("bad.bvh"));
  for (const auto& p : c.pieces) EXPECT_THAT(r.status().message(), HasSubstr(p));
}

const std::string kHead = Chain("Zrotation Xrotation Yrotation", "");  // 9 channels, ends after MOTION\n

TEST(BvhErrors, FewerValuesThanChannels) {
  ExpectError({kHead + "Frames: 3\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0\n",
               StatusCode::kInvalidArgument,
               {"line 20: frame 1 has 8 values, expected 9"}});
}

TEST(BvhErrors, MoreValuesThanChannels) {
  ExpectError({kHead + "Frames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0\n",
               StatusCode::kInvalidArgument,
               {"line 19: frame 0 has 10 values, expected 9"}});
}

TEST(BvhErrors, MoreFrameLinesThanDeclared) {
  ExpectError({kHead + "Frames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0\n",
               StatusCode::kInvalidArgument,
               {"line 20", "more frame lines than declared ('Frames: 1')"}});
}

TEST(BvhErrors, FewerFrameLinesThanDeclaredIsTruncation) {
  ExpectError({kHead + "Frames: 3\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n",
               StatusCode::kDataLoss,
               {"after 1 of 3 frames", "truncated"}});
}

TEST(BvhErrors, BadFrameTime) {
  for (const char* t : {"0", "-0.033", "nan", "inf"})
    ExpectError({kHead + "Frames: 1\nFrame Time: " + t + "\n0 0 0 0 0 0 0 0 0\n",
                 StatusCode::kInvalidArgument,
                 {"line 18", "frame time must be positive and finite, got " + std::string(t)}});
  ExpectError({kHead + "Frames: 1\nFrame Time: fast\n", StatusCode::kInvalidArgument, {"frame time must be a number"}});
}

TEST(BvhErrors, BadFrameCount) {
  ExpectError({kHead + "Frames: -3\nFrame Time: 0.1\n",
               StatusCode::kInvalidArgument,
               {"line 17", "frame count must be a non-negative integer, got '-3'"}});
}

TEST(BvhErrors, NonFiniteValueNamesTheChannel) {
  ExpectError({kHead + "Frames: 2\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n0 0 0 0 nan 0 0 0 0\n",
               StatusCode::kInvalidArgument,
               {"line 20: frame 1: value nan (Xrotation of joint 'A') is not finite"}});
  ExpectError({kHead + "Frames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 -inf\n",
               StatusCode::kInvalidArgument,
               {"value -inf (Yrotation of joint 'B') is not finite"}});
  ExpectError({kHead + "Frames: 1\nFrame Time: 0.1\n0 0 0 0 0 zero 0 0 0\n",
               StatusCode::kInvalidArgument,
               {"frame 0: 'zero' is not a number"}});
}

TEST(BvhErrors, EmptyHierarchy) {
  ExpectError(
      {"HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0.1\n", StatusCode::kInvalidArgument, {"line 2: empty hierarchy"}});
  ExpectError({"", StatusCode::kDataLoss, {"empty file"}});
}

TEST(BvhErrors, DuplicateJointName) {
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 0\n JOINT A\n {\n  OFFSET 0 1 0\n }\n}\n",
               StatusCode::kInvalidArgument,
               {"line 6: duplicate joint name 'A' (first defined at line 2)"}});
}

TEST(BvhErrors, UnknownChannel) {
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Wrotation Zrotation\n}\n",
               StatusCode::kInvalidArgument,
               {"line 5: unknown channel 'Wrotation' of joint 'A'"}});
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 2 Xrotation Xrotation\n}\n",
               StatusCode::kInvalidArgument,
               {"channel 'Xrotation' listed twice"}});
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 7 Xrotation\n}\n",
               StatusCode::kInvalidArgument,
               {"count 0..6, got '7'"}});
}

TEST(BvhErrors, UnexpectedToken) {
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n ROTATE 1\n}\n",
               StatusCode::kInvalidArgument,
               {"line 5: unexpected token 'ROTATE' in joint 'A'"}});
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 zero 0\n}\n",
               StatusCode::kInvalidArgument,
               {"line 4: unexpected token 'zero', expected a number in OFFSET of joint 'A'"}});
  ExpectError({"HIERARCHIE\n", StatusCode::kInvalidArgument, {"line 1: unexpected token 'HIERARCHIE'"}});
  ExpectError(
      {kHead + "Frame: 1\n", StatusCode::kInvalidArgument, {"line 17: unexpected token 'Frame:', expected 'Frames:'"}});
}

TEST(BvhErrors, TruncatedHierarchy) {
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n JOINT B\n {\n  OFFSET 0 1 0\n",
               StatusCode::kDataLoss,
               {"inside joint 'B' (missing '}')", "truncated"}});
  ExpectError({"HIERARCHY\nROOT A\n{\n OFFSET 0 0", StatusCode::kDataLoss, {"inside OFFSET of joint 'A'"}});
  ExpectError({kHead, StatusCode::kDataLoss, {"after MOTION"}});
}

TEST(BvhErrors, MissingFileIsNotFound) {
  const auto r = ParseBvhFile("/nonexistent/dir/walk.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(StatusCode::kNotFound));
  EXPECT_THAT(r.status().message(), HasSubstr("/nonexistent/dir/walk.bvh"));
}

TEST(BvhParse, FileRoundTripUsesThePathAsSource) {
  const auto dir = testing::ScratchDir();
  const auto path = dir / "chain.bvh";
  std::ofstream(path) << Chain("Zrotation Xrotation Yrotation", "Frames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0\n");
  const auto r = ParseBvhFile(path);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr(path.string() + ": line 19: frame 0 has 10 values, expected 9"));
}

// ---- units, resampling, trajectories --------------------------------------------------------------

/// A standing stick figure `height` units tall: feet at y = 0, head end site at y = height.
BvhData StickFigure(double height) {
  std::ostringstream s;
  const double hip = 0.5 * height;
  s << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 " << hip
    << " 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    << " JOINT Neck\n {\n  OFFSET 0 " << 0.4 * height << " 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    << "  End Site\n  {\n   OFFSET 0 " << 0.1 * height << " 0\n  }\n }\n"
    << " JOINT Leg\n {\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    << "  End Site\n  {\n   OFFSET 0 " << -hip << " 0\n  }\n }\n}\n"
    << "MOTION\nFrames: 3\nFrame Time: 0.1\n";
  for (int f = 0; f < 3; ++f) s << f * 0.1 * height << " " << hip << " 0 0 0 0 0 0 0 0 0 0\n";
  return *ParseBvhText(s.str(), "stick");
}

TEST(BvhUnits, GuessPicksTheUnitThatMakesAHuman) {
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(StickFigure(1.75)), 1.0);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(StickFigure(17.0)), 0.1);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(StickFigure(165.0)), 0.01);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(StickFigure(1800.0)), 0.001);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(StickFigure(68.0)), 0.0254);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(StickFigure(30.0)), kCmuUnitsToMetres);
}

TEST(BvhUnits, ScaleScalesOffsetsEndSitesAndTranslations) {
  BvhData b = StickFigure(170.0);
  ScaleBvh(b, 0.01);
  EXPECT_DOUBLE_EQ(b.units_to_metres, 0.01);
  EXPECT_NEAR(b.skeleton.joints[1].offset.y(), 0.68, 1e-12);
  EXPECT_NEAR(b.skeleton.joints[2].end_site.y(), -0.85, 1e-12);
  EXPECT_NEAR(b.motion.at(2, 0).translation.x(), 0.34, 1e-12);
  EXPECT_NEAR(b.motion.at(2, 1).translation.y(), 0.68, 1e-12);  // joints without position channels too
}

TEST(BvhMotion, ResampleFrom120To30Fps) {
  std::ostringstream s;
  s << "HIERARCHY\nROOT R\n{\n OFFSET 0 0 0\n CHANNELS 4 Xposition Yposition Zposition Yrotation\n"
    << " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 121\nFrame Time: 0.00833333333333333\n";
  for (int f = 0; f < 121; ++f) s << f << " 0 0 " << 0.5 * f << "\n";  // x = frame index at 120 fps
  auto r = ParseBvhText(s.str(), "r120");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->motion.fps, 120.0, 1e-3);
  ASSERT_TRUE(ResampleBvh(*r, 30.0).ok());
  EXPECT_EQ(r->motion.num_frames, 31u);  // 1 s at 30 fps, both ends included
  EXPECT_DOUBLE_EQ(r->motion.fps, 30.0);
  EXPECT_DOUBLE_EQ(r->frame_time, 1.0 / 30.0);
  EXPECT_NEAR(r->motion.at(10, 0).translation.x(), 40.0, 1e-3);  // frame 10 at 30 fps = frame 40 at 120
  const double angle = Eigen::AngleAxisd(r->motion.at(10, 0).rotation).angle() * 180 / kPi;
  EXPECT_NEAR(angle, 20.0, 1e-3);
  EXPECT_FALSE(ResampleBvh(*r, 0.0).ok());
}

TEST(BvhMotion, RootMotionJointIsTheFirstMovingJointWithPositionChannels) {
  // joint_Root has position channels but stays still, Hips moves: the trajectory follows Hips.
  const std::string text =
      "HIERARCHY\nROOT joint_Root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
      "Yrotation\n"
      " JOINT Hips\n {\n  OFFSET 0 1 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "  End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\n"
      "MOTION\nFrames: 3\nFrame Time: 0.5\n"
      "0 0 0 0 0 0 0 1 0 0 0 0\n0 0 0 0 0 0 3 1 4 0 0 0\n0 0 0 0 0 0 6 1 8 0 0 0\n";
  const auto r = ParseBvhText(text, "bandai-like");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(FindBvhRootMotionJoint(*r), 1);
  const auto t = BvhJointTrajectory(*r);
  ASSERT_TRUE(t.ok());
  ASSERT_EQ(t->size(), 3u);
  ExpectNear((*t)[2], {6, 1, 8});
  EXPECT_DOUBLE_EQ(PathLength(*t), 10.0);
  const auto root = BvhJointTrajectory(*r, "joint_Root");
  ASSERT_TRUE(root.ok());
  EXPECT_DOUBLE_EQ(PathLength(*root), 0.0);
  const auto missing = BvhJointTrajectory(*r, "Pelvis");
  EXPECT_THAT(missing.status(), StatusIs(StatusCode::kNotFound));
  EXPECT_THAT(missing.status().message(), HasSubstr("no joint named 'Pelvis'"));
}

TEST(BvhMotion, PathLengthHorizontalIgnoresY) {
  const std::vector<Eigen::Vector3d> p = {{0, 0, 0}, {3, 5, 4}, {3, 0, 4}};
  EXPECT_DOUBLE_EQ(PathLength(p), 5.0);
  EXPECT_NEAR(PathLength(p, false), std::sqrt(50.0) + 5.0, 1e-12);
}

// ---- real data --------------------------------------------------------------------------------------

/// The number after "Frames:" in a file, read independently of the parser.
int DeclaredFrames(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string word;
  while (in >> word)
    if (word == "Frames:") {
      int n = -1;
      in >> n;
      return n;
    }
  return -1;
}

TEST(BvhRealData, EveryBandaiClipParses) {
  const auto dir = testing::SharedData() / "mocap" / "bandai";
  ESSGRAPH_REQUIRE_PATH(dir);
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".bvh") continue;
    ++files;
    const auto r = ParseBvhFile(e.path());
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(static_cast<int>(r->motion.num_frames), DeclaredFrames(e.path())) << e.path();
    EXPECT_EQ(r->skeleton.size(), 22u) << e.path();
    EXPECT_EQ(r->num_channels, 22u * 6) << e.path();
    EXPECT_NEAR(r->motion.fps, 30.0, 1e-3) << e.path();
    // dataset-2 keeps joint_Root still and moves Hips; some dataset-1 clips move joint_Root too.
    const std::string mover = r->skeleton.joints[FindBvhRootMotionJoint(*r)].name;
    if (e.path().filename().string().starts_with("dataset-2"))
      EXPECT_EQ(mover, "Hips") << e.path();
    else
      EXPECT_TRUE(mover == "Hips" || mover == "joint_Root") << e.path() << ": " << mover;
    EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(*r), 0.01) << e.path();
  }
  EXPECT_GE(files, 60);  // dataset-2 walk/turns/run + dataset-1: 69 clips in the shared copy
}

TEST(BvhRealData, BandaiWalkHipsTravelTenMetres) {
  const auto path = testing::SharedData() / "mocap" / "bandai" / "dataset-2_walk_normal_001.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  auto r = ParseBvhFile(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->motion.num_frames, 273u);
  const auto& rz = r->channels[0].channels;  // Bandai: position then Z X Y rotation on every joint
  ASSERT_EQ(rz.size(), 6u);
  EXPECT_EQ(rz[3], BvhChannel::kZrotation);
  EXPECT_EQ(rz[4], BvhChannel::kXrotation);
  EXPECT_EQ(rz[5], BvhChannel::kYrotation);
  ScaleBvh(*r, GuessBvhUnitsToMetres(*r));
  const auto hips = BvhJointTrajectory(*r);
  ASSERT_TRUE(hips.ok());
  // Measured: 10.14 m of horizontal path in 9.1 s (1.1 m/s), start to end 10.08 m along +Z.
  EXPECT_GT(PathLength(*hips), 9.5);
  EXPECT_LT(PathLength(*hips), 10.7);
  EXPECT_GT(hips->back().z() - hips->front().z(), 9.5);
  EXPECT_NEAR(hips->front().y(), 0.93, 0.03);  // hip height, metres
  const auto still = BvhJointTrajectory(*r, "joint_Root");
  ASSERT_TRUE(still.ok());
  EXPECT_LT(PathLength(*still, false), 1e-9);
}

TEST(BvhRealData, Cmu131HasItsDocumentedShape) {
  const auto path = testing::SharedData() / "mocap" / "cmu" / "131_01.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  auto r = ParseBvhFile(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->motion.num_frames, 994u);
  EXPECT_EQ(r->skeleton.size(), 31u);
  EXPECT_EQ(r->num_channels, 96u);
  EXPECT_NEAR(r->motion.fps, 120.0, 0.01);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(*r), kCmuUnitsToMetres);
  ScaleBvh(*r, kCmuUnitsToMetres);
  const auto hips = BvhJointTrajectory(*r);
  ASSERT_TRUE(hips.ok());
  EXPECT_EQ(r->skeleton.joints[FindBvhRootMotionJoint(*r)].name, "Hips");
  // Measured: 4.53 m of horizontal hip path (start, a squat, walk 2.6 m, stop); hips 0.95 m high.
  EXPECT_GT(PathLength(*hips), 4.0);
  EXPECT_LT(PathLength(*hips), 5.0);
  EXPECT_NEAR(hips->front().y(), 0.95, 0.03);
  ASSERT_TRUE(ResampleBvh(*r, 30.0).ok());
  EXPECT_EQ(r->motion.num_frames, 249u);  // 993 / 120 s = 8.27 s -> 248 intervals at 30 fps
}

TEST(BvhRealData, AssimpCmu0101Parses) {
  const std::filesystem::path path = "/usr/share/assimp/models/BVH/01_01.bvh";
  ESSGRAPH_REQUIRE_PATH(path);
  const auto r = ParseBvhFile(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->motion.num_frames, static_cast<std::uint32_t>(DeclaredFrames(path)));
  EXPECT_EQ(r->skeleton.size(), 31u);
  EXPECT_DOUBLE_EQ(GuessBvhUnitsToMetres(*r), kCmuUnitsToMetres);
}

}  // namespace
}  // namespace essgraph
