#include "essgraph/synth/synthesis.h"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/resolve_constraints.h"
#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

bool Has(const Status& s, const std::string& sub) { return s.message().find(sub) != std::string::npos; }

TEST(Constraints, ParsesTheDocumentedPathAndPoseJson) {
  auto p = ParsePathJson(R"({"points": [[0, 0, 0], [0, 0, 4], [3, 0, 8]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 9}], "speed_mps": 1.5})");
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_NEAR(p->length(), 9.0, 1e-12);
  EXPECT_EQ(p->label_at(2), "walk");
  EXPECT_EQ(p->label_at(6), "run");
  const Eigen::Vector2d mid = p->point_at(6.5);
  EXPECT_NEAR(mid.x(), 1.5, 1e-12);
  EXPECT_NEAR(mid.y(), 6.0, 1e-12);
  double d = 0;
  EXPECT_NEAR(p->project(Eigen::Vector2d(1, 2), &d), 2.0, 1e-12);
  EXPECT_NEAR(d, 1.0, 1e-12);
  auto q =
      ParsePosesJson(R"({"poses": [{"frame": 120, "time_s": 2.0}, {"frame": 7, "time_s": 5}], "tolerance_s": 0.1})");
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_EQ(q->poses.size(), 2u);
  EXPECT_EQ(q->poses[0].frame, 120);
  EXPECT_DOUBLE_EQ(q->tolerance_s, 0.1);
}

TEST(Constraints, BadConstraintsNameTheField) {
  struct Case {
    std::string json;
    const char* expect;
  };
  for (const Case& c :
       std::vector<Case>{{"{", "not valid JSON"},
                         {R"({"points": [[0,0,0]]})", "at least 2 points"},
                         {R"({"points": [[0,0,0],[0,"a",1]]})", "points[1]"},
                         {R"({"points": [[0,0,0],[0,0]]})", "points[1] must be [x, y, z]"},
                         {R"({"points": [[0,0,0],[0,5,0]]})", "no horizontal extent"},
                         {R"({"points": [[0,0,0],[0,0,1]], "behaviours": [{"label": "walk", "from_m": 2, "to_m": 1}]})",
                          "behaviours[0]"},
                         {R"({"points": [[0,0,0],[0,0,1]], "speed_mps": -1})", "speed_mps"}}) {
    auto r = ParsePathJson(c.json);
    ASSERT_FALSE(r.ok()) << c.json;
    EXPECT_THAT(r.status(), StatusIs(StatusCode::kInvalidArgument));
    EXPECT_TRUE(Has(r.status(), c.expect)) << r.status().ToString();
  }
  // A path with more points than the cap is refused before anything else is done.
  std::string big = R"({"points": [)";
  for (std::size_t i = 0; i <= kMaxPathPoints; ++i) big += (i ? ",[" : "[") + std::to_string(i) + ",0,0]";
  big += "]}";
  auto r = ParsePathJson(big);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Has(r.status(), "at most")) << r.status().ToString();
  for (const Case& c :
       std::vector<Case>{{R"({"poses": []})", "empty"},
                         {R"({"poses": [{"time_s": 1}]})", "exactly one of"},
                         {R"({"poses": [{"frame": 1, "time_s": 2}, {"frame": 2, "time_s": 1}]})", "later"},
                         {R"({"poses": [{"frame": -3, "time_s": 2}]})", "non-negative"},
                         {R"({"poses": [{"frame": 1, "time_s": 2}], "tolerance_s": "x"})", "tolerance_s"}}) {
    auto q = ParsePosesJson(c.json);
    ASSERT_FALSE(q.ok()) << c.json;
    EXPECT_TRUE(Has(q.status(), c.expect)) << q.status().ToString();
  }
}

TEST(Constraints, TheParserMeasuresThePathAsCoreDoes) {
  // The parser's limits and core's default to_m use the same length, to the bit, on points whose
  // segment lengths are not exact.
  const std::string text = R"({"points": [[0.1, 0, 0.3], [1.7, 2, -0.9], [2.3, 0, 3.1], [-4.05, 1, 2.2]],
      "behaviours": [{"label": "walk", "from_m": 0.5}]})";
  auto p = ParsePathJson(text);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  std::vector<std::array<double, 3>> xyz;
  for (const auto& q : p->points) xyz.push_back({q.x(), q.y(), q.z()});
  EXPECT_EQ(constraint_json::HorizontalLength(xyz), p->length());
  ASSERT_EQ(p->behaviours.size(), 1u);
  EXPECT_EQ(p->behaviours[0].to_m, p->length());
  auto q = ParsePosesJson(R"({"poses": [{"mesh": "pose.obj", "time_s": 1}]})");
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_EQ(q->poses[0].frame, -1);  // resolved against a dataset by ResolvePoses
  EXPECT_EQ(q->poses[0].mesh, "pose.obj");
  EXPECT_DOUBLE_EQ(q->tolerance_s, 0.1);
}

