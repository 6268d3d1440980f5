// The plain parts of the thin clients (client/), without a server: drive scripts, the steering
// geometry (character frame, relative -> world, arcs), essgraph-load's option checks and steer paths,
// plan updates applied to a live header, continuity at takeovers. Linked like the clients: proto,
// constraint_json and essgraph_client_common, never core.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "continuity.h"
#include "drive_script.h"
#include "live_plan.h"
#include "load_options.h"
#include "steer_geometry.h"

namespace {

namespace v1 = essgraph::v1;
using essgraph::client::CharacterFrame;
using essgraph::client::FloorPoint;

constexpr double kPi = std::numbers::pi;

// --- drive scripts ---------------------------------------------------------------------------------

grpc::Status Parse(const std::string& text, std::vector<essgraph::client::ScriptCommand>* out) {
  return essgraph::client::ParseDriveScript(text, ".", out);
}

/// The refusal's message (or "OK").
std::string Refusal(const std::string& text) {
  std::vector<essgraph::client::ScriptCommand> cmds;
  const grpc::Status st = Parse(text, &cmds);
  if (st.ok()) return "OK";
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_TRUE(cmds.empty());
  return st.error_message();
}

TEST(DriveScriptTest, EveryCommandKindWithItsIdAndTime) {
  std::vector<essgraph::client::ScriptCommand> cmds;
  const grpc::Status st = Parse(R"({"commands": [
      {"at_s": 2.0, "path": {"points": [[0, 0, 0], [0, 0, 4]], "behaviours": [{"label": "walk", "from_m": 0}],
                             "relative": true}},
      {"at_s": 4.0, "behaviour": "run"},
      {"at_s": 4.0, "path": {"points": [[1, 0, 1], [1, 0, 2]]}},
      {"at_s": 6.0, "poses": {"poses": [{"frame": 20, "time_s": 0.5}], "tolerance_s": 0.2}},
      {"at_s": 8.0, "stop": true}]})",
                                &cmds);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(cmds.size(), 5u);
  for (std::size_t i = 0; i < cmds.size(); ++i) EXPECT_EQ(cmds[i].request.command_id(), i);
  EXPECT_DOUBLE_EQ(cmds[0].at_s, 2.0);
  EXPECT_TRUE(cmds[0].relative);
  ASSERT_TRUE(cmds[0].request.has_path());
  EXPECT_EQ(cmds[0].request.path().points_xyz_size(), 6);
  ASSERT_EQ(cmds[0].request.path().behaviours_size(), 1);
  EXPECT_DOUBLE_EQ(cmds[0].request.path().behaviours(0).to_m(), 4.0);  // absent to_m: the path's end
  EXPECT_EQ(cmds[1].request.behaviour(), "run");
  EXPECT_FALSE(cmds[2].relative);  // absent: world coordinates
  ASSERT_TRUE(cmds[3].request.has_poses());
  EXPECT_EQ(cmds[3].request.poses().poses(0).frame(), 20);
  EXPECT_DOUBLE_EQ(cmds[3].request.poses().tolerance_s(), 0.2);
  EXPECT_TRUE(cmds[4].request.has_stop());
  EXPECT_DOUBLE_EQ(cmds[4].at_s, 8.0);
}

TEST(DriveScriptTest, AnEmptyListIsAScriptWithoutCommands) { EXPECT_EQ(Refusal(R"({"commands": []})"), "OK"); }

TEST(DriveScriptTest, MalformedScriptsAreRefusedNamingTheCommandAndField) {
  EXPECT_NE(Refusal("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(Refusal("{\n  \"commands\": [}").find("script: not valid JSON at line 2, column 16"), std::string::npos)
      << Refusal("{\n  \"commands\": [}");
  EXPECT_NE(Refusal(R"([])").find("commands"), std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [], "extra": 1})").find("unknown key 'extra'"), std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"behaviour": "run"}]})").find("commands[0].at_s"), std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": -1, "behaviour": "run"}]})").find("commands[0].at_s"), std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 3, "stop": true}, {"at_s": 2, "behaviour": "run"}]})")
                .find("commands[1].at_s is before"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "stop": true, "behaviour": "run"}]})").find("exactly one"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1}]})").find("exactly one"), std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "stop": false}]})").find("commands[0].stop"), std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "behaviour": ""}]})").find("commands[0].behaviour"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "at": 2, "stop": true}]})").find("unknown key 'at'"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "path": {"points": [[0, 0]]}}]})").find("commands[0]: path:"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "path": {"points": [[0,0,0],[0,0,1]], "relative": 1}}]})")
                .find("commands[0].path.relative"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"commands": [{"at_s": 1, "poses": {"poses": [{"time_s": 0}]}}]})").find("commands[0]: poses"),
            std::string::npos);
}

