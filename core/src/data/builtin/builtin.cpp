// The built-in character: skeleton, generated body, procedural clips (see builtin_internal.h for the
// files that make them). See essgraph/data/builtin.h.
#include "essgraph/data/builtin.h"

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>

#include "builtin_internal.h"

namespace essgraph {

using namespace builtin_detail;

namespace {

// ------------------------------------------------------------------------------------------------
// Clips.

struct ClipPlan {
  std::string name;
  std::vector<std::string> labels;
  bool cyclic = false;
  std::uint32_t frames = 0;
  std::function<FrameSpec(double)> frame;  ///< spec at time t (seconds)
};

Motion SampleMotion(const Rig& rig, const ClipPlan& plan) {
  Motion m;
  m.fps = kFps;
  m.num_joints = rig.skel.size();
  m.num_frames = plan.frames;
  m.local.reserve(std::size_t(plan.frames) * m.num_joints);
  for (std::uint32_t k = 0; k < plan.frames; ++k) {
    const std::vector<LocalPose> pose = Solve(rig, plan.frame(k / kFps));
    m.local.insert(m.local.end(), pose.begin(), pose.end());
  }
  return m;
}

Clip SkinClip(const Rig& rig, const SkinnedMesh& body, const ClipPlan& plan, const Motion& motion) {
  Clip c;
  c.name = plan.name;
  c.fps = kFps;
  c.labels = plan.labels;
  c.cyclic = plan.cyclic;
  c.num_vertices = body.topology.num_vertices;
  c.num_frames = motion.num_frames;
  c.positions.resize(std::size_t(c.num_frames) * c.num_vertices * 3);
  for (std::uint32_t f = 0; f < motion.num_frames; ++f) {
    const std::span<const LocalPose> pose(motion.local.data() + std::size_t(f) * motion.num_joints, motion.num_joints);
    const std::vector<Eigen::Isometry3d> skin = SkinningTransforms(rig.skel, pose);
    LinearBlendSkin(body, skin, c.frame(f));
  }
  return c;
}

std::vector<ClipPlan> MakePlans(const Rig& rig) {
  std::vector<ClipPlan> plans;
  auto gait = [&](std::string name, std::vector<std::string> labels, GaitParams g, int cycles, bool cyclic) {
    ClipPlan p;
    p.name = std::move(name);
    p.labels = std::move(labels);
    p.cyclic = cyclic;
    p.frames = static_cast<std::uint32_t>(cycles * g.cycle_frames);
    const auto path = std::make_shared<GroundPath>(g.speed, g.turn, (p.frames - 1) / kFps);
    p.frame = [&rig, g, path](double t) { return GaitFrame(rig, g, *path, t); };
    plans.push_back(std::move(p));
  };
  gait("walk", {"walk", "locomotion"}, WalkParams(), 2, true);
  gait("run", {"run", "locomotion"}, RunParams(), 2, true);
  gait("turn_left", {"turn_left", "turn", "walk"}, TurnParams(Deg(90)), 3, false);
  gait("turn_right", {"turn_right", "turn", "walk"}, TurnParams(Deg(-90)), 3, false);

  auto jump = std::make_shared<JumpPlan>();
  PrepareJump(rig, *jump);
  ClipPlan j;
  j.name = "jump";
  j.labels = {"jump"};
  j.frames = static_cast<std::uint32_t>(std::lround(jump->end * kFps));
  j.frame = [&rig, jump](double t) { return JumpFrame(rig, *jump, t); };
  plans.push_back(std::move(j));

  ClipPlan idle;
  idle.name = "idle";
  idle.labels = {"idle", "stand"};
  idle.cyclic = true;
  idle.frames = static_cast<std::uint32_t>(std::lround(kIdleSeconds * kFps));
  idle.frame = [&rig](double t) { return IdleFrame(rig, t); };
  plans.push_back(std::move(idle));
  return plans;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Public API.

int BuiltinCharacter::clip_index(std::string_view name) const {
  for (std::size_t c = 0; c < dataset.clips.size(); ++c)
    if (dataset.clips[c].name == name) return static_cast<int>(c);
  return -1;
}

std::vector<std::string> BuiltinClipNames() { return {"walk", "run", "turn_left", "turn_right", "jump", "idle"}; }

StatusOr<BuiltinCharacter> MakeBuiltinCharacter(const BuiltinOptions& options) {
  std::vector<double> joint_radius, end_radius;
  Rig rig = MakeRig(joint_radius, end_radius);

  BodyOptions body_opt;
  body_opt.target_triangles = options.target_triangles;
  body_opt.stature = 1.75;
  body_opt.joint_radius = joint_radius;
  body_opt.end_radius = end_radius;
  StatusOr<SkinnedMesh> body = GenerateBody(rig.skel, body_opt);
  if (!body.ok()) return body.status().WithContext("built-in character");

  // Feet on y = 0: lift skeleton and body together so the lowest rest vertex is on the ground.
  const double lift = -body->rest.col(1).minCoeff();
  rig.skel.joints[rig.hips].offset.y() += lift;
  body->rest.col(1).array() += lift;
  CalibrateFeet(rig, *body);

  BuiltinCharacter ch;
  ch.dataset.name = "builtin";
  ch.dataset.source = "essgraph built-in character (procedural skeleton, generated body, 6 clips)";
  ch.dataset.source_units = "m";
  ch.dataset.source_up = "y";
  ch.dataset.topology = body->topology;
  for (const ClipPlan& plan : MakePlans(rig)) {
    Motion motion = SampleMotion(rig, plan);
    ch.dataset.clips.push_back(SkinClip(rig, *body, plan, motion));
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (plan.cyclic) offset = plan.frame(plan.frames / kFps).root - plan.frame(0).root;
    ch.cycle_offsets.push_back(offset);
    ch.motions.push_back(std::move(motion));
  }
  ch.skeleton = rig.skel;
  ch.body = std::move(body).value();
  if (Status st = ValidateDataset(ch.dataset); !st.ok()) return st.WithContext("built-in character");
  return ch;
}

const BuiltinCharacter& GetBuiltinCharacter() {
  static const BuiltinCharacter* const kCharacter = [] {
    StatusOr<BuiltinCharacter> ch = MakeBuiltinCharacter();
    if (!ch.ok()) {
      std::fprintf(stderr, "essgraph: cannot build the built-in character: %s\n", ch.status().ToString().c_str());
      std::abort();
    }
    return new BuiltinCharacter(std::move(ch).value());
  }();
  return *kCharacter;
}

const Dataset& BuiltinDataset() { return GetBuiltinCharacter().dataset; }
const Skeleton& BuiltinSkeleton() { return GetBuiltinCharacter().skeleton; }

const Motion* BuiltinMotion(std::string_view clip) {
  const BuiltinCharacter& ch = GetBuiltinCharacter();
  const int c = ch.clip_index(clip);
  return c < 0 ? nullptr : &ch.motions[c];
}

}  // namespace essgraph
