// Synthesis (issue 4; BENCHMARKS.md "Synthesis (issue 4)"). Measures, in one run:
//   BM_StreamFrames      frames per second per core through MotionStream, original frames and transition
//                        frames of the same plan (Arg 1: 0 original, 1 transition), on the built-in
//                        character, the Bandai set and the crane capture (Arg 0, see Character below);
//   BM_PlanPath30s       PlanPath of a 30 s path (two turns, walk then run) on the 3 020-frame Bandai graph,
//                        at several budgets (Arg, ms);
//   BM_PlanBudgetSweep   16 varied versions of docs/examples/walk_then_run.json on the built-in character,
//                        planned at each budget (Arg, ms), 3 passes: means over the 48 plans;
//   BM_PlanBandaiSweep   12 random 4-leg paths (walk 40 %, then run) on the Bandai graph, at each budget;
//   BM_OfflineClip       a whole ~10 s clip: PlanPath + every frame through MotionStream, without files
//                        (Arg 2 = 0) or writing OBJ files (1: in the build tree, 2: in /dev/shm).
// Plan figures are counters (means over the iterations or paths): search_ms, cost, path_err_mean_m,
// path_err_max_m, path_remaining_m, label_mismatch (frames), frames, optimal (fraction of plans), expansions,
// work (frames scored: the unit of the work budget), transitions (per plan), orig_run (original frames
// between transitions, mean), lost (fraction of plans more than 1 m off on average or not reaching the
// path's end), err_mean_worst (the largest path_err_mean_m of one plan).
//
// Data. builtin: the graph of the ctest fixture build_builtin_graph (testdata/builtin_default.esg).
// crane: the frames of the fixture extract_shared_data; its graph (10-30 s) is built here on first use
// and cached as testdata/crane.esg. bandai: testdata/bandai3000.json (written by CMake from
// the clip list in bench/CMakeLists.txt), whose graph is built once by hand (about 10-25 min on 2 cores):
//   build/cli/essgraph graph build build/testdata/bandai3000.json --out build/testdata/bench3000.esg
// A benchmark whose data is missing reports the reason and is skipped. $ESSGRAPH_TEST_DATA overrides
// the testdata folder.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/interpolation.h"
#include "essgraph/synth/motion_stream.h"
#include "essgraph/synth/synthesis.h"
#include "essgraph/util/file_util.h"

