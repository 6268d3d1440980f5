#include "essgraph/data/builtin.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>

namespace essgraph {
namespace {

using Eigen::Vector3d;

const BuiltinCharacter& Ch() { return GetBuiltinCharacter(); }

const Clip& ClipNamed(const std::string& name) {
  const Clip* c = Ch().dataset.find_clip(name);
  EXPECT_NE(c, nullptr) << name;
  return *c;
}

double MinY(const FrameView& f) { return f.col(1).minCoeff(); }
double Degrees(double rad) { return rad * 180.0 / std::numbers::pi; }

/// Heading (radians, positive = turned left about +Y) of the root joint at a frame.
double RootYaw(const Motion& m, std::uint32_t f) {
  const Vector3d fwd = m.at(f, 0).rotation * Vector3d::UnitZ();
  return std::atan2(fwd.x(), fwd.z());
}

/// Mean distance per vertex from frame a to frame b moved back by shift: mean || b - shift - a ||.
double MeanDistance(const FrameView& a, const FrameView& b, const Vector3d& shift = Vector3d::Zero()) {
  double sum = 0;
  for (Eigen::Index v = 0; v < a.rows(); ++v)
    sum += (b.row(v).cast<double>().transpose() - a.row(v).cast<double>().transpose() - shift).norm();
  return sum / a.rows();
}

/// Vertices skinned mostly to one foot (foot or toes joint of the side).
std::vector<std::uint32_t> FootVertices(const std::string& side) {
  const BuiltinCharacter& ch = Ch();
  const int foot = ch.skeleton.find(side + "Foot"), toes = ch.skeleton.find(side + "Toes");
  std::vector<std::uint32_t> out;
  for (std::uint32_t v = 0; v < ch.body.influence_bone.size(); ++v) {
    float w = 0;
    for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k)
      if (ch.body.influence_bone[v][k] == foot || ch.body.influence_bone[v][k] == toes)
        w += ch.body.influence_weight[v][k];
    if (w > 0.5f) out.push_back(v);
  }
  return out;
}

/// Horizontal speed of the parts of each foot touching the ground (y < 1 cm in consecutive frames):
/// {mean, max} over all such foot-frames, m/s.
std::pair<double, double> ContactSliding(const Clip& c) {
  double sum = 0, worst = 0;
  int n = 0;
  for (const std::string side : {"Left", "Right"}) {
    const std::vector<std::uint32_t> foot = FootVertices(side);
    for (std::uint32_t f = 0; f + 1 < c.num_frames; ++f) {
      const FrameView a = c.frame(f), b = c.frame(f + 1);
      Vector3d d = Vector3d::Zero();
      int touching = 0;
      for (std::uint32_t v : foot)
        if (a(v, 1) < 0.01f && b(v, 1) < 0.01f) {
          d += (b.row(v) - a.row(v)).cast<double>().transpose();
          ++touching;
        }
      if (touching == 0) continue;
      const double speed = std::hypot(d.x(), d.z()) / touching * c.fps;
      sum += speed;
      worst = std::max(worst, speed);
      ++n;
    }
  }
  return {n ? sum / n : 0.0, worst};
}

TEST(Builtin, IsAValidDatasetWithSixLabelledClips) {
  const Dataset& ds = BuiltinDataset();
  ASSERT_TRUE(ValidateDataset(ds).ok()) << ValidateDataset(ds).ToString();
  EXPECT_EQ(ds.name, "builtin");
  EXPECT_EQ(ds.source_units, "m");
  EXPECT_EQ(ds.source_up, "y");
  const std::vector<std::string> names = BuiltinClipNames();
  ASSERT_EQ(ds.clips.size(), names.size());
  ASSERT_EQ(names.size(), 6u);
  for (std::size_t c = 0; c < names.size(); ++c) {
    const Clip& clip = ds.clips[c];
    EXPECT_EQ(clip.name, names[c]);
    EXPECT_TRUE(clip.has_label(clip.name)) << clip.name;
    EXPECT_DOUBLE_EQ(clip.fps, 30.0);
    EXPECT_GE(clip.num_frames, 40u) << clip.name;
  }
  EXPECT_TRUE(ClipNamed("walk").cyclic);
  EXPECT_TRUE(ClipNamed("run").cyclic);
  EXPECT_TRUE(ClipNamed("idle").cyclic);
  EXPECT_FALSE(ClipNamed("turn_left").cyclic);
  EXPECT_FALSE(ClipNamed("turn_right").cyclic);
  EXPECT_FALSE(ClipNamed("jump").cyclic);
  EXPECT_TRUE(ClipNamed("turn_left").has_label("walk"));
  EXPECT_TRUE(ClipNamed("idle").has_label("stand"));
}

TEST(Builtin, BodyIsAClosedGenus0SurfaceOfSeveralThousandTriangles) {
  const BuiltinCharacter& ch = Ch();
  EXPECT_GE(ch.dataset.topology.num_triangles(), 6000u);
  EXPECT_LE(ch.dataset.topology.num_triangles(), 10000u);
  const StatusOr<SurfaceStats> rest = ValidateClosedGenus0Surface(ch.body.topology, ch.body.rest, 0.02);
  ASSERT_TRUE(rest.ok()) << rest.status().ToString();
  // Also the stored frames: the first frame of every clip is a valid closed surface.
  for (const Clip& c : ch.dataset.clips) {
    const RestPositions f0 = c.frame(0).cast<double>();
    const StatusOr<SurfaceStats> st = ValidateClosedGenus0Surface(ch.dataset.topology, f0, 1e-3);
    EXPECT_TRUE(st.ok()) << c.name << ": " << st.status().ToString();
  }
  std::printf("  built-in body: V %u F %u, volume %.4f m^3, min area / mean %.3f, min angle %.1f deg\n", rest->vertices,
              rest->triangles, rest->volume, rest->min_area / rest->mean_area, rest->min_angle_deg);
}

TEST(Builtin, SkeletonAndMotions) {
  const Skeleton& s = BuiltinSkeleton();
  EXPECT_EQ(s.size(), 21u);
  for (const char* name :
       {"Hips", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand",
        "RightHand", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes", "RightFoot", "RightToes"})
    EXPECT_GE(s.find(name), 0) << name;
  const BuiltinCharacter& ch = Ch();
  ASSERT_EQ(ch.motions.size(), ch.dataset.clips.size());
  ASSERT_EQ(ch.cycle_offsets.size(), ch.dataset.clips.size());
  for (const std::string& name : BuiltinClipNames()) {
    const Motion* m = BuiltinMotion(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_EQ(m->num_joints, s.size());
    EXPECT_EQ(m->num_frames, ClipNamed(name).num_frames);
    EXPECT_EQ(m->local.size(), std::size_t(m->num_frames) * m->num_joints);
  }
  EXPECT_EQ(BuiltinMotion("moonwalk"), nullptr);
  EXPECT_EQ(ch.body.bones.size(), s.size());
}

TEST(Builtin, HumanSizedStandingOnTheGroundFacingPlusZ) {
  const Clip& idle = ClipNamed("idle");
  const FrameView f = idle.frame(0);
  const double height = f.col(1).maxCoeff() - f.col(1).minCoeff();
  EXPECT_GT(height, 1.6);
  EXPECT_LT(height, 1.9);
  EXPECT_NEAR(MinY(f), 0.0, 0.02);
  std::printf("  standing height %.3f m\n", height);
  // Facing +Z with Y up: toes ahead of the ankles, the left hand on +X.
  const std::vector<Eigen::Isometry3d> rest = RestPoseGlobals(BuiltinSkeleton());
  const Skeleton& s = BuiltinSkeleton();
  EXPECT_GT(rest[s.find("LeftToes")].translation().z(), rest[s.find("LeftFoot")].translation().z() + 0.08);
  EXPECT_GT(rest[s.find("LeftHand")].translation().x(), 0.3);
  EXPECT_LT(rest[s.find("RightHand")].translation().x(), -0.3);
  EXPECT_GT(rest[s.find("Head")].translation().y(), 1.4);
}

TEST(Builtin, WalkKeepsAFootOnTheGroundAndMovesAt1_3MetresPerSecond) {
  const Clip& walk = ClipNamed("walk");
  for (std::uint32_t f = 0; f < walk.num_frames; ++f) {
    EXPECT_GT(MinY(walk.frame(f)), -0.02) << "frame " << f;
    EXPECT_LT(MinY(walk.frame(f)), 0.03) << "frame " << f;
  }
  const double seconds = (walk.num_frames - 1) / walk.fps;
  const Vector3d d = FrameCentroid(walk.frame(walk.num_frames - 1)) - FrameCentroid(walk.frame(0));
  const double speed = d.norm() / seconds;
  EXPECT_NEAR(speed, 1.3, 0.08);
  EXPECT_GT(d.z(), 0.95 * d.norm());  // forward is +Z
  const auto [mean, worst] = ContactSliding(walk);
  std::printf("  walk: %.3f m/s, contact sliding mean %.3f max %.3f m/s\n", speed, mean, worst);
  EXPECT_LT(mean, 0.08);
  EXPECT_LT(worst, 0.25);
}

TEST(Builtin, RunIsFasterWithAFlightPhase) {
  const Clip& run = ClipNamed("run");
  const Vector3d d = FrameCentroid(run.frame(run.num_frames - 1)) - FrameCentroid(run.frame(0));
  const double speed = d.norm() / ((run.num_frames - 1) / run.fps);
  EXPECT_NEAR(speed, 3.0, 0.2);
  int airborne = 0;
  for (std::uint32_t f = 0; f < run.num_frames; ++f) airborne += MinY(run.frame(f)) > 0.02 ? 1 : 0;
  EXPECT_GE(airborne, 4);  // both feet off the ground twice per cycle
  const auto [mean, worst] = ContactSliding(run);
  std::printf("  run: %.3f m/s, %d airborne frames of %u, contact sliding mean %.3f max %.3f m/s\n", speed, airborne,
              run.num_frames, mean, worst);
  EXPECT_LT(mean, 0.15);
}

TEST(Builtin, TurnsEndTurnedNinetyDegreesLeftAndRight) {
  for (const auto& [name, sign] : {std::pair{"turn_left", 1.0}, std::pair{"turn_right", -1.0}}) {
    const Motion& m = *BuiltinMotion(name);
    const double yaw = Degrees(RootYaw(m, m.num_frames - 1));
    EXPECT_NEAR(yaw, sign * 90.0, 12.0) << name;
    EXPECT_NEAR(Degrees(RootYaw(m, 0)), 0.0, 8.0) << name;
    // The mesh agrees: over the last third it moves sideways (+X for left).
    const Clip& c = ClipNamed(name);
    const Vector3d d = FrameCentroid(c.frame(c.num_frames - 1)) - FrameCentroid(c.frame(2 * c.num_frames / 3));
    EXPECT_GT(sign * d.x(), 2.0 * std::abs(d.z())) << name;
    const auto [mean, worst] = ContactSliding(c);
    EXPECT_LT(mean, 0.08) << name;
    for (std::uint32_t f = 0; f < c.num_frames; ++f) EXPECT_NEAR(MinY(c.frame(f)), 0.0, 0.03) << name << " " << f;
    std::printf("  %s: final heading %+.1f deg, contact sliding mean %.3f max %.3f m/s\n", name, yaw, mean, worst);
  }
}

TEST(Builtin, JumpRisesLeavesTheGroundAndComesBack) {
  const Clip& jump = ClipNamed("jump");
  const double y0 = FrameCentroid(jump.frame(0)).y();
  double top = y0, bottom = y0;
  int airborne = 0;
  for (std::uint32_t f = 0; f < jump.num_frames; ++f) {
    const double y = FrameCentroid(jump.frame(f)).y();
    top = std::max(top, y);
    bottom = std::min(bottom, y);
    airborne += MinY(jump.frame(f)) > 0.05 ? 1 : 0;
  }
  EXPECT_GT(top - y0, 0.2);      // flight
  EXPECT_LT(bottom - y0, -0.1);  // crouch
  EXPECT_GE(airborne, 8);
  EXPECT_NEAR(FrameCentroid(jump.frame(jump.num_frames - 1)).y(), y0, 0.03);
  EXPECT_NEAR(MinY(jump.frame(0)), 0.0, 0.02);
  EXPECT_NEAR(MinY(jump.frame(jump.num_frames - 1)), 0.0, 0.02);
  std::printf("  jump: centroid rises %.3f m, crouches %.3f m, %d airborne frames\n", top - y0, y0 - bottom, airborne);
}

TEST(Builtin, IdleStaysInPlace) {
  const Clip& idle = ClipNamed("idle");
  const Vector3d c0 = FrameCentroid(idle.frame(0));
  double drift = 0, moved = 0;
  for (std::uint32_t f = 0; f < idle.num_frames; ++f) {
    drift = std::max(drift, (FrameCentroid(idle.frame(f)) - c0).norm());
    moved = std::max(moved, MeanDistance(idle.frame(0), idle.frame(f)));
    EXPECT_NEAR(MinY(idle.frame(f)), 0.0, 0.02);
  }
  EXPECT_LT(drift, 0.06);
  EXPECT_GT(moved, 0.005);  // it is alive: weight shift and breathing
  EXPECT_LT(Ch().cycle_offsets[Ch().clip_index("idle")].norm(), 1e-9);
}

TEST(Builtin, CyclicClipsCloseLikeOneMoreFrame) {
  const BuiltinCharacter& ch = Ch();
  for (const std::string name : {"walk", "run", "idle"}) {
    const int c = ch.clip_index(name);
    const Clip& clip = ch.dataset.clips[c];
    const Vector3d offset = ch.cycle_offsets[c];
    double mean_step = 0, max_step = 0;
    for (std::uint32_t f = 0; f + 1 < clip.num_frames; ++f) {
      const double step = MeanDistance(clip.frame(f), clip.frame(f + 1));
      mean_step += step / (clip.num_frames - 1);
      max_step = std::max(max_step, step);
    }
    // Frame N would be frame 0 moved forward by the clip's root translation.
    const double closing = MeanDistance(clip.frame(clip.num_frames - 1), clip.frame(0), -offset);
    std::printf("  %s: closing step %.4f m, frame steps mean %.4f max %.4f m\n", name.c_str(), closing, mean_step,
                max_step);
    EXPECT_LT(closing, 1.2 * max_step) << name;
    EXPECT_GT(closing, 0.5 * mean_step) << name;
  }
  const Vector3d walk = ch.cycle_offsets[ch.clip_index("walk")];
  EXPECT_NEAR(walk.z(), 1.3 * ClipNamed("walk").duration_s(), 1e-6);
  EXPECT_NEAR(walk.x(), 0.0, 1e-9);
}

TEST(Builtin, FramesAreTheSkinnedMotion) {
  const BuiltinCharacter& ch = Ch();
  const Clip& run = ClipNamed("run");
  const Motion& m = *BuiltinMotion("run");
  const std::uint32_t f = 7;
  const std::vector<Eigen::Isometry3d> skin =
      SkinningTransforms(ch.skeleton, std::span<const LocalPose>(m.local.data() + f * m.num_joints, m.num_joints));
  FramePositions out(ch.body.rest.rows(), 3);
  LinearBlendSkin(ch.body, skin, MutableFrameView(out.data(), out.rows(), 3));
  const FrameView stored = run.frame(f);
  EXPECT_LT((out - FramePositions(stored)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Builtin, Deterministic) {
  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<BuiltinCharacter> a = MakeBuiltinCharacter();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  StatusOr<BuiltinCharacter> b = MakeBuiltinCharacter();
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(a->dataset.topology, b->dataset.topology);
  ASSERT_EQ(a->dataset.clips.size(), b->dataset.clips.size());
  for (std::size_t c = 0; c < a->dataset.clips.size(); ++c) {
    const Clip &x = a->dataset.clips[c], &y = b->dataset.clips[c];
    ASSERT_EQ(x.positions.size(), y.positions.size());
    EXPECT_EQ(std::memcmp(x.positions.data(), y.positions.data(), x.positions.size() * sizeof(float)), 0) << x.name;
  }
  // The cached one is the same character.
  EXPECT_EQ(a->dataset.topology, BuiltinDataset().topology);
  EXPECT_EQ(std::memcmp(a->dataset.clips[0].positions.data(), BuiltinDataset().clips[0].positions.data(),
                        a->dataset.clips[0].positions.size() * sizeof(float)),
            0);
  // Informational only: speed is measured by benchmarks, never asserted in a test.
  std::printf("  built-in character built in %.0f ms (%u frames)\n", ms, a->dataset.num_frames());
}

}  // namespace
}  // namespace essgraph