TEST(FloorMotionTest, ComposesLikeRotationsAboutY) {
  const FloorMotion a = FloorMotion::FromYaw(0.3, Eigen::Vector2d(1, 2));
  const FloorMotion b = FloorMotion::FromYaw(-1.1, Eigen::Vector2d(-0.5, 4));
  const Eigen::Vector2d p(0.7, -2.0);
  const Eigen::Vector2d direct = a.apply(b.apply(p)), composed = a.then(b).apply(p);
  EXPECT_NEAR((direct - composed).norm(), 0, 1e-12);
  EXPECT_NEAR(a.then(b).yaw(), 0.3 - 1.1, 1e-12);
  // Yaw +90 degrees takes +Z to +X (pose_distance.h convention).
  const Eigen::Vector2d z = FloorMotion::FromYaw(M_PI / 2, Eigen::Vector2d::Zero()).apply(Eigen::Vector2d(0, 1));
  EXPECT_NEAR(z.x(), 1, 1e-12);
  EXPECT_NEAR(z.y(), 0, 1e-12);
}

/// The built-in character's graph: built once (about 15 s on 2 cores) and cached as a graph file in
/// the build tree, reused by every test process while it matches the dataset and parameters.
struct BuiltinFixture {
  Dataset ds;
  BuiltGraph g;
  SynthesisIndex idx;
  static const BuiltinFixture& Get() {
    static const BuiltinFixture f = [] {
      BuiltinFixture x;
      x.ds = *LoadDataset("builtin");
      const GraphBuildOptions opt;
      const auto cache = testing::ExtractedData() / "builtin_default.esg";
      x.g = std::move(LoadOrBuildGraph(x.ds, cache, LoadOrBuildOptions{.build = opt})->graph);
      x.idx = *BuildSynthesisIndex(x.ds, x.g);
      return x;
    }();
    return f;
  }
};

TEST(Synthesis, FollowsAStraightWalkClosely) {
  const auto& f = BuiltinFixture::Get();
  auto path =
      ParsePathJson(R"({"points": [[0,0,0],[0,0,6]], "behaviours": [{"label": "walk", "from_m": 0, "to_m": 6}]})");
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(f.ds, f.g, f.idx, *path);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_LT(plan->path_error_mean_m, 0.15);
  EXPECT_LT(plan->path_error_max_m, 0.5);
  EXPECT_EQ(plan->label_mismatch_frames, 0u);
  const auto traj = PlanRootTrajectory(f.g, f.idx, *plan);
  ASSERT_EQ(traj.size(), plan->frames);
  EXPECT_GT(traj.back().y(), 5.5) << "reaches the end of the path";
  EXPECT_EQ(plan->path_remaining_m, 0.0);
  // 6 m at the walk's ~1.3 m/s: between 3.5 and 8 seconds.
  EXPECT_GT(plan->frames, 3.5 * 30);
  EXPECT_LT(plan->frames, 8 * 30);
  // Segments tile the frames.
  std::uint32_t sum = 0;
  for (const PlanSegment& s : plan->segments) {
    EXPECT_EQ(s.start_index, sum);
    sum += s.frames;
  }
  EXPECT_EQ(sum, plan->frames);
}

TEST(Synthesis, WalkThenRunUsesBothBehaviours) {
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,12]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 12}]})");
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(f.ds, f.g, f.idx, *path);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  bool walked = false, ran = false;
  for (const PlanSegment& s : plan->segments) {
    walked |= s.label == "walk" && s.kind == StepKind::kOriginal;
    ran |= s.label == "run" && s.kind == StepKind::kOriginal;
  }
  EXPECT_TRUE(walked && ran);
  EXPECT_LT(plan->path_error_mean_m, 0.3);
  EXPECT_LT(plan->label_mismatch_frames, plan->frames / 5);
}

TEST(Synthesis, BudgetTooSmallForAnySearchCompletesThePath) {
  // Past the budget every horizon is greedy (its first best-first leaf), so the plan always reaches
  // the end of the path and says it is not optimal.
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,12]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 12}]})");
  ASSERT_TRUE(path.ok());
  SearchOptions so;
  so.budget_ms = 1e-3;
  auto plan = PlanPath(f.ds, f.g, f.idx, *path, so);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_FALSE(plan->optimal);
  const auto traj = PlanRootTrajectory(f.g, f.idx, *plan);
  ASSERT_EQ(traj.size(), plan->frames);
  EXPECT_GT(traj.back().y(), 11.0) << "reaches the end of the path";
  EXPECT_LT(plan->path_error_mean_m, 1.0);
}