namespace {

using namespace essgraph;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

fs::path TestData() {
  const char* p = std::getenv("ESSGRAPH_TEST_DATA");
  return p ? fs::path(p) : fs::path(ESSGRAPH_TEST_DATA_DEFAULT);
}

// ---- Characters: dataset + graph + synthesis index + interpolation context ----

enum CharacterId : int { kBuiltin = 0, kBandai = 1, kCrane = 2 };

struct Character {
  Dataset ds;
  BuiltGraph g;
  SynthesisIndex idx;
  std::unique_ptr<InterpolationContext> ctx;
};

struct CharacterSource {
  std::string dataset;  ///< LoadDataset spec
  fs::path graph;       ///< cached graph file (default parameters)
  bool build_here;      ///< build and cache the graph when the file is missing or stale (cheap ones only)
  std::string how;      ///< what to run when the graph is missing and not built here
};

CharacterSource SourceOf(int which) {
  const fs::path d = TestData();
  switch (which) {
    case kBuiltin:
      return {"builtin", d / "builtin_default.esg", false, "run `ctest -R build_builtin_graph` in the build tree"};
    case kBandai:
      return {(d / "bandai3000.json").string(), d / "bench3000.esg", false,
              "run `cli/essgraph graph build testdata/bandai3000.json --out testdata/bench3000.esg` in the build tree "
              "(once; 10-25 min on 2 cores)"};
    default:
      return {(d / "crane").string(), d / "crane.esg", true, "run `ctest -R extract_shared_data` in the build tree"};
  }
}

StatusOr<std::unique_ptr<Character>> LoadCharacter(const CharacterSource& src) {
  auto c = std::make_unique<Character>();
  auto ds = LoadDataset(src.dataset);
  if (!ds.ok()) return ds.status().WithContext(src.how);
  c->ds = std::move(*ds);
  LoadOrBuildOptions opt;
  opt.build_if_needed = src.build_here;
  opt.dataset_source = fs::absolute(src.dataset).string();
  auto loaded = LoadOrBuildGraph(c->ds, src.graph, opt);
  if (!loaded.ok()) return loaded.status().WithContext(src.how);
  ESSGRAPH_RETURN_IF_ERROR(loaded->write_status);
  c->g = std::move(loaded->graph);
  ESSGRAPH_ASSIGN_OR_RETURN(c->idx, BuildSynthesisIndex(c->ds, c->g));
  const Dataset& cds = c->ds;  // the rest pose: the first frame of the first clip
  ESSGRAPH_ASSIGN_OR_RETURN(InterpolationContext ctx,
                            InterpolationContext::Create(cds.topology, cds.clips[0].frame(0)));
  c->ctx = std::make_unique<InterpolationContext>(std::move(ctx));
  return c;
}

/// The character, loaded once per process; null with `error` set when its data is missing.
const Character* Get(int which, std::string* error) {
  static std::unique_ptr<Character> cache[3];
  static std::string errors[3];
  static bool tried[3] = {false, false, false};
  if (!tried[which]) {
    tried[which] = true;
    auto c = LoadCharacter(SourceOf(which));
    if (c.ok()) {
      cache[which] = std::move(*c);
    } else {
      errors[which] = c.status().ToString();
    }
  }
  *error = errors[which];
  return cache[which].get();
}

std::string Describe(const Character& c) {
  return c.ds.name + ": " + std::to_string(c.ds.num_vertices()) + " V, " +
         std::to_string(c.ds.topology.num_triangles()) + " F, " + std::to_string(c.ds.num_frames()) + " frames";
}

// ---- Requests ----

PathConstraint ParseOrDie(const std::string& text) {
  auto p = ParsePathJson(text);
  if (!p.ok()) {
    std::fprintf(stderr, "synthesis_bench: bad path: %s\n", p.status().ToString().c_str());
    std::abort();
  }
  return *p;
}

/// docs/examples/walk_then_run.json (the demo's and the load tests' request).
const PathConstraint& WalkThenRun() {
  static const PathConstraint p = [] {
    const fs::path file = fs::path(ESSGRAPH_SOURCE_DIR) / "docs/examples/walk_then_run.json";
    auto text = ReadFileText(file);
    if (!text.ok()) {
      std::fprintf(stderr, "synthesis_bench: %s\n", text.status().ToString().c_str());
      std::abort();
    }
    return ParseOrDie(*text);
  }();
  return p;
}

/// The path turned about its first point by `yaw` (p -> R_y(yaw) p, as FloorMotion) and scaled by `scale`,
/// behaviour intervals scaled with it: what `essgraph-load --vary` sends.
PathConstraint TurnedAndScaled(const PathConstraint& in, double yaw, double scale) {
  PathConstraint p = in;
  const Eigen::Vector2d o(in.points[0].x(), in.points[0].z());
  const FloorMotion turn = FloorMotion::FromYaw(yaw, Eigen::Vector2d::Zero());
  for (Eigen::Vector3d& q : p.points) {
    const Eigen::Vector2d r = o + scale * turn.rotate(Eigen::Vector2d(q.x(), q.z()) - o);
    q.x() = r.x();
    q.z() = r.y();
  }
  for (BehaviourInterval& b : p.behaviours) {
    b.from_m *= scale;
    b.to_m *= scale;
  }
  return p;
}

/// 16 varied walk-then-run paths: yaw = 2 pi u1, scale = 0.8 + 0.45 u2, u uniform in [0, 1) from a
/// fixed-seed std::mt19937.
const std::vector<PathConstraint>& VariedWalkThenRun() {
  static const std::vector<PathConstraint> paths = [] {
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<PathConstraint> v;
    for (int i = 0; i < 16; ++i) {
      const double u1 = u(rng), u2 = u(rng);
      v.push_back(TurnedAndScaled(WalkThenRun(), 2 * std::numbers::pi * u1, 0.8 + 0.45 * u2));
    }
    return v;
  }();
  return paths;
}

/// 12 random paths for the Bandai set: 4 legs of 4-9 m, each turned by up to +-75 degrees from the last,
/// walk the first 40 %, run the rest (std::mt19937(7)).
const std::vector<PathConstraint>& VariedBandai() {
  static const std::vector<PathConstraint> paths = [] {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<PathConstraint> v;
    for (int i = 0; i < 12; ++i) {
      std::string pts = "[0, 0, 0]";
      double x = 0, z = 0, yaw = 0, total = 0;
      for (int leg = 0; leg < 4; ++leg) {
        if (leg > 0) yaw += (u(rng) - 0.5) * 2 * 75 * std::numbers::pi / 180;
        const double len = 4 + 5 * u(rng);
        x += len * std::sin(yaw);
        z += len * std::cos(yaw);
        total += len;
        pts += ", [" + std::to_string(x) + ", 0, " + std::to_string(z) + "]";
      }
      const double walk = 0.4 * total;
      v.push_back(ParseOrDie("{\"points\": [" + pts +
                             "], \"behaviours\": [{\"label\": \"walk\", \"from_m\": 0, \"to_m\": " +
                             std::to_string(walk) + "}, {\"label\": \"run\", \"from_m\": " + std::to_string(walk) +
                             ", \"to_m\": " + std::to_string(total + 1) + "}]}"));
    }
    return v;
  }();
  return paths;
}

/// About 30 s on the Bandai set: walk 20 m with a right and a left turn, then run 40 m.
const PathConstraint& Bandai30s() {
  static const PathConstraint p = ParseOrDie(R"({"points": [[0, 0, 0], [0, 0, 8], [5, 0, 13], [5, 0, 21], [5, 0, 58]],
    "behaviours": [{"label": "walk", "from_m": 0, "to_m": 20}, {"label": "run", "from_m": 20, "to_m": 61}]})");
  return p;
}

