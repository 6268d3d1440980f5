// Pose interpolation for synthesis (interpolation.h, poisson.h). Measures, in one run:
//   PoissonSolver::Create (assembly + sparse LDLT), and a constrained refactorisation (50 vertices)
//   per frame: the per-triangle geodesic part (polar / log / exp, closed form vs the 3x3 SVD reference),
//   BuildRhs, Solve (3 back-substitutions), the three together (the goal's "interpolated frame"), the
//   whole InterpolatePoses, and LinearInterpolate (baseline); the per-triangle part and the frame for each
//   implementation (scalar: the original form, portable, avx2), so that they compare within one run,
// on a closed capped tube of 10 002 vertices / 20 000 triangles built in code (Arg 0) and on the crane
// capture (10 002 vertices / 20 000 triangles, frames 0 and 120) if extracted (Arg 1).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>

#include "essgraph/data/dataset_loader.h"
#include "essgraph/synth/interpolation.h"
#include "essgraph/synth/poisson.h"

namespace {

using namespace essgraph;
namespace fs = std::filesystem;

struct Case {
  Topology topology;
  FramePositions a, b;  // reference = a
};

/// Capped tube along X (length 4 m, radius 0.5 m), `around` x `rings` + 2 cap centres; b is a twisted
/// (120 degrees) and bent (100 degrees) copy, turned by 0.5 rad about Y and moved on the floor.
Case TubeCase(std::uint32_t around = 100, std::uint32_t rings = 100) {
  Case c;
  const double length = 4.0, radius = 0.5, pi = std::numbers::pi;
  const std::uint32_t nv = around * rings + 2;
  c.topology.num_vertices = nv;
  c.a.resize(nv, 3);
  for (std::uint32_t i = 0; i < rings; ++i)
    for (std::uint32_t j = 0; j < around; ++j) {
      const double th = 2 * pi * j / around;
      c.a.row(i * around + j) << float(length * i / (rings - 1)), float(radius * std::cos(th)),
          float(radius * std::sin(th));
    }
  const std::uint32_t c0 = around * rings, c1 = c0 + 1;
  c.a.row(c0) << 0.f, 0.f, 0.f;
  c.a.row(c1) << float(length), 0.f, 0.f;
  auto id = [&](std::uint32_t i, std::uint32_t j) { return i * around + (j % around); };
  for (std::uint32_t i = 0; i + 1 < rings; ++i)
    for (std::uint32_t j = 0; j < around; ++j) {
      c.topology.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j)});
      c.topology.triangles.push_back({id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)});
    }
  for (std::uint32_t j = 0; j < around; ++j) {
    c.topology.triangles.push_back({c0, id(0, j + 1), id(0, j)});
    c.topology.triangles.push_back({c1, id(rings - 1, j), id(rings - 1, j + 1)});
  }
  c.b = c.a;
  const double twist = 120 * pi / 180, bend = 100 * pi / 180, rho = length / bend;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (Eigen::Index v = 0; v < c.b.rows(); ++v) {
    const double x = c.a(v, 0), th = twist * x / length;
    const double y = std::cos(th) * c.a(v, 1) - std::sin(th) * c.a(v, 2);
    const double z = std::sin(th) * c.a(v, 1) + std::cos(th) * c.a(v, 2);
    const double phi = x / rho;
    const Eigen::Vector3d p(rho * std::sin(phi) - y * std::sin(phi), rho * (1 - std::cos(phi)) + y * std::cos(phi), z);
    c.b.row(v) = (turn * p + Eigen::Vector3d(1.0, 0, -2.0)).cast<float>().transpose();
  }
  return c;
}

const Case* Crane() {
  static const Case* c = []() -> const Case* {
    const char* p = std::getenv("ESSGRAPH_TEST_DATA");
    auto ds = LoadDataset((fs::path(p ? p : ESSGRAPH_TEST_DATA_DEFAULT) / "crane").string());
    if (!ds.ok() || ds->clips.empty() || ds->clips[0].num_frames < 121) return nullptr;
    auto* out = new Case;
    out->topology = ds->topology;
    out->a = ds->clips[0].frame(0);
    out->b = ds->clips[0].frame(120);
    return out;
  }();
  return c;
}