TEST(Synthesis, BranchAndBoundFindsTheOptimumThatFullEnumerationFinds) {
  // One horizon covering the whole path, every child kept (max_children 0), no budget: the search is
  // exhaustive, and with pruning off it enumerates every leaf, so its plan is the optimum of the
  // objective by construction. With pruning (the admissible lower bound) it must find the same plan,
  // and say it is optimal; on several short paths in different directions and behaviours.
  const auto& f = BuiltinFixture::Get();
  const char* paths[] = {
      R"({"points": [[0,0,0],[0,0,1.2]], "behaviours": [{"label": "walk", "from_m": 0, "to_m": 1.3}]})",
      R"({"points": [[0,0,0],[0.6,0,0.6],[0.6,0,1.3]], "behaviours": [{"label": "walk", "from_m": 0, "to_m": 2}]})",
      R"({"points": [[0,0,0],[1.5,0,0]], "behaviours": [{"label": "walk", "from_m": 0, "to_m": 0.5}, {"label": "run", "from_m": 0.5, "to_m": 2}]})",
  };
  for (const char* text : paths) {
    auto path = ParsePathJson(text);
    ASSERT_TRUE(path.ok()) << path.status().ToString();
    SearchOptions so;
    so.budget_ms = 1e7;
    so.horizon_frames = 45;
    so.commit_frames = 45;
    so.max_children = 0;
    auto pruned = PlanPath(f.ds, f.g, f.idx, *path, so);
    so.prune = false;
    auto all = PlanPath(f.ds, f.g, f.idx, *path, so);
    ASSERT_TRUE(pruned.ok() && all.ok()) << text;
    EXPECT_TRUE(pruned->optimal) << text;
    EXPECT_LT(pruned->expansions, all->expansions) << "the bound prunes: " << text;
    ASSERT_EQ(pruned->steps.size(), all->steps.size()) << text;
    for (std::size_t k = 0; k < all->steps.size(); ++k) {
      EXPECT_EQ(pruned->steps[k].edge, all->steps[k].edge) << text << " step " << k;
      EXPECT_EQ(pruned->steps[k].to, all->steps[k].to) << text << " step " << k;
    }
    EXPECT_DOUBLE_EQ(pruned->cost, all->cost) << text;
    EXPECT_DOUBLE_EQ(pruned->path_error_mean_m, all->path_error_mean_m) << text;
  }
}

TEST(Synthesis, WorkBudgetGivesTheSamePlanEveryTime) {
  // The budget is counted in frames scored, not wall-clock time: however busy the machine, the same
  // request gives the same plan (the service's plan cache and essgraph synth rely on it).
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,4],[2.5,0,8],[2.5,0,12]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 13}]})");
  ASSERT_TRUE(path.ok());
  const SearchOptions so = SearchOptionsForBudget(10);
  EXPECT_EQ(so.max_work, 200000u);
  EXPECT_EQ(so.max_expansions, 0u);
  std::vector<Plan> plans;
  for (int i = 0; i < 3; ++i) {
    auto p = PlanPath(f.ds, f.g, f.idx, *path, so);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    plans.push_back(*p);
  }
  for (const Plan& p : plans) {
    EXPECT_EQ(p.frames, plans[0].frames);
    EXPECT_EQ(p.expansions, plans[0].expansions);
    EXPECT_EQ(p.work, plans[0].work);
    EXPECT_EQ(p.cost, plans[0].cost);
    ASSERT_EQ(p.steps.size(), plans[0].steps.size());
    for (std::size_t k = 0; k < p.steps.size(); ++k) {
      EXPECT_EQ(p.steps[k].from, plans[0].steps[k].from);
      EXPECT_EQ(p.steps[k].to, plans[0].steps[k].to);
      EXPECT_EQ(p.steps[k].edge, plans[0].steps[k].edge);
    }
  }
  EXPECT_FALSE(plans[0].optimal) << "1600 expansions do not finish this search";
}