/// About 10 s on the built-in character: walk 6.6 m with a bend, then run 14 m.
const PathConstraint& Builtin10s() {
  static const PathConstraint p = ParseOrDie(R"({"points": [[0, 0, 0], [0, 0, 3], [2, 0, 6], [2, 0, 20]],
    "behaviours": [{"label": "walk", "from_m": 0, "to_m": 6.6}, {"label": "run", "from_m": 6.6, "to_m": 20.7}]})");
  return p;
}

/// About 10 s on the Bandai set: walk 8 m with a turn, then run 20 m.
const PathConstraint& Bandai10s() {
  static const PathConstraint p = ParseOrDie(R"({"points": [[0, 0, 0], [0, 0, 4], [3, 0, 8], [3, 0, 28]],
    "behaviours": [{"label": "walk", "from_m": 0, "to_m": 8}, {"label": "run", "from_m": 8, "to_m": 29}]})");
  return p;
}

// ---- Plan figures ----

struct PlanStats {
  int n = 0;
  double search_ms = 0, search_ms_max = 0, cost = 0, err_mean = 0, err_max = 0, mismatch = 0, frames = 0, optimal = 0,
         expansions = 0, work = 0, remaining = 0, transitions = 0, original = 0, lost = 0, err_mean_worst = 0;
  void Add(const Plan& p) {
    ++n;
    for (const PlanStep& st : p.steps) (st.kind == StepKind::kTransition ? transitions : original) += 1;
    // Lost: more than 1 m off on average, or not reaching the path's end.
    lost += p.path_error_mean_m > 1.0 || p.path_remaining_m > 0.5 ? 1 : 0;
    err_mean_worst = std::max(err_mean_worst, p.path_error_mean_m);
    search_ms += p.search_ms;
    search_ms_max = std::max(search_ms_max, p.search_ms);
    cost += p.cost;
    err_mean += p.path_error_mean_m;
    err_max += p.path_error_max_m;
    remaining += p.path_remaining_m;
    mismatch += p.label_mismatch_frames;
    frames += p.frames;
    optimal += p.optimal ? 1 : 0;
    expansions += double(p.expansions);
    work += double(p.work);
  }
  void Report(benchmark::State& state) const {
    if (n == 0) return;
    auto& c = state.counters;
    c["search_ms"] = search_ms / n;
    c["search_ms_max"] = search_ms_max;
    c["cost"] = cost / n;
    c["path_err_mean_m"] = err_mean / n;
    c["path_err_max_m"] = err_max / n;
    c["label_mismatch"] = mismatch / n;
    c["frames"] = frames / n;
    c["optimal"] = optimal / n;
    c["expansions"] = expansions / n;
    c["work"] = work / n;
    c["path_remaining_m"] = remaining / n;
    c["transitions"] = transitions / n;
    c["orig_run"] = original / (transitions + n);  // mean original frames between transitions
    c["lost"] = lost / n;
    c["err_mean_worst"] = err_mean_worst;
  }
};

/// A budget as the service and `essgraph synth` give it: a work budget (expansions), wall clock as
/// the backstop (SearchOptionsForBudget).
SearchOptions Budget(double ms) { return SearchOptionsForBudget(ms); }

// ---- Frames through MotionStream ----

