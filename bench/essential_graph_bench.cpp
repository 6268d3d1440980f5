// Essential-graph construction: hidden paths (McGeoch) vs dense Floyd-Warshall, on motion-like synthetic
// costs (6 cyclic clips whose frames walk around loops in a latent pose space; d = latent distance),
// across alpha. Reports the essential fraction s / N^2 as a counter, so the crossover is visible.
//   build/bench/essential_graph_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <random>

#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/transitions.h"

namespace {

using namespace essgraph;

struct Synthetic {
  FrameLayout layout;
  SquareMatrix d;
  double median = 0;
};

/// Clips of `per_clip` frames; frame t of clip c sits at phase 2 pi t / per_clip on loop c of a latent
/// space (R^8): loops share a centre plane and differ by radius, tilt and a behaviour offset.
Synthetic MakeSynthetic(std::uint32_t clips, std::uint32_t per_clip) {
  Synthetic s;
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 1);
  std::vector<std::array<double, 8>> x;
  for (std::uint32_t c = 0; c < clips; ++c) {
    s.layout.clip_first.push_back(c * per_clip);
    s.layout.clip_frames.push_back(per_clip);
    s.layout.clip_cyclic.push_back(true);
    std::array<double, 8> off{}, u{}, v{};
    for (int k = 0; k < 8; ++k) off[k] = 0.3 * g(rng), u[k] = g(rng), v[k] = g(rng);
    const double r = 1 + 0.2 * c;
    for (std::uint32_t t = 0; t < per_clip; ++t) {
      const double ph = 2 * M_PI * t / per_clip;
      std::array<double, 8> p;
      for (int k = 0; k < 8; ++k) p[k] = off[k] + r * (std::cos(ph) * u[k] + std::sin(ph) * v[k]) / 3 + 0.02 * g(rng);
      x.push_back(p);
      s.layout.clip_of.push_back(c);
    }
  }
  const std::uint32_t n = clips * per_clip;
  s.d = SquareMatrix(n, 0);
  std::vector<float> all;
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t b = 0; b < n; ++b) {
      double q = 0;
      for (int k = 0; k < 8; ++k) q += (x[a][k] - x[b][k]) * (x[a][k] - x[b][k]);
      s.d(a, b) = static_cast<float>(std::sqrt(q));
      if (a < b) all.push_back(s.d(a, b));
    }
  std::nth_element(all.begin(), all.begin() + all.size() / 2, all.end());
  s.median = all[all.size() / 2];
  return s;
}

const SquareMatrix& Costs(std::uint32_t n, int alpha_milli) {
  static std::map<std::pair<std::uint32_t, int>, SquareMatrix> cache;
  auto key = std::make_pair(n, alpha_milli);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  const Synthetic s = MakeSynthetic(6, n / 6);
  TransitionOptions o;
  o.alpha = alpha_milli / 1000.0 * s.median;
  auto t = ComputeTransitionCosts(s.d, s.layout, o);
  return cache.emplace(key, std::move(t->cost)).first->second;
}

void Run(benchmark::State& state, ApspMethod method) {
  const auto n = static_cast<std::uint32_t>(state.range(0));
  const int alpha_milli = static_cast<int>(state.range(1));
  const SquareMatrix& c = Costs(n, alpha_milli);
  EssentialGraphOptions o;
  o.method = method;
  std::size_t edges = 0;
  for (auto _ : state) {
    auto g = BuildEssentialGraph(c, o);
    edges = g->edges.size();
    benchmark::DoNotOptimize(g->dist.v.data());
  }
  state.counters["N"] = n;
  state.counters["alpha_rel"] = alpha_milli / 1000.0;
  state.counters["s_frac"] = double(edges) / (double(n) * n);
}

void BM_HiddenPaths(benchmark::State& s) { Run(s, ApspMethod::kHiddenPaths); }
void BM_Dense(benchmark::State& s) { Run(s, ApspMethod::kDense); }
void BM_Auto(benchmark::State& s) { Run(s, ApspMethod::kAuto); }

void Args(benchmark::internal::Benchmark* b) {
  for (int n : {600, 1500})
    for (int a : {5, 20, 50, 200, 500}) b->Args({n, a});
  b->Args({3000, 5});  // the size of bandai3000, sparse
}

}  // namespace

BENCHMARK(BM_HiddenPaths)->Apply(Args)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Dense)->Apply(Args)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Auto)->Apply(Args)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_MAIN();