TEST(Synthesis, APlannerSteppedHorizonByHorizonIsPlanPath) {
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,4],[2.5,0,8]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 9}]})");
  ASSERT_TRUE(path.ok());
  const SearchOptions so = SearchOptionsForBudget(20);
  auto whole = PlanPath(f.ds, f.g, f.idx, *path, so);
  ASSERT_TRUE(whole.ok());
  auto planner = PathPlanner::Create(f.ds, f.g, f.idx, *path, so);
  ASSERT_TRUE(planner.ok());
  std::uint32_t frames = planner->plan().frames;
  int horizons = 0;
  while (!planner->done()) {
    ASSERT_TRUE(planner->Step().ok());
    EXPECT_GT(planner->plan().frames, frames) << "every horizon commits frames";
    frames = planner->plan().frames;
    ASSERT_EQ(planner->trajectory().size(), frames) << "a root position per committed frame";
    ++horizons;
  }
  EXPECT_GT(horizons, 3);
  const Plan& p = planner->plan();
  EXPECT_EQ(p.frames, whole->frames);
  EXPECT_EQ(p.cost, whole->cost);
  EXPECT_EQ(p.expansions, whole->expansions);
  EXPECT_EQ(p.path_error_mean_m, whole->path_error_mean_m);
  EXPECT_EQ(p.label_mismatch_frames, whole->label_mismatch_frames);
  EXPECT_EQ(p.optimal, whole->optimal);
  EXPECT_FALSE(p.cut);
  ASSERT_EQ(p.steps.size(), whole->steps.size());
  for (std::size_t k = 0; k < p.steps.size(); ++k) EXPECT_EQ(p.steps[k].edge, whole->steps[k].edge);
  const auto traj = PlanRootTrajectory(f.g, f.idx, *whole);
  for (std::size_t k = 0; k < traj.size(); ++k) EXPECT_EQ(planner->trajectory()[k], traj[k]);
}

TEST(Synthesis, AContinuationStartsWhereThePrefixEnds) {
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,6]]})");
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(f.ds, f.g, f.idx, *path, SearchOptionsForBudget(20));
  ASSERT_TRUE(plan.ok());
  const PlanPrefix cut = PlanPrefixAt(f.idx, *plan, 30);
  EXPECT_GE(cut.frames, 30u);
  Plan prefix = *plan;
  prefix.steps.resize(cut.steps);
  SummarisePlan(f.ds, f.g, prefix);
  EXPECT_EQ(prefix.frames, cut.frames);
  const auto before = PlanRootTrajectory(f.g, f.idx, prefix);
  // On a metre, then bear off to one side (a steering path starts where the character is, the way it
  // goes): the continuation's frame 0 is the prefix's last frame, where it was.
  const Eigen::Vector2d at = before.back();
  auto point = [](double x, double z) { return "[" + std::to_string(x) + ",0," + std::to_string(z) + "]"; };
  auto turn = ParsePathJson("{\"points\": [" + point(at.x(), at.y()) + "," + point(at.x(), at.y() + 1) + "," +
                            point(at.x() + 1.5, at.y() + 3) + "]}");
  ASSERT_TRUE(turn.ok());
  auto planner =
      PathPlanner::Create(f.ds, f.g, f.idx, *turn, SearchOptionsForBudget(20), PlanContinuation{cut.node, cut.w});
  ASSERT_TRUE(planner.ok());
  EXPECT_EQ(planner->plan().start, cut.node);
  EXPECT_LT((planner->trajectory()[0] - at).norm(), 1e-9);
  while (!planner->done()) ASSERT_TRUE(planner->Step().ok());
  EXPECT_LT(planner->plan().path_error_mean_m, 0.5);
  // Spliced, the root moves on by an ordinary step.
  const auto& next = planner->trajectory();
  ASSERT_GT(next.size(), 2u);
  EXPECT_LT((next[1] - next[0]).norm(), 0.1);
  // A pose plan from a fixed start begins there too.
  PoseConstraint stop;
  stop.poses.push_back({static_cast<long long>(f.idx.n / 2), "", 1.0});
  stop.tolerance_s = 1.0;
  auto poses = PlanPoses(f.ds, f.g, f.idx, stop, {}, cut.node);
  ASSERT_TRUE(poses.ok()) << poses.status().ToString();
  EXPECT_EQ(poses->start, cut.node);
}

