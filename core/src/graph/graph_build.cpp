#include "essgraph/graph/graph_build.h"

#include <algorithm>
#include <chrono>

namespace essgraph {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

ProgressFn StageProgress(const StageProgressFn& fn, const char* stage) {
  if (!fn) return {};
  return [fn, stage](std::uint64_t done, std::uint64_t total, double el) { fn(stage, done, total, el); };
}

double MedianDistance(const SquareMatrix& d) {
  std::vector<float> all;
  all.reserve(std::size_t(d.n) * (d.n - (d.n > 0)) / 2);
  for (std::uint32_t u = 0; u < d.n; ++u)
    for (std::uint32_t v = u + 1; v < d.n; ++v) all.push_back(d(u, v));
  if (all.empty()) return 0;
  std::nth_element(all.begin(), all.begin() + all.size() / 2, all.end());
  return all[all.size() / 2];
}

StatusOr<BuiltGraph> BuildGraphFromDistances(const SquareMatrix& d, const FrameLayout& layout,
                                             const GraphBuildOptions& opt) {
  if (!(opt.params.alpha_relative > 0) || !std::isfinite(opt.params.alpha_relative))
    return InvalidArgumentError("alpha must be positive, got " + std::to_string(opt.params.alpha_relative));
  BuiltGraph g;
  g.params = opt.params;
  g.clip_frames = layout.clip_frames;
  g.params.distance_scale = MedianDistance(d);
  if (!(g.params.distance_scale > 0))
    return InvalidArgumentError("all frames are identical (median pose distance 0): nothing to build a graph from");
  g.params.alpha = g.params.alpha_relative * g.params.distance_scale;

  const auto t1 = Clock::now();
  TransitionOptions to;
  to.l_min = opt.params.l_min;
  to.l_max = opt.params.l_max;
  to.alpha = g.params.alpha;
  to.threads = opt.threads;
  to.progress = StageProgress(opt.progress, "transitions");
  to.cancel = opt.cancel;
  ESSGRAPH_ASSIGN_OR_RETURN(TransitionCosts costs, ComputeTransitionCosts(d, layout, to));
  g.transition_seconds = Since(t1);

  EssentialGraphOptions eo;
  eo.method = opt.method;
  eo.threads = opt.threads;
  eo.progress = StageProgress(opt.progress, "essential_graph");
  eo.cancel = opt.cancel;
  ESSGRAPH_ASSIGN_OR_RETURN(g.graph, BuildEssentialGraph(costs.cost, eo));

  // Per-edge details and warps: synthesis replays them.
  const std::uint32_t n = d.n;
  g.details.reserve(g.graph.edges.size());
  for (const GraphEdge& e : g.graph.edges) {
    EdgeDetail det;
    det.kind = costs.kind_of(e.u, e.v);
    if (det.kind == EdgeKind::kTransition) {
      const std::size_t k = std::size_t(e.u) * n + e.v;
      det.l_src = costs.l_src[k];
      det.l_dst = costs.l_dst[k];
      det.warp_begin = static_cast<std::uint32_t>(g.warp.size());
      const std::uint32_t j0 = e.v + 1 - det.l_dst;
      for (const WarpStep& s : TransitionWarp(d, costs, e.u, e.v))
        g.warp.push_back({static_cast<std::uint8_t>(s.src - e.u), static_cast<std::uint8_t>(s.dst - j0)});
      det.warp_len = static_cast<std::uint32_t>(g.warp.size()) - det.warp_begin;
    }
    g.details.push_back(det);
  }
  g.stats = ComputeGraphStats(n, g.graph.edges, g.graph.dist, &costs);
  g.stats.build_seconds = g.graph.build_seconds;

  if (opt.baseline) {
    const auto t3 = Clock::now();
    if (opt.progress) opt.progress("baseline", 0, 1, 0);
    const MotionGraph mg = BuildMotionGraph(costs, layout, opt.baseline_options);
    g.baseline = mg.stats;
    double ratio = 0, essential_sum = 0;
    for (std::size_t k = 0; k < mg.dist.v.size(); ++k) {
      if (k / n == k % n || !(mg.dist.v[k] < kInfCost)) continue;
      ++g.baseline_common_pairs;
      ratio += double(mg.dist.v[k]) / g.graph.dist.v[k];
      essential_sum += g.graph.dist.v[k];
    }
    g.baseline_cost_ratio = g.baseline_common_pairs ? ratio / g.baseline_common_pairs : 0;
    g.baseline_essential_mean_cost = g.baseline_common_pairs ? essential_sum / g.baseline_common_pairs : 0;
    g.baseline_seconds = Since(t3);
    if (opt.progress) opt.progress("baseline", 1, 1, g.baseline_seconds);
  }
  return g;
}

}  // namespace essgraph

#include "essgraph/metric/distance_matrix.h"

namespace essgraph {

StatusOr<SquareMatrix> ComputeFullDistances(const Dataset& ds, const GraphBuildOptions& opt) {
  ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(ds));
  if (ds.num_frames() < 2)
    return InvalidArgumentError("a graph needs at least 2 frames, dataset '" + ds.name + "' has " +
                                std::to_string(ds.num_frames()));
  DistanceMatrix computed;
  if (opt.distances == nullptr) {
    DistanceMatrixOptions dopt;
    dopt.threads = opt.threads > 0 ? static_cast<unsigned>(opt.threads) : 0;
    dopt.cancel = opt.cancel;
    if (opt.progress)
      dopt.progress = [&opt](std::uint64_t done, std::uint64_t total, double el) {
        opt.progress("distances", done, total, el);
      };
    ESSGRAPH_ASSIGN_OR_RETURN(computed, ComputeDistanceMatrix(ds, dopt));
  } else if (opt.distances->size() != ds.num_frames()) {
    return InvalidArgumentError("the given distances are of " + std::to_string(opt.distances->size()) +
                                " frames, dataset '" + ds.name + "' has " + std::to_string(ds.num_frames()));
  }
  const DistanceMatrix& packed = opt.distances ? *opt.distances : computed;
  // Transition DTW reads rows of d many times: expand to a full square matrix (4 N^2 bytes).
  const std::uint32_t n = packed.size();
  SquareMatrix d(n, 0);
  for (std::uint32_t u = 0; u < n; ++u)
    for (std::uint32_t v = u + 1; v < n; ++v) d(u, v) = d(v, u) = packed(u, v);
  return d;
}

StatusOr<BuiltGraph> BuildGraph(const Dataset& ds, const GraphBuildOptions& opt) {
  const auto t0 = Clock::now();
  ESSGRAPH_ASSIGN_OR_RETURN(const SquareMatrix d, ComputeFullDistances(ds, opt));
  const double distance_seconds = Since(t0);
  ESSGRAPH_ASSIGN_OR_RETURN(BuiltGraph g, BuildGraphFromDistances(d, FrameLayout::Of(ds), opt));
  g.dataset_name = ds.name;
  g.dataset_hash = DatasetContentHash(ds);
  g.distance_seconds = distance_seconds;
  return g;
}

}  // namespace essgraph