// --- steering geometry -------------------------------------------------------------------------------

TEST(SteerGeometryTest, FrameFromRootsIsAtTheLastRootFacingTheTravelDirection) {
  // Walking along +x: the heading is yaw = pi / 2 (local +z -> world +x).
  const std::vector<FloorPoint> roots{{0, 5}, {0.04, 5}, {0.08, 5}, {0.12, 5}};
  const CharacterFrame f = essgraph::client::FrameFromRoots(roots);
  EXPECT_DOUBLE_EQ(f.x, 0.12);
  EXPECT_DOUBLE_EQ(f.z, 5);
  EXPECT_NEAR(f.yaw, kPi / 2, 1e-12);
}

TEST(SteerGeometryTest, JitterBelowTheMinimumStepKeepsTheFallbackHeading) {
  const std::vector<FloorPoint> standing{{1, 1}, {1.001, 1}, {1, 1.002}};
  EXPECT_DOUBLE_EQ(essgraph::client::FrameFromRoots(standing, 0.7).yaw, 0.7);
  const std::vector<FloorPoint> one{{3, 4}};
  const CharacterFrame f = essgraph::client::FrameFromRoots(one, -1.0);
  EXPECT_DOUBLE_EQ(f.x, 3);
  EXPECT_DOUBLE_EQ(f.yaw, -1.0);
  EXPECT_DOUBLE_EQ(essgraph::client::FrameFromRoots({}, 0.25).yaw, 0.25);
}

TEST(SteerGeometryTest, RelativePointsGoAheadAndToTheLeftOfTheCharacter) {
  // At (2, 0, 3) walking along +x: ahead is +x, the character's left (local +x) is world -z.
  const CharacterFrame f{2, 3, kPi / 2};
  std::vector<double> xyz{0, 0, 0, 0, 0, 1, 1, 0.5, 0};
  essgraph::client::LocalToWorld(f, xyz);
  const std::vector<double> expected{2, 0, 3, 3, 0, 3, 2, 0.5, 2};
  for (std::size_t i = 0; i < xyz.size(); ++i) EXPECT_NEAR(xyz[i], expected[i], 1e-12) << i;
}

TEST(SteerGeometryTest, AtTheOriginFacingPlusZRelativeIsWorld) {
  std::vector<double> xyz{0, 0, 0, 2.5, 0, 8, -1, 0, 12};
  const std::vector<double> before = xyz;
  essgraph::client::LocalToWorld(CharacterFrame{}, xyz);
  EXPECT_EQ(xyz, before);
}

TEST(SteerGeometryTest, LocalArcHasItsLengthAndTurn) {
  const std::vector<double> straight = essgraph::client::LocalArc(3, 0, 0.5);
  ASSERT_EQ(straight.size(), 3u * 7);
  EXPECT_NEAR(straight[straight.size() - 3], 0, 1e-12);
  EXPECT_NEAR(straight.back(), 3, 1e-12);
  // A quarter turn to the left over L: it ends at (2L / pi, 0, 2L / pi), heading +x.
  const double L = 4;
  const std::vector<double> arc = essgraph::client::LocalArc(L, kPi / 2, 0.05);
  EXPECT_NEAR(arc[arc.size() - 3], 2 * L / kPi, 1e-9);
  EXPECT_NEAR(arc.back(), 2 * L / kPi, 1e-9);
  double length = 0;
  for (std::size_t i = 3; i + 2 < arc.size(); i += 3)
    length += std::hypot(arc[i] - arc[i - 3], arc[i + 2] - arc[i - 1]);
  EXPECT_NEAR(length, L, 1e-3);
  const std::vector<double> right = essgraph::client::LocalArc(L, -kPi / 2, 0.05);
  EXPECT_NEAR(right[right.size() - 3], -2 * L / kPi, 1e-9);
  EXPECT_EQ(essgraph::client::LocalArc(0, 1).size(), 3u);
}

// --- essgraph-load options and steer paths --------------------------------------------------------------

TEST(LoadOptionsTest, BurstRefusesWarmupRampAndRate) {
  essgraph::load::LoadOptions o;
  o.burst = true;
  o.concurrency = 8;
  EXPECT_TRUE(essgraph::load::ValidateOptions(o).ok());
  for (double essgraph::load::LoadOptions::*field :
       {&essgraph::load::LoadOptions::warmup_s, &essgraph::load::LoadOptions::ramp_s,
        &essgraph::load::LoadOptions::rate}) {
    essgraph::load::LoadOptions bad = o;
    bad.*field = 1;
    const grpc::Status st = essgraph::load::ValidateOptions(bad);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("--burst"), std::string::npos) << st.error_message();
  }
  essgraph::load::LoadOptions no_burst;
  no_burst.warmup_s = 1;
  no_burst.ramp_s = 1;
  EXPECT_TRUE(essgraph::load::ValidateOptions(no_burst).ok());
}