TEST(Synthesis, APoseReachableOnlyLateIsReachedWithItsTimingError) {
  // Every frame of the jump, asked 0.1 s after a walk frame (tolerance 0.1 s): some can only be
  // reached by playing much of the jump, later than the 30-frame slack past the window. The closest
  // arrival is returned with its timing error, never an error.
  const auto& f = BuiltinFixture::Get();
  const Clip& jump = f.ds.clips[4];
  ASSERT_EQ(jump.name, "jump");
  std::uint32_t first = 0;
  for (int c = 0; c < 4; ++c) first += f.ds.clips[c].num_frames;
  int beyond_first_window = 0;
  for (std::uint32_t j = first; j < first + jump.num_frames; j += 2) {
    PoseConstraint pc;
    pc.tolerance_s = 0.1;
    pc.poses = {{20, "", 0.0}, {static_cast<int>(j), "", 0.1}};
    ASSERT_TRUE(ResolvePoses(pc, f.ds).ok());
    auto plan = PlanPoses(f.ds, f.g, f.idx, pc);
    if (!std::isfinite(f.g.graph.dist(20, j))) {  // no path at all in the graph: a clear error
      ASSERT_FALSE(plan.ok());
      EXPECT_THAT(plan.status(), StatusIs(StatusCode::kFailedPrecondition));
      continue;
    }
    ASSERT_TRUE(plan.ok()) << "frame " << j << ": " << plan.status().ToString();
    ASSERT_EQ(plan->timing_error_frames.size(), 2u);
    EXPECT_EQ(plan->steps.back().to, j) << "the plan ends on the requested frame";
    if (plan->timing_error_frames[1] > 3.0 + 30.0) ++beyond_first_window;
  }
  EXPECT_GT(beyond_first_window, 0) << "no jump frame needed the wider window: the test does not test it";
}

TEST(Synthesis, CancelFlagStopsBothSearches) {
  const auto& f = BuiltinFixture::Get();
  std::atomic<bool> cancel{true};
  SearchOptions so;
  so.cancel = &cancel;
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,12]]})");
  ASSERT_TRUE(path.ok());
  auto a = PlanPath(f.ds, f.g, f.idx, *path, so);
  ASSERT_FALSE(a.ok());
  EXPECT_THAT(a.status(), StatusIs(StatusCode::kCancelled));
  PoseConstraint pc;
  pc.poses = {{20, "", 0.0}, {80, "", 4.5}};
  ASSERT_TRUE(ResolvePoses(pc, f.ds).ok());
  auto b = PlanPoses(f.ds, f.g, f.idx, pc, so);
  ASSERT_FALSE(b.ok());
  EXPECT_THAT(b.status(), StatusIs(StatusCode::kCancelled));
}

TEST(Synthesis, UnknownBehaviourIsRefused) {
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,6]], "behaviours": [{"label": "swim"}]})");
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(f.ds, f.g, f.idx, *path);
  ASSERT_FALSE(plan.ok());
  EXPECT_THAT(plan.status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_TRUE(Has(plan.status(), "swim"));
}

TEST(Synthesis, PosesAreReachedAtTheirTimes) {
  const auto& f = BuiltinFixture::Get();
  PoseConstraint pc;
  pc.tolerance_s = 0.1;
  pc.poses = {{20, "", 0.0}, {320, "", 2.0}, {80, "", 4.5}};  // walk, jump, run frames
  ASSERT_TRUE(ResolvePoses(pc, f.ds).ok());
  auto plan = PlanPoses(f.ds, f.g, f.idx, pc);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_LE(plan->timing_error_max_frames, 3.0) << "within 0.1 s at 30 fps";
  EXPECT_EQ(plan->start, 20u);
  // Walk the steps: the requested frames appear at the requested output indices (within tolerance).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> shown;  // (output index, frame)
  std::uint32_t index = 0;
  shown.push_back({0, plan->start});
  for (const PlanStep& s : plan->steps) {
    index += s.frames;
    shown.push_back({index, s.to});
  }
  EXPECT_EQ(index + 1, plan->frames);
  for (const auto& [frame, t] : std::vector<std::pair<std::uint32_t, double>>{{320, 2.0}, {80, 4.5}}) {
    bool hit = false;
    for (const auto& [i, fr] : shown) hit |= fr == frame && std::abs(double(i) - t * 30) <= 3;
    EXPECT_TRUE(hit) << "frame " << frame << " at " << t << " s";
  }
  // Unreachable (the first frame of an acyclic clip can only start a plan) is a clear error.
  PoseConstraint bad;
  bad.poses = {{20, "", 0.0}, {298, "", 1.0}};
  auto r = PlanPoses(f.ds, f.g, f.idx, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(StatusCode::kFailedPrecondition));
}

}  // namespace
}  // namespace essgraph

#include <fstream>
#include <nlohmann/json.hpp>

#include "essgraph/synth/motion_stream.h"
#include "essgraph/util/file_util.h"

