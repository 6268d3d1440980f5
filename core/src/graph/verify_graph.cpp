#include "essgraph/graph/verify_graph.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

#include "util/parallel.h"

namespace essgraph {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Array-based Dijkstra from `source` over n nodes: each round settles the closest unsettled node (a
/// linear scan) and calls relax(u, dist_u) to lower out[] through u's edges. O(N^2) plus the edges.
template <class Relax>
void ArrayDijkstra(std::uint32_t n, std::uint32_t source, std::vector<double>& out, std::vector<std::uint8_t>& settled,
                   Relax&& relax) {
  out.assign(n, kInf);
  settled.assign(n, 0);
  out[source] = 0;
  for (;;) {
    std::uint32_t u = n;
    double best = kInf;
    for (std::uint32_t v = 0; v < n; ++v)
      if (!settled[v] && out[v] < best) best = out[v], u = v;
    if (u == n) return;
    settled[u] = 1;
    relax(u, best);
  }
}

bool Agree(double a, double b, double tolerance) {
  if (std::isinf(a) || std::isinf(b)) return std::isinf(a) && std::isinf(b);
  return std::abs(a - b) <= tolerance * std::max(std::abs(a), std::abs(b));
}

}  // namespace

void DenseDijkstra(const SquareMatrix& cost, std::uint32_t source, std::vector<double>& out) {
  std::vector<std::uint8_t> settled;
  ArrayDijkstra(cost.n, source, out, settled, [&](std::uint32_t u, double du) {
    const float* row = cost.row(u);
    for (std::uint32_t v = 0; v < cost.n; ++v)
      if (v != u && du + row[v] < out[v]) out[v] = du + row[v];
  });
}

StatusOr<VerifyReport> VerifyShortestDistances(const SquareMatrix& cost, const std::vector<GraphEdge>& essential,
                                               const SquareMatrix& stored_dist, const VerifyOptions& opt) {
  const std::uint32_t n = cost.n;
  if (stored_dist.n != n)
    return InvalidArgumentError("stored distances are " + std::to_string(stored_dist.n) + " x " +
                                std::to_string(stored_dist.n) + ", the costs " + std::to_string(n) + " x " +
                                std::to_string(n));
  // The essential edges by source (CSR), weighted by the costs given, not by what the edges store.
  std::vector<std::uint32_t> begin(n + 1, 0), target(essential.size());
  for (const GraphEdge& e : essential) {
    if (e.u >= n || e.v >= n)
      return InvalidArgumentError("essential edge " + std::to_string(e.u) + " -> " + std::to_string(e.v) +
                                  " is outside the " + std::to_string(n) + " nodes");
    ++begin[e.u + 1];
  }
  for (std::uint32_t u = 0; u < n; ++u) begin[u + 1] += begin[u];
  {
    std::vector<std::uint32_t> fill(begin.begin(), begin.end() - 1);
    for (const GraphEdge& e : essential) target[fill[e.u]++] = e.v;
  }

  std::atomic<std::uint32_t> next_source{0}, done{0};
  std::atomic<bool> cancelled{false};
  std::mutex merge;
  VerifyReport report;
  report.pairs = n > 1 ? std::uint64_t(n) * (n - 1) : 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto work = [&](unsigned) {
    VerifyReport local;
    std::vector<double> ref, ess;
    std::vector<std::uint8_t> settled;
    for (std::uint32_t s; (s = next_source++) < n;) {
      if (opt.cancel && opt.cancel->load()) {
        cancelled = true;
        break;
      }
      DenseDijkstra(cost, s, ref);
      ArrayDijkstra(n, s, ess, settled, [&](std::uint32_t u, double du) {
        for (std::uint32_t k = begin[u]; k < begin[u + 1]; ++k) {
          const std::uint32_t v = target[k];
          if (du + cost(u, v) < ess[v]) ess[v] = du + cost(u, v);
        }
      });
      const float* stored = stored_dist.row(s);
      for (std::uint32_t v = 0; v < n; ++v) {
        if (v == s) continue;
        const double r = ref[v], st = stored[v], es = ess[v];
        local.unreachable_pairs += std::isinf(r);
        if (!Agree(r, st, opt.tolerance) || !Agree(r, es, opt.tolerance)) {
          if (++local.mismatches <= opt.max_listed) local.listed.push_back({s, v, r, st, es});
        }
        if (std::isfinite(r) && std::isfinite(st) && std::isfinite(es))
          local.max_relative_error = std::max({local.max_relative_error, std::abs(r - st) / r, std::abs(r - es) / r});
      }
      ++done;
    }
    const std::lock_guard<std::mutex> lock(merge);
    report.mismatches += local.mismatches;
    report.unreachable_pairs += local.unreachable_pairs;
    report.max_relative_error = std::max(report.max_relative_error, local.max_relative_error);
    report.listed.insert(report.listed.end(), local.listed.begin(), local.listed.end());
  };
  std::function<void()> tick;
  if (opt.progress)
    tick = [&] {
      opt.progress(done.load(), n, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    };
  RunOnThreads(WorkerCount(opt.threads, n), work, tick);
  if (cancelled) return CancelledError("graph verification cancelled");
  if (opt.progress) tick();
  // Each worker takes sources in increasing order and lists its own first mismatches, so the first
  // max_listed overall are among them.
  std::sort(report.listed.begin(), report.listed.end(), [](const DistanceMismatch& a, const DistanceMismatch& b) {
    return std::pair(a.u, a.v) < std::pair(b.u, b.v);
  });
  if (report.listed.size() > opt.max_listed) report.listed.resize(opt.max_listed);
  return report;
}

StatusOr<VerifyReport> VerifyBuiltGraph(const BuiltGraph& g, const Dataset& ds, const VerifyGraphOptions& opt) {
  GraphBuildOptions bo;
  bo.threads = opt.threads;
  bo.cancel = opt.cancel;
  bo.progress = opt.progress;
  ESSGRAPH_ASSIGN_OR_RETURN(const SquareMatrix d, ComputeFullDistances(ds, bo));
  TransitionOptions to;
  to.l_min = g.params.l_min;
  to.l_max = g.params.l_max;
  to.alpha = g.params.alpha_relative * MedianDistance(d);
  to.threads = opt.threads;
  to.progress = StageProgress(opt.progress, "transitions");
  to.cancel = opt.cancel;
  ESSGRAPH_ASSIGN_OR_RETURN(const TransitionCosts costs, ComputeTransitionCosts(d, FrameLayout::Of(ds), to));
  VerifyOptions vo;
  vo.tolerance = opt.tolerance;
  vo.threads = opt.threads;
  vo.max_listed = opt.max_listed;
  vo.progress = StageProgress(opt.progress, "verify");
  vo.cancel = opt.cancel;
  return VerifyShortestDistances(costs.cost, g.graph.edges, g.graph.dist, vo);
}

}  // namespace essgraph