TEST(LoadOptionsTest, SteerEveryMustBePositive) {
  for (double bad : {0.0, -1.0, std::nan("")}) {
    essgraph::load::LoadOptions o;
    o.steer_every_s = bad;
    const grpc::Status st = essgraph::load::ValidateOptions(o);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad;
    EXPECT_NE(st.error_message().find("--steer-every"), std::string::npos);
  }
  essgraph::load::LoadOptions ok;
  ok.steer_every_s = 0.5;
  EXPECT_TRUE(essgraph::load::ValidateOptions(ok).ok());
}

TEST(LoadOptionsTest, ABurstWithoutBoundsRunsOneStreamPerSlot) {
  essgraph::load::LoadOptions burst;
  burst.burst = true;
  burst.concurrency = 16;
  essgraph::load::ResolveDefaults(&burst);
  EXPECT_EQ(burst.requests, 16u);
  EXPECT_EQ(burst.duration_s, 0);
  essgraph::load::LoadOptions timed = burst;
  timed.requests = 0;
  timed.duration_s = 3;
  essgraph::load::ResolveDefaults(&timed);
  EXPECT_EQ(timed.requests, 0u);  // --duration: closed loop, as without --burst
  essgraph::load::LoadOptions plain;
  essgraph::load::ResolveDefaults(&plain);
  EXPECT_EQ(plain.duration_s, 10);
}

TEST(LoadOptionsTest, SteeringNeedsPathTemplates) {
  essgraph::load::LoadOptions o;
  o.steer_every_s = 2;
  std::vector<essgraph::load::RequestTemplate> t(2);
  t[0].label = "path:a.json";
  t[0].request.mutable_path()->add_points_xyz(0);
  t[1].label = "poses:b.json";
  t[1].request.mutable_poses();
  const grpc::Status st = essgraph::load::ValidateTemplates(o, t);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("poses:b.json"), std::string::npos);
  t.pop_back();
  EXPECT_TRUE(essgraph::load::ValidateTemplates(o, t).ok());
  o.steer_every_s.reset();
  t.emplace_back().request.mutable_poses();
  EXPECT_TRUE(essgraph::load::ValidateTemplates(o, t).ok());
}

TEST(LoadOptionsTest, SteerPathContinuesTheRemainingTemplateFromTheCharacter) {
  v1::PathConstraint tmpl;
  for (double v : {0.0, 0.0, 0.0, 0.0, 0.0, 10.0}) tmpl.add_points_xyz(v);
  auto add = [&](const char* label, double from, double to) {
    v1::BehaviourInterval* b = tmpl.add_behaviours();
    b->set_label(label);
    b->set_from_m(from);
    b->set_to_m(to);
  };
  add("walk", 0, 4);
  add("run", 4, 10);
  tmpl.set_speed_mps(1.5);
  const CharacterFrame at{1, 2, kPi / 2};
  const v1::PathConstraint p = essgraph::load::SteerPath(tmpl, 3, at, 0);
  EXPECT_NEAR(essgraph::load::PathLength(p), 7, 1e-9);  // 10 m - 3 m travelled
  EXPECT_NEAR(p.points_xyz(0), 1, 1e-12);               // starts at the character
  EXPECT_NEAR(p.points_xyz(2), 2, 1e-12);
  EXPECT_NEAR(p.points_xyz(p.points_xyz_size() - 3), 8, 1e-9);  // straight ahead along +x
  ASSERT_EQ(p.behaviours_size(), 2);
  EXPECT_EQ(p.behaviours(0).label(), "walk");
  EXPECT_DOUBLE_EQ(p.behaviours(0).from_m(), 0);
  EXPECT_DOUBLE_EQ(p.behaviours(0).to_m(), 1);
  EXPECT_EQ(p.behaviours(1).label(), "run");
  EXPECT_DOUBLE_EQ(p.behaviours(1).from_m(), 1);
  EXPECT_DOUBLE_EQ(p.behaviours(1).to_m(), 7);
  EXPECT_DOUBLE_EQ(p.speed_mps(), 1.5);
  // Past the walk, and near the end: the minimum length, only the run left.
  const v1::PathConstraint late = essgraph::load::SteerPath(tmpl, 9.5, at, 1.0, 2);
  EXPECT_NEAR(essgraph::load::PathLength(late), 2, 0.01);  // chords of an arc: a little shorter
  ASSERT_EQ(late.behaviours_size(), 1);
  EXPECT_EQ(late.behaviours(0).label(), "run");
  EXPECT_DOUBLE_EQ(late.behaviours(0).to_m(), 0.5);
}