namespace essgraph {
namespace {

TEST(MotionStreamTest, JunctionsAlignedOnThePlantedFootSlideLessInTransitions) {
  // The same plans streamed with an index whose junctions are aligned on the foot planted through each
  // blend (the default) and with one that is not (AlignOnFloor of the whole body only): transition frames
  // slide less, on both a path and a pose plan. Measured (docs/synthesis.md): 0.88 -> 0.51 cm and 0.58 ->
  // 0.19 cm per contact frame.
  const auto& f = BuiltinFixture::Get();
  auto plain = BuildSynthesisIndex(f.ds, f.g, /*align_planted_feet=*/false);
  ASSERT_TRUE(plain.ok());
  std::size_t aligned_edges = 0;
  for (std::size_t k = 0; k < f.g.graph.edges.size(); ++k)
    aligned_edges += (f.idx.edge_motion[k].t - plain->edge_motion[k].t).norm() > 1e-9;
  EXPECT_GT(aligned_edges, f.g.graph.edges.size() / 10) << "most walking transitions have a planted foot";
  auto ctx = InterpolationContext::Create(f.ds.topology, f.ds.clips[0].frame(0));
  ASSERT_TRUE(ctx.ok());
  auto path = ParsePathJson(R"({"points": [[0, 0, 0], [0, 0, 4], [2.5, 0, 8], [2.5, 0, 12]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 13}]})");  // docs/examples
  ASSERT_TRUE(path.ok());
  PoseConstraint pc;
  pc.tolerance_s = 0.1;
  pc.poses = {{20, "", 0.0}, {320, "", 2.0}, {80, "", 4.5}};
  ASSERT_TRUE(ResolvePoses(pc, f.ds).ok());
  for (int which = 0; which < 2; ++which) {
    auto plan = which == 0 ? PlanPath(f.ds, f.g, f.idx, *path) : PlanPoses(f.ds, f.g, f.idx, pc);
    ASSERT_TRUE(plan.ok()) << plan.status().ToString();
    double sliding[2];
    for (int aligned = 0; aligned < 2; ++aligned) {
      auto stream = MotionStream::Create(f.ds, f.g, aligned ? f.idx : *plain, *ctx, *plan);
      ASSERT_TRUE(stream.ok());
      std::vector<FramePositions> frames;
      std::vector<bool> blended;
      while (!stream->done()) {
        auto fr = stream->Next();
        ASSERT_TRUE(fr.ok()) << fr.status().ToString();
        frames.push_back(std::move(fr->positions));
        blended.push_back(fr->blended);
      }
      std::uint32_t contact_frames = 0;
      sliding[aligned] = FootSlidingCm(frames, &contact_frames, &blended);
      EXPECT_GT(contact_frames, 10u);
    }
    EXPECT_LT(sliding[1], 0.8 * sliding[0]) << (which ? "poses" : "path") << ": " << sliding[1] << " vs " << sliding[0];
  }
}

TEST(MotionStreamTest, RootIsContinuousAcrossJunctionsAndFramesAreWellFormed) {
  // On path and pose plans: no NaN, every frame the dataset's vertex count, and the root (centroid on
  // the floor) never moves in one frame more than 1.25x the character's fastest original frame: a
  // junction does not jump. (Measured: 0.121, 0.121 and 0.128 m against 0.120 m: a blend out of the run
  // can be a little faster than the run; a misplaced junction would be decimetres.)
  const auto& f = BuiltinFixture::Get();
  auto ctx = InterpolationContext::Create(f.ds.topology, f.ds.clips[0].frame(0));
  ASSERT_TRUE(ctx.ok());
  std::vector<Plan> plans;
  for (const char* text :
       {R"({"points": [[0,0,0],[0,0,4],[2.5,0,8],[2.5,0,12]],
                               "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 13}]})",
        R"({"points": [[0,0,0],[0,0,3],[2,0,5],[2,0,8],[0,0,10],[0,0,13]], "behaviours": [{"label": "walk"}]})"}) {
    auto path = ParsePathJson(text);
    ASSERT_TRUE(path.ok());
    auto plan = PlanPath(f.ds, f.g, f.idx, *path);
    ASSERT_TRUE(plan.ok());
    plans.push_back(std::move(*plan));
  }
  PoseConstraint pc;
  pc.tolerance_s = 0.1;
  pc.poses = {{20, "", 0.0}, {320, "", 2.0}, {80, "", 4.5}, {150, "", 6.0}};
  ASSERT_TRUE(ResolvePoses(pc, f.ds).ok());
  auto poses = PlanPoses(f.ds, f.g, f.idx, pc);
  ASSERT_TRUE(poses.ok()) << poses.status().ToString();
  plans.push_back(std::move(*poses));
  for (const Plan& plan : plans) {
    auto stream = MotionStream::Create(f.ds, f.g, f.idx, *ctx, plan);
    ASSERT_TRUE(stream.ok());
    Eigen::Vector2d previous = Eigen::Vector2d::Zero();
    double worst = 0;
    std::uint32_t transitions = 0;
    while (!stream->done()) {
      auto fr = stream->Next();
      ASSERT_TRUE(fr.ok()) << fr.status().ToString();
      ASSERT_EQ(fr->positions.rows(), Eigen::Index(f.ds.topology.num_vertices));
      ASSERT_TRUE(fr->positions.allFinite()) << "frame " << fr->index;
      transitions += fr->blended && fr->step == 1;
      const Eigen::Vector3d c = fr->positions.cast<double>().colwise().mean();
      if (fr->index > 0) worst = std::max(worst, (Eigen::Vector2d(c.x(), c.z()) - previous).norm());
      previous = {c.x(), c.z()};
    }
    EXPECT_GT(transitions, 0u);
    EXPECT_LT(worst, 1.25 * f.idx.max_speed)
        << "largest root step " << worst << " m, fastest original " << f.idx.max_speed;
  }
}

TEST(MotionStreamTest, FramesMatchThePlanAndSkipIsConsistent) {
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,3],[2,0,5]], "behaviours": [{"label": "walk"}]})");
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(f.ds, f.g, f.idx, *path);
  ASSERT_TRUE(plan.ok());
  auto ctx = InterpolationContext::Create(f.ds.topology, f.ds.clips[0].frame(0));
  ASSERT_TRUE(ctx.ok()) << ctx.status().ToString();
  auto stream = MotionStream::Create(f.ds, f.g, f.idx, *ctx, *plan);
  ASSERT_TRUE(stream.ok());
  const auto traj = PlanRootTrajectory(f.g, f.idx, *plan);
  std::vector<FramePositions> frames;
  bool saw_blend = false;
  while (!stream->done()) {
    auto fr = stream->Next();
    ASSERT_TRUE(fr.ok()) << fr.status().ToString();
    ASSERT_EQ(fr->index, frames.size());
    ASSERT_TRUE(fr->positions.allFinite());
    const Eigen::Vector3d c = fr->positions.cast<double>().colwise().mean();
    if (!fr->blended) {
      // An original frame is the dataset frame moved on the floor: same heights, same shape.
      const FramePositions placed = PlaceFrame(f.ds.frame(FrameId(fr->source)), fr->placement);
      EXPECT_EQ((placed - fr->positions).cwiseAbs().maxCoeff(), 0.0f);
      EXPECT_NEAR((Eigen::Vector2d(c.x(), c.z()) - traj[fr->index]).norm(), 0, 1e-5);
    } else {
      saw_blend = true;
      // The root follows the planned trajectory (centroid interpolated separately from the shape).
      EXPECT_NEAR((Eigen::Vector2d(c.x(), c.z()) - traj[fr->index]).norm(), 0, 2e-3);
    }
    frames.push_back(std::move(fr->positions));
  }
  EXPECT_EQ(frames.size(), plan->frames);
  EXPECT_TRUE(saw_blend || plan->steps.size() == plan->frames - 1);
  EXPECT_THAT(stream->Next().status(), StatusIs(StatusCode::kOutOfRange));
  // SkipTo(k) then Next() gives frame k exactly.
  auto again = MotionStream::Create(f.ds, f.g, f.idx, *ctx, *plan);
  ASSERT_TRUE(again.ok());
  const std::uint32_t k = plan->frames / 2;
  ASSERT_TRUE(again->SkipTo(k).ok());
  auto fk = again->Next();
  ASSERT_TRUE(fk.ok());
  EXPECT_EQ((fk->positions - frames[k]).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_FALSE(again->SkipTo(k - 1).ok());
}