const Case* Pick(int which) {
  static const Case tube = TubeCase();
  return which == 0 ? &tube : Crane();
}

FrameView View(const FramePositions& p) { return FrameView(p.data(), p.rows(), 3); }

const InterpolationContext* Context(int which) {
  static const InterpolationContext* ctx[2] = {nullptr, nullptr};
  if (!ctx[which]) {
    const Case* c = Pick(which);
    if (!c) return nullptr;
    auto r = InterpolationContext::Create(c->topology, View(c->a));
    if (!r.ok()) return nullptr;
    ctx[which] = new InterpolationContext(std::move(*r));
  }
  return ctx[which];
}

constexpr const char* kNoData = "crane frames not found (run ctest once to extract them) or context failed";

void SetLabels(benchmark::State& state, const Case& c) {
  state.SetLabel(std::to_string(c.topology.num_vertices) + " V, " + std::to_string(c.topology.num_triangles()) + " F");
}

void BM_PoissonFactorise(benchmark::State& state) {
  const Case* c = Pick(int(state.range(0)));
  if (!c) return state.SkipWithError(kNoData);
  for (auto _ : state) {
    auto s = PoissonSolver::Create(c->topology, View(c->a));
    if (!s.ok()) return state.SkipWithError(s.status().ToString().c_str());
    benchmark::DoNotOptimize(s->num_components());
  }
  SetLabels(state, *c);
}

void BM_PoissonConstrainedRefactor(benchmark::State& state) {
  const InterpolationContext* ctx = Context(int(state.range(0)));
  if (!ctx) return state.SkipWithError(kNoData);
  std::vector<std::uint32_t> vertices;
  for (std::uint32_t i = 0; i < 50; ++i) vertices.push_back(i * 37 % ctx->num_vertices());
  std::vector<double> weights(vertices.size(), 100.0);
  double bump = 0;
  for (auto _ : state) {
    weights[0] = 100.0 + (bump += 1e-6);  // a new key every time: always a fresh factorisation
    const Status st = ctx->solver.PrepareConstraints(vertices, weights);
    if (!st.ok()) return state.SkipWithError(st.ToString().c_str());
  }
  SetLabels(state, *Pick(int(state.range(0))));
}

// Arg 1: the implementation (GeodesicKernel: 1 scalar, the original form; 2 portable; 3 avx2, which runs
// as portable where the CPU lacks AVX2 + FMA; the label says what ran).
/// A case, its context, the alignment and the kernel of Arg 1 (nullptr case: the data is missing).
struct KernelRun {
  const Case* c = nullptr;
  const InterpolationContext* ctx = nullptr;
  GeodesicKernel kernel = GeodesicKernel::kAuto;
  RigidAlignment al;
};

KernelRun PrepareKernelRun(benchmark::State& state) {
  KernelRun r{Pick(int(state.range(0))), Context(int(state.range(0))), GeodesicKernel(state.range(1)), {}};
  if (!r.c || !r.ctx) {
    state.SkipWithError(kNoData);
    r.c = nullptr;
    return r;
  }
  r.al = AlignForInterpolation(*r.ctx, View(r.c->a), View(r.c->b));
  state.SetLabel(std::string(GeodesicKernelName(ResolveGeodesicKernel(r.kernel))) + ", " +
                 std::to_string(r.c->topology.num_vertices) + " V");
  return r;
}