// --- plan updates ---------------------------------------------------------------------------------

v1::Header LiveHeader() {
  v1::Header h;
  h.set_live(true);
  h.set_fps(30);
  h.set_planned_frames(2);
  for (float v : {0.f, 0.f, 0.f, 0.04f}) h.add_root_trajectory_xz(v);
  v1::PlanSegment* s = h.add_segments();
  s->set_clip("walk");
  s->set_frames(2);
  h.set_cost(0.5);
  return h;
}

v1::PlanUpdate Update(std::uint32_t first, std::uint32_t planned) {
  v1::PlanUpdate u;
  u.set_trajectory_first(first);
  u.set_planned_frames(planned);
  for (std::uint32_t i = first; i < planned; ++i) {
    u.add_root_trajectory_xz(0);
    u.add_root_trajectory_xz(0.04f * float(i));
  }
  return u;
}

TEST(LivePlanTest, UpdatesAppendTheTrajectoryAndReplaceTheTotals) {
  v1::Header h = LiveHeader();
  v1::PlanUpdate u = Update(2, 5);
  v1::PlanSegment* a = u.add_segments();
  a->set_clip("walk");
  a->set_frames(3);
  v1::PlanSegment* b = u.add_segments();
  b->set_kind(v1::SEGMENT_KIND_TRANSITION);
  b->set_clip("run");
  b->set_frames(2);
  b->set_start_index(3);
  u.set_cost(1.25);
  u.set_cost_absolute(2.5);
  u.set_path_error_mean_m(0.1);
  u.set_path_error_max_m(0.3);
  u.set_path_remaining_m(4);
  u.set_label_mismatch_frames(1);
  u.set_optimal(true);
  u.set_search_ms(12);
  u.set_expansions(99);
  u.set_cut(true);
  ASSERT_TRUE(essgraph::client::ApplyPlanUpdate(u, &h).ok());
  EXPECT_EQ(h.planned_frames(), 5u);
  ASSERT_EQ(h.root_trajectory_xz_size(), 10);
  EXPECT_FLOAT_EQ(h.root_trajectory_xz(9), 0.16f);
  ASSERT_EQ(h.segments_size(), 2);
  EXPECT_EQ(h.segments(1).clip(), "run");
  EXPECT_DOUBLE_EQ(h.cost(), 1.25);
  EXPECT_DOUBLE_EQ(h.cost_absolute(), 2.5);
  EXPECT_DOUBLE_EQ(h.path_error_mean_m(), 0.1);
  EXPECT_DOUBLE_EQ(h.path_error_max_m(), 0.3);
  EXPECT_DOUBLE_EQ(h.path_remaining_m(), 4);
  EXPECT_EQ(h.label_mismatch_frames(), 1u);
  EXPECT_TRUE(h.optimal());
  EXPECT_DOUBLE_EQ(h.search_ms(), 12);
  EXPECT_EQ(h.expansions(), 99u);
  EXPECT_TRUE(h.cut());
  essgraph::client::FinishLivePlan(5, &h);
  EXPECT_EQ(h.frame_count(), 5u);
  EXPECT_EQ(h.plan_frames(), 5u);
}

TEST(LivePlanTest, ASteeredPlanReplacesTheTrajectoryFromItsTakeover) {
  v1::Header h = LiveHeader();
  ASSERT_TRUE(essgraph::client::ApplyPlanUpdate(Update(2, 8), &h).ok());
  v1::PlanUpdate steer = Update(4, 6);  // a stop taking over at 4: a shorter plan
  steer.set_replaced_from(4);
  steer.set_generation(3);
  steer.set_complete(true);
  ASSERT_TRUE(essgraph::client::ApplyPlanUpdate(steer, &h).ok());
  EXPECT_EQ(h.planned_frames(), 6u);
  EXPECT_EQ(h.root_trajectory_xz_size(), 12);
  // An update without points that shortens the plan cuts the trajectory.
  v1::PlanUpdate shorter;
  shorter.set_planned_frames(5);
  ASSERT_TRUE(essgraph::client::ApplyPlanUpdate(shorter, &h).ok());
  EXPECT_EQ(h.root_trajectory_xz_size(), 10);
  // ... and one without points that does not keeps it.
  v1::PlanUpdate totals;
  totals.set_planned_frames(5);
  totals.set_cost(7);
  ASSERT_TRUE(essgraph::client::ApplyPlanUpdate(totals, &h).ok());
  EXPECT_EQ(h.root_trajectory_xz_size(), 10);
  EXPECT_DOUBLE_EQ(h.cost(), 7);
}