/// The plan streamed by BM_StreamFrames: builtin walk_then_run.json, Bandai the 30 s path (both at the
/// service's default budget, 50 ms), crane a pose plan (frames 20, 40, 30, 50, 40, 60 at 0, 1, ..., 5 s:
/// the way back needs transitions; the crane's are short, L = 4).
StatusOr<Plan> StreamPlan(int which, const Character& c) {
  if (which == kCrane) {
    PoseConstraint poses;  // back and forth: every pair needs a transition
    for (const auto& [frame, time_s] : {std::pair{20, 0.0}, {40, 1.0}, {30, 2.0}, {50, 3.0}, {40, 4.0}, {60, 5.0}})
      poses.poses.push_back({frame, "", time_s});
    poses.tolerance_s = 0.1;
    return PlanPoses(c.ds, c.g, c.idx, poses, Budget(50));
  }
  return PlanPath(c.ds, c.g, c.idx, which == kBuiltin ? WalkThenRun() : Bandai30s(), Budget(50));
}

void BM_StreamFrames(benchmark::State& state) {
  const int which = int(state.range(0));
  const bool want_blended = state.range(1) == 1;
  std::string error;
  const Character* c = Get(which, &error);
  if (!c) return state.SkipWithError(error.c_str());
  static std::unique_ptr<Plan> plans[3];
  if (!plans[which]) {
    auto p = StreamPlan(which, *c);
    if (!p.ok()) return state.SkipWithError(p.status().ToString().c_str());
    plans[which] = std::make_unique<Plan>(std::move(*p));
  }
  const Plan& plan = *plans[which];
  // What each output frame is (placements only), to synthesise only the frames of the kind measured.
  std::vector<char> blended(plan.frames, 0);
  std::uint32_t count = 0, interpolated = 0;
  {
    auto s = MotionStream::Create(c->ds, c->g, c->idx, *c->ctx, plan);
    if (!s.ok()) return state.SkipWithError(s.status().ToString().c_str());
    while (!s->done()) {
      auto f = s->Next(false);
      if (!f.ok()) return state.SkipWithError(f.status().ToString().c_str());
      blended[f->index] = f->blended;
      if (f->blended == want_blended) ++count;
      if (f->blended && f->blend_weight < 1) ++interpolated;  // the last frame of a blend is the target itself
    }
  }
  for (auto _ : state) {
    auto s = MotionStream::Create(c->ds, c->g, c->idx, *c->ctx, plan);
    for (std::uint32_t i = 0; i < plan.frames; ++i) {
      auto f = s->Next(blended[i] == want_blended);
      if (!f.ok()) return state.SkipWithError(f.status().ToString().c_str());
      benchmark::DoNotOptimize(f->positions.data());
    }
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * count);
  state.counters["frames"] = count;
  state.counters["interpolated"] = interpolated;
  state.SetLabel(Describe(*c) + (want_blended ? ", transition frames" : ", original frames"));
}

// ---- Search ----

void BM_PlanPath30s(benchmark::State& state) {
  std::string error;
  const Character* c = Get(kBandai, &error);
  if (!c) return state.SkipWithError(error.c_str());
  PlanStats stats;
  for (auto _ : state) {
    auto plan = PlanPath(c->ds, c->g, c->idx, Bandai30s(), Budget(double(state.range(0))));
    if (!plan.ok()) return state.SkipWithError(plan.status().ToString().c_str());
    stats.Add(*plan);
  }
  stats.Report(state);
  state.counters["duration_s"] = stats.frames / stats.n / c->idx.fps;
  state.SetLabel(Describe(*c));
}

/// Plans every path of `paths` on character `which` at the budget range(0), per iteration.
void PlanSweep(benchmark::State& state, int which, const std::vector<PathConstraint>& paths) {
  std::string error;
  const Character* c = Get(which, &error);
  if (!c) return state.SkipWithError(error.c_str());
  PlanStats stats;
  for (auto _ : state)
    for (const PathConstraint& path : paths) {
      auto plan = PlanPath(c->ds, c->g, c->idx, path, Budget(double(state.range(0))));
      if (!plan.ok()) return state.SkipWithError(plan.status().ToString().c_str());
      stats.Add(*plan);
    }
  stats.Report(state);
  state.SetLabel(Describe(*c) + ", " + std::to_string(paths.size()) + " paths per iteration");
}

void BM_PlanBudgetSweep(benchmark::State& state) { PlanSweep(state, kBuiltin, VariedWalkThenRun()); }
void BM_PlanBandaiSweep(benchmark::State& state) { PlanSweep(state, kBandai, VariedBandai()); }

// ---- A whole clip offline ----