TEST(SynthCli, WritesFramesReportAndPicture) {
  const auto& f = BuiltinFixture::Get();
  const auto dir = testing::ScratchDir();
  ASSERT_TRUE(WriteGraphFile(f.g, dir / "g.esg").ok());
  std::ofstream(dir / "path.json") << R"({"points": [[0, 0, 0], [0, 0, 4], [2, 0, 7]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4, "to_m": 8}]})";
  const std::string cmd = testing::CliBinary().string() + " synth " + (dir / "g.esg").string() +
                          " --dataset builtin --path " + (dir / "path.json").string() + " --out " +
                          (dir / "out").string() + " --format ply > " + (dir / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << *ReadFileText(dir / "log.txt");
  auto report = nlohmann::json::parse(*ReadFileText(dir / "out/report.json"));
  for (const char* key : {"frames", "cost", "path_error_mean_m", "path_error_max_m", "path_remaining_m", "optimal",
                          "search_ms", "segments"})
    EXPECT_TRUE(report.contains(key)) << key;
  EXPECT_EQ(report["path_remaining_m"], 0.0) << "the plan reaches the path's end";
  const std::uint32_t frames = report["frames"];
  EXPECT_GT(frames, 100u);
  std::uint32_t sum = 0;
  for (const auto& s : report["segments"]) {
    for (const char* key : {"kind", "label", "first_frame", "frames"}) EXPECT_TRUE(s.contains(key)) << key;
    EXPECT_TRUE(s["kind"] == "original" || s["kind"] == "transition");
    sum += s["frames"].get<std::uint32_t>();
  }
  EXPECT_EQ(sum, frames);
  EXPECT_TRUE(std::filesystem::exists(dir / "out/trajectory.svg"));
  char name[32];
  std::snprintf(name, sizeof name, "frame_%05u.ply", frames - 1);
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / name));
  // A missing path file and a malformed one fail with exit code 1 and a message naming the problem.
  const std::string bad = testing::CliBinary().string() + " synth " + (dir / "g.esg").string() +
                          " --dataset builtin --path " + (dir / "nope.json").string() + " --out " +
                          (dir / "out2").string() + " > " + (dir / "log2.txt").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 1);
  EXPECT_NE(ReadFileText(dir / "log2.txt")->find("nope.json"), std::string::npos);
}

}  // namespace
}  // namespace essgraph