void BM_TriangleGeodesicClosedForm(benchmark::State& state) {
  const KernelRun r = PrepareKernelRun(state);
  if (!r.c) return;
  std::vector<TriangleEdges> edges;
  for (auto _ : state) {
    InterpolateTriangleEdges(*r.ctx, View(r.c->a), View(r.c->b), r.al, 0.37, edges, r.kernel);
    benchmark::DoNotOptimize(edges.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * r.c->topology.num_triangles());
}

void BM_TriangleGeodesicReference(benchmark::State& state) {
  const Case* c = Pick(int(state.range(0)));
  const InterpolationContext* ctx = Context(int(state.range(0)));
  if (!c || !ctx) return state.SkipWithError(kNoData);
  const RigidAlignment al = AlignForInterpolation(*ctx, View(c->a), View(c->b));
  std::vector<TriangleEdges> edges;
  for (auto _ : state) {
    InterpolateTriangleEdgesReference(c->topology, View(c->a), View(c->b), al, 0.37, edges);
    benchmark::DoNotOptimize(edges.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * c->topology.num_triangles());
  SetLabels(state, *c);
}

void BM_PoissonBuildRhs(benchmark::State& state) {
  const Case* c = Pick(int(state.range(0)));
  const InterpolationContext* ctx = Context(int(state.range(0)));
  if (!c || !ctx) return state.SkipWithError(kNoData);
  std::vector<TriangleEdges> edges;
  InterpolateTriangleEdges(*ctx, View(c->a), View(c->b), AlignForInterpolation(*ctx, View(c->a), View(c->b)), 0.37,
                           edges);
  PositionsXd rhs;
  for (auto _ : state) {
    ctx->solver.BuildRhs(edges, rhs);
    benchmark::DoNotOptimize(rhs.data());
  }
  SetLabels(state, *c);
}

void BM_PoissonSolve(benchmark::State& state) {
  const Case* c = Pick(int(state.range(0)));
  const InterpolationContext* ctx = Context(int(state.range(0)));
  if (!c || !ctx) return state.SkipWithError(kNoData);
  std::vector<TriangleEdges> edges;
  InterpolateTriangleEdges(*ctx, View(c->a), View(c->b), AlignForInterpolation(*ctx, View(c->a), View(c->b)), 0.37,
                           edges);
  PositionsXd rhs, x;
  ctx->solver.BuildRhs(edges, rhs);
  for (auto _ : state) {
    ctx->solver.Solve(rhs, x);
    benchmark::DoNotOptimize(x.data());
  }
  SetLabels(state, *c);
}

// The goal's unit: one interpolated frame = per-triangle edges + BuildRhs + Solve (Arg 1: the kernel, as
// BM_TriangleGeodesicClosedForm).
void BM_InterpolatedFrame(benchmark::State& state) {
  const KernelRun r = PrepareKernelRun(state);
  if (!r.c) return;
  std::vector<TriangleEdges> edges;
  PositionsXd rhs, x;
  for (auto _ : state) {
    InterpolateTriangleEdges(*r.ctx, View(r.c->a), View(r.c->b), r.al, 0.37, edges, r.kernel);
    r.ctx->solver.BuildRhs(edges, rhs);
    r.ctx->solver.Solve(rhs, x);
    benchmark::DoNotOptimize(x.data());
  }
}

void BM_InterpolatePoses(benchmark::State& state) {
  const Case* c = Pick(int(state.range(0)));
  const InterpolationContext* ctx = Context(int(state.range(0)));
  if (!c || !ctx) return state.SkipWithError(kNoData);
  for (auto _ : state) {
    FramePositions p = InterpolatePoses(*ctx, View(c->a), View(c->b), 0.37);
    benchmark::DoNotOptimize(p.data());
  }
  SetLabels(state, *c);
}

void BM_LinearInterpolate(benchmark::State& state) {
  const Case* c = Pick(int(state.range(0)));
  const InterpolationContext* ctx = Context(int(state.range(0)));
  if (!c || !ctx) return state.SkipWithError(kNoData);
  InterpolationOptions opt;
  opt.weights = ctx->alignment_weights;
  for (auto _ : state) {
    FramePositions p = LinearInterpolate(View(c->a), View(c->b), 0.37, opt);
    benchmark::DoNotOptimize(p.data());
  }
  SetLabels(state, *c);
}

}  // namespace

BENCHMARK(BM_PoissonFactorise)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PoissonConstrainedRefactor)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_TriangleGeodesicClosedForm)->ArgsProduct({{0, 1}, {1, 2, 3}})->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_TriangleGeodesicReference)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_PoissonBuildRhs)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_PoissonSolve)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_InterpolatedFrame)->ArgsProduct({{0, 1}, {1, 2, 3}})->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_InterpolatePoses)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_LinearInterpolate)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK_MAIN();