TEST(LivePlanTest, BrokenTrajectoriesAreDataLossAndChangeNothing) {
  v1::Header h = LiveHeader();
  v1::PlanUpdate gap = Update(3, 6);  // frame 2's point was never sent
  EXPECT_EQ(essgraph::client::ApplyPlanUpdate(gap, &h).error_code(), grpc::StatusCode::DATA_LOSS);
  v1::PlanUpdate odd = Update(2, 4);
  odd.add_root_trajectory_xz(1);
  EXPECT_EQ(essgraph::client::ApplyPlanUpdate(odd, &h).error_code(), grpc::StatusCode::DATA_LOSS);
  v1::PlanUpdate short_end = Update(2, 4);
  short_end.set_planned_frames(5);
  EXPECT_EQ(essgraph::client::ApplyPlanUpdate(short_end, &h).error_code(), grpc::StatusCode::DATA_LOSS);
  EXPECT_EQ(h.planned_frames(), 2u);
  EXPECT_EQ(h.root_trajectory_xz_size(), 4);
  EXPECT_DOUBLE_EQ(h.cost(), 0.5);
}

// --- continuity ---------------------------------------------------------------------------------------

/// A two-vertex "mesh" at z = step * index (and its vertex 1 at height 1), with an extra offset.
std::vector<float> Frame(std::uint32_t index, double step, double jump = 0) {
  const float z = static_cast<float>(step * index + jump);
  return {0, 0, z, 0, 1, z};
}

TEST(ContinuityTest, ASmoothTakeoverIsWithinTheBound) {
  essgraph::client::ContinuityTracker c;
  c.MarkTakeover(20);
  for (std::uint32_t i = 0; i < 40; ++i) c.AddFrame(i, Frame(i, 0.04));
  const essgraph::client::ContinuityReport r = c.Evaluate();
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.steps, 38u);  // 39 steps, the takeover's apart
  EXPECT_NEAR(r.p99_root_step_m, 0.04, 1e-6);
  EXPECT_NEAR(r.root_bound_m, 3 * 0.04 + 0.01, 1e-6);
  ASSERT_EQ(r.takeovers.size(), 1u);
  EXPECT_TRUE(r.takeovers[0].measured);
  EXPECT_NEAR(r.takeovers[0].vertex_step_m, 0.04, 1e-6);
  const nlohmann::json j = essgraph::client::ContinuityJson(r);
  for (const char* k : {"max_root_step_m", "max_vertex_step_m", "max_root_step_at_takeover_m",
                        "max_vertex_step_at_takeover_m", "root_bound_m", "at_takeover", "ok"})
    EXPECT_TRUE(j.contains(k)) << k;
}

TEST(ContinuityTest, AJumpAtTheTakeoverBreaksIt) {
  essgraph::client::ContinuityTracker c;
  for (std::uint32_t i = 0; i < 40; ++i) {
    if (i == 30) c.MarkTakeover(30);
    c.AddFrame(i, Frame(i, 0.04, i >= 30 ? 0.5 : 0));
  }
  c.MarkTakeover(100);  // never received: not measured, not a failure
  const essgraph::client::ContinuityReport r = c.Evaluate();
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.failures, 1u);
  EXPECT_NEAR(r.max_root_step_at_takeover_m, 0.54, 1e-6);
  EXPECT_NEAR(r.max_root_step_m, 0.04, 1e-6);  // the ordinary steps
  ASSERT_EQ(r.takeovers.size(), 2u);
  EXPECT_FALSE(r.takeovers[0].ok);
  EXPECT_FALSE(r.takeovers[1].measured);
  EXPECT_TRUE(r.takeovers[1].ok);
}

TEST(ContinuityTest, OneVertexJumpingIsCaughtByTheVertexStep) {
  essgraph::client::ContinuityTracker c;
  c.MarkTakeover(10);
  for (std::uint32_t i = 0; i < 20; ++i) {
    std::vector<float> f = Frame(i, 0.04);
    if (i >= 10) f[4] += 0.5f;  // vertex 1 goes up by 0.5 m at the takeover; the centroid by 0.25 m
    c.AddFrame(i, f);
  }
  const essgraph::client::ContinuityReport r = c.Evaluate();
  EXPECT_EQ(r.failures, 1u);
  EXPECT_GT(r.takeovers[0].vertex_step_m, r.takeovers[0].root_step_m);
}

}  // namespace