namespace essgraph {
namespace {

TEST(MotionStreamTest, TransitionFramesInTargetCoordinatesPlaceToTheStreamFrames) {
  const auto& f = BuiltinFixture::Get();
  auto path = ParsePathJson(R"({"points": [[0,0,0],[0,0,3],[2,0,6]], "behaviours": [{"label": "walk"}]})");
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(f.ds, f.g, f.idx, *path);
  ASSERT_TRUE(plan.ok());
  auto ctx = InterpolationContext::Create(f.ds.topology, f.ds.clips[0].frame(0));
  ASSERT_TRUE(ctx.ok());
  auto stream = MotionStream::Create(f.ds, f.g, f.idx, *ctx, *plan);
  ASSERT_TRUE(stream.ok());
  int checked = 0;
  while (!stream->done()) {
    auto fr = stream->Next();
    ASSERT_TRUE(fr.ok());
    if (!fr->blended) continue;
    auto local = TransitionFrameLocal(f.ds, f.g, f.idx, *ctx, static_cast<std::size_t>(fr->edge), fr->step);
    ASSERT_TRUE(local.ok()) << local.status().ToString();
    const FramePositions placed = PlaceFrame(FrameView(local->data(), local->rows(), 3), fr->placement);
    // Same blend up to float rounding of the placement (sub-millimetre).
    EXPECT_LT((placed - fr->positions).cwiseAbs().maxCoeff(), 2e-4f) << "edge " << fr->edge << " step " << fr->step;
    ++checked;
  }
  EXPECT_GT(checked, 0) << "the plan has transitions";
}

}  // namespace
}  // namespace essgraph

#include "essgraph/data/mesh_io.h"

namespace essgraph {
namespace {

TEST(Constraints, AMeshPoseIsMatchedToItsNearestFrame) {
  const auto& f = BuiltinFixture::Get();
  const auto dir = testing::ScratchDir();
  // Frame 333 moved on the floor and turned: the pose distance ignores that, so it still matches 333.
  FramePositions p = PlaceFrame(f.ds.frame(FrameId(333)), FloorMotion::FromYaw(0.8, Eigen::Vector2d(3, -2)));
  ASSERT_TRUE(WriteMeshFile(dir / "pose.obj", f.ds.topology, FrameView(p.data(), p.rows(), 3), MeshFormat::kObj).ok());
  std::ofstream(dir / "poses.json") << R"({"poses": [{"frame": 20, "time_s": 0}, {"mesh": "pose.obj", "time_s": 3}]})";
  auto pc = ParsePosesJson(*ReadFileText(dir / "poses.json"));
  ASSERT_TRUE(pc.ok());
  ASSERT_TRUE(ResolvePoses(*pc, f.ds, dir.string()).ok());
  EXPECT_EQ(pc->poses[1].frame, 333);
  // A mesh of another topology is refused with a clear error.
  Topology other = f.ds.topology;
  other.triangles.pop_back();
  ASSERT_TRUE(WriteMeshFile(dir / "bad.obj", other, FrameView(p.data(), p.rows(), 3), MeshFormat::kObj).ok());
  std::ofstream(dir / "bad.json") << R"({"poses": [{"mesh": "bad.obj", "time_s": 1}]})";
  auto bad = ParsePosesJson(*ReadFileText(dir / "bad.json"));
  ASSERT_TRUE(bad.ok());
  const Status st = ResolvePoses(*bad, f.ds, dir.string());
  EXPECT_THAT(st, StatusIs(StatusCode::kInvalidArgument));
  EXPECT_TRUE(Has(st, "topology")) << st.ToString();
}

}  // namespace
}  // namespace essgraph