void BM_OfflineClip(benchmark::State& state) {
  const int which = int(state.range(0));
  const int write = int(state.range(2));
  std::string error;
  const Character* c = Get(which, &error);
  if (!c) return state.SkipWithError(error.c_str());
  fs::path dir;
  if (write == 1) dir = TestData() / "bench_obj";
  if (write == 2) {
    if (!fs::is_directory("/dev/shm")) return state.SkipWithError("no /dev/shm");
    dir = "/dev/shm/essgraph_bench_obj";
  }
  if (write) fs::create_directories(dir);
  const PathConstraint& path = which == kBuiltin ? Builtin10s() : Bandai10s();
  double plan_ms = 0, frames_ms = 0, clip_s = 0, wall_s = 0, blended = 0;
  PlanStats stats;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto plan = PlanPath(c->ds, c->g, c->idx, path, Budget(double(state.range(1))));
    if (!plan.ok()) return state.SkipWithError(plan.status().ToString().c_str());
    stats.Add(*plan);
    const double p_ms = MsSince(t0);
    auto s = MotionStream::Create(c->ds, c->g, c->idx, *c->ctx, std::move(*plan));
    if (!s.ok()) return state.SkipWithError(s.status().ToString().c_str());
    const auto t1 = Clock::now();
    const MeshWriter writer(c->ds.topology, MeshFormat::kObj);  // as essgraph synth: no fsync per frame, one syncfs
    while (!s->done()) {
      auto f = s->Next();
      if (!f.ok()) return state.SkipWithError(f.status().ToString().c_str());
      blended += f->blended;
      if (write) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%05u.obj", f->index);
        const Status st = writer.Write(dir / name, FrameView(f->positions.data(), f->positions.rows(), 3), Sync::kNo);
        if (!st.ok()) return state.SkipWithError(st.ToString().c_str());
      }
      benchmark::DoNotOptimize(f->positions.data());
    }
    if (write) {
      const Status st = SyncFileSystem(dir);
      if (!st.ok()) return state.SkipWithError(st.ToString().c_str());
    }
    const double f_ms = MsSince(t1);
    plan_ms += p_ms;
    frames_ms += f_ms;
    wall_s += (p_ms + f_ms) / 1000;
    clip_s += s->size() / c->idx.fps;
  }
  if (write) fs::remove_all(dir);
  stats.Report(state);
  const double n = double(state.iterations());
  state.counters["plan_ms"] = plan_ms / n;
  state.counters["frames_ms"] = frames_ms / n;
  state.counters["clip_s"] = clip_s / n;
  state.counters["blended"] = blended / n;
  state.counters["x_realtime"] = clip_s / wall_s;
  state.SetLabel(Describe(*c) + (write == 0   ? ", no files"
                                 : write == 1 ? ", OBJ files (build tree)"
                                              : ", OBJ files (/dev/shm)"));
}

}  // namespace

BENCHMARK(BM_StreamFrames)
    ->ArgNames({"character", "transition"})
    ->ArgsProduct({{kBuiltin, kBandai, kCrane}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK(BM_PlanPath30s)
    ->ArgName("budget_ms")
    ->Arg(10)
    ->Arg(25)
    ->Arg(50)
    ->Arg(100)
    ->Arg(250)
    ->Arg(1000)
    ->Arg(2000)
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// Large budgets, once each: at 30 s the budget is no longer what stops the search (about 25 s here).
BENCHMARK(BM_PlanPath30s)
    ->ArgName("budget_ms")
    ->Arg(5000)
    ->Arg(10000)
    ->Arg(30000)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// 3 passes over the 16 paths: the counters are means over 48 plans (search_ms_max the max).
BENCHMARK(BM_PlanBudgetSweep)
    ->ArgName("budget_ms")
    ->Arg(10)
    ->Arg(25)
    ->Arg(50)
    ->Arg(100)
    ->Arg(250)
    ->Arg(1000)
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_PlanBandaiSweep)
    ->ArgName("budget_ms")
    ->Arg(10)
    ->Arg(25)
    ->Arg(50)
    ->Arg(100)
    ->Arg(250)
    ->Arg(1000)
    ->Arg(2000)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_OfflineClip)
    ->ArgNames({"character", "budget_ms", "write"})
    ->Args({kBuiltin, 50, 0})
    ->Args({kBuiltin, 2000, 0})
    ->Args({kBuiltin, 50, 1})
    ->Args({kBuiltin, 50, 2})
    ->Args({kBandai, 50, 0})
    ->Args({kBandai, 2000, 0})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_MAIN();
