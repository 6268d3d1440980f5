// The innermost loop of essgraph: the pose distance d(a, b) and the N x N distance matrix.
// Measures, on a deterministic 9 800-triangle deformed cylinder built in code (and on the crane capture,
// 20 000 triangles, if extracted):
//   fast PoseDistance (double and float32 features)  vs  PoseDistanceReference (3x3 SVD polar)
//   per-frame feature computation
//   the full distance matrix of 200 frames with 1 and 2 threads (and of the 175 crane frames)
// Counters: pairs/s, and items/s = triangle-pairs/s (per core for the single-threaded ones).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "essgraph/data/dataset_loader.h"
#include "essgraph/metric/distance_matrix.h"
#include "essgraph/metric/pose_distance.h"

namespace {

using namespace essgraph;
namespace fs = std::filesystem;

constexpr int kRings = 50, kSegments = 100;  // (kRings - 1) * kSegments * 2 = 9800 triangles

/// An open cylinder (radius 0.15 m, height 1.7 m) with `frames` smooth random deformations: bend, twist,
/// travelling radial bulges, and a walk on the floor. Deterministic (fixed seed).
Dataset CylinderDataset(std::uint32_t frames) {
  Dataset ds;
  ds.name = "cylinder";
  ds.topology.num_vertices = kRings * kSegments;
  for (int r = 0; r + 1 < kRings; ++r)
    for (int s = 0; s < kSegments; ++s) {
      const std::uint32_t a = r * kSegments + s, b = r * kSegments + (s + 1) % kSegments;
      const std::uint32_t c = a + kSegments, d = b + kSegments;
      ds.topology.triangles.push_back({a, b, d});
      ds.topology.triangles.push_back({a, d, c});
    }
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> uni(-1, 1);
  Clip clip;
  clip.name = "wobble";
  clip.num_vertices = ds.topology.num_vertices;
  const double p1 = uni(rng), p2 = uni(rng), p3 = uni(rng);
  for (std::uint32_t f = 0; f < frames; ++f) {
    const double t = 0.1 * f;
    const double bend = 0.5 * std::sin(t + p1) + 0.1 * uni(rng), twist = 0.8 * std::sin(0.7 * t + p2);
    const double bulge = 0.2 * std::sin(1.3 * t + p3);
    const Eigen::Matrix3d floor_turn = Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitY()).toRotationMatrix();
    FramePositions p(ds.topology.num_vertices, 3);
    for (int r = 0; r < kRings; ++r) {
      const double h = 1.7 * r / (kRings - 1);
      for (int s = 0; s < kSegments; ++s) {
        const double phi = 2 * M_PI * s / kSegments + twist * h;
        const double radius = 0.15 * (1 + bulge * std::sin(4 * h - 2 * t) * std::cos(3 * phi));
        Eigen::Vector3d v(radius * std::cos(phi), h, radius * std::sin(phi));
        v = Eigen::AngleAxisd(bend * h / 1.7, Eigen::Vector3d::UnitZ()) * v;  // bend sideways
        v = floor_turn * v + Eigen::Vector3d(0.3 * t, 0, 0.05 * t);
        p.row(r * kSegments + s) = v.cast<float>().transpose();
      }
    }
    clip.append_frame(p);
  }
  ds.clips.push_back(std::move(clip));
  return ds;
}

const Dataset& Cylinder() {
  static const Dataset ds = CylinderDataset(200);
  return ds;
}

const Dataset* Crane() {
  static const StatusOr<Dataset> ds = [] {
    const char* p = std::getenv("ESSGRAPH_TEST_DATA");
    return LoadDataset((fs::path(p ? p : ESSGRAPH_TEST_DATA_DEFAULT) / "crane").string());
  }();
  return ds.ok() ? &*ds : nullptr;
}

const Dataset* Pick(int which) { return which == 0 ? &Cylinder() : Crane(); }
const char* kNoCrane = "crane frames not found; run ctest once to extract them";

template <class Scalar>
void BM_PoseDistanceFast(benchmark::State& state) {
  const Dataset* ds = Pick(int(state.range(0)));
  if (!ds) return state.SkipWithError(kNoCrane);
  const auto w = VertexAreaWeights(ds->topology, ds->frame(FrameId(0)));
  std::vector<BasicPoseFeatures<Scalar>> f;
  for (std::uint32_t i = 0; i < 8; ++i)
    f.push_back(ComputeBasicPoseFeatures<Scalar>(ds->topology, ds->frame(FrameId(i * ds->num_frames() / 8)), w));
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(PoseDistance(f[k % 8], f[(k + 3) % 8]));
    ++k;
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * ds->topology.num_triangles());
  state.counters["pairs/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["triangles"] = ds->topology.num_triangles();
}

void BM_PoseDistanceReference(benchmark::State& state) {
  const Dataset* ds = Pick(int(state.range(0)));
  if (!ds) return state.SkipWithError(kNoCrane);
  const auto w = VertexAreaWeights(ds->topology, ds->frame(FrameId(0)));
  std::size_t k = 0;
  const std::uint32_t n = ds->num_frames();
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        PoseDistanceReference(ds->topology, ds->frame(FrameId(k % n)), ds->frame(FrameId((k + 37) % n)), w));
    ++k;
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * ds->topology.num_triangles());
  state.counters["pairs/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}

template <class Scalar>
void BM_PoseFeatures(benchmark::State& state) {
  const Dataset* ds = Pick(int(state.range(0)));
  if (!ds) return state.SkipWithError(kNoCrane);
  const auto w = VertexAreaWeights(ds->topology, ds->frame(FrameId(0)));
  BasicPoseFeatures<Scalar> f;
  std::uint32_t k = 0;
  for (auto _ : state) {
    ComputePoseFeaturesInto(ds->topology, ds->frame(FrameId(k++ % ds->num_frames())), w, f);
    benchmark::DoNotOptimize(f.triangles.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * ds->topology.num_triangles());
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["bytes/frame"] = double(f.bytes());
}

// The batched kernel on a tile of 16 x 16 distinct frames (256 pairs per iteration, as the distance matrix
// calls it). range(0): dataset; range(1): kernel (PoseKernel: 2 portable, 3 AVX2, 4 AVX-512).
void BM_PoseKernelTile(benchmark::State& state) {
  const Dataset* ds = Pick(int(state.range(0)));
  if (!ds) return state.SkipWithError(kNoCrane);
  const auto kernel = static_cast<PoseKernel>(state.range(1));
  if (!PoseKernelAvailable(kernel)) return state.SkipWithError("this CPU does not have the instruction set");
  const auto w = VertexAreaWeights(ds->topology, ds->frame(FrameId(0)));
  const auto scales = KernelTriangleScales(ds->topology, ds->frame(FrameId(0)));
  std::vector<KernelPoseFeatures> f(32);
  std::vector<const KernelPoseFeatures*> rows, cols;
  for (std::uint32_t i = 0; i < 32; ++i) {
    ComputeKernelPoseFeaturesInto(ds->topology, ds->frame(FrameId(i * ds->num_frames() / 32)), w, scales, f[i]);
    (i % 2 ? cols : rows).push_back(&f[i]);
  }
  std::vector<double> out(256);
  for (auto _ : state) {
    KernelPoseDistances(kernel, rows, cols, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * 256 * ds->topology.num_triangles());
  state.counters["pairs/s"] = benchmark::Counter(256.0 * double(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(PoseKernelName(kernel));
}

// range(0): dataset (0 cylinder 200 frames, 1 crane 175 frames); range(1): threads; range(2): feature
// budget in MB (0: the default, all features resident; small: the blocked mode); range(3): PoseKernel (0
// auto: the widest the CPU runs; 1 scalar: the per-pair path, float features).
void BM_DistanceMatrix(benchmark::State& state) {
  const Dataset* ds = Pick(int(state.range(0)));
  if (!ds) return state.SkipWithError(kNoCrane);
  DistanceMatrixOptions opt;
  opt.threads = unsigned(state.range(1));
  opt.kernel = static_cast<PoseKernel>(state.range(3));
  if (state.range(2) > 0) opt.max_feature_bytes = std::size_t(state.range(2)) << 20;
  DistanceMatrixStats stats;
  for (auto _ : state) {
    auto m = ComputeDistanceMatrix(*ds, opt, &stats);
    if (!m.ok()) return state.SkipWithError(m.status().ToString().c_str());
    benchmark::DoNotOptimize(m->packed().data());
  }
  const double pairs = double(stats.pairs) * double(state.iterations());
  state.counters["pairs/s"] = benchmark::Counter(pairs, benchmark::Counter::kIsRate);
  state.counters["Mtripairs/s"] =
      benchmark::Counter(pairs * ds->topology.num_triangles() * 1e-6, benchmark::Counter::kIsRate);
  state.counters["frames"] = ds->num_frames();
  state.counters["feature_MB"] = double(stats.feature_bytes) * 1e-6;
  state.counters["feature_s"] = stats.feature_seconds;
  state.counters["block"] = stats.block_frames;
  state.SetLabel(PoseKernelName(stats.kernel));
}

}  // namespace

BENCHMARK(BM_PoseDistanceFast<double>)
    ->Name("BM_PoseDistanceFast/double")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(1.0);
BENCHMARK(BM_PoseDistanceFast<float>)
    ->Name("BM_PoseDistanceFast/float")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(1.0);
BENCHMARK(BM_PoseKernelTile)
    ->ArgNames({"crane", "kernel"})
    ->ArgsProduct({{0, 1}, {int(PoseKernel::kPortable), int(PoseKernel::kAvx2), int(PoseKernel::kAvx512)}})
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(1.0);
BENCHMARK(BM_PoseDistanceReference)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PoseFeatures<double>)
    ->Name("BM_PoseFeatures/double")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(0.5);
BENCHMARK(BM_PoseFeatures<float>)
    ->Name("BM_PoseFeatures/float")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(0.5);
BENCHMARK(BM_DistanceMatrix)
    ->ArgNames({"crane", "threads", "budget_MB", "kernel"})
    ->Args({0, 1, 0, 1})
    ->Args({0, 1, 0, 0})
    ->Args({0, 2, 0, 1})
    ->Args({0, 2, 0, 0})
    ->Args({0, 2, 30, 0})
    ->Args({1, 2, 0, 1})
    ->Args({1, 2, 0, 0})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);
BENCHMARK_MAIN();
