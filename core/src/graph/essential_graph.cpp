#include "essgraph/graph/essential_graph.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <queue>

#include "util/parallel.h"

namespace essgraph {

const char* ApspMethodName(ApspMethod m) {
  switch (m) {
    case ApspMethod::kAuto:
      return "auto";
    case ApspMethod::kHiddenPaths:
      return "hidden_paths";
    case ApspMethod::kDense:
      return "dense";
  }
  return "?";
}

void EssentialGraph::IndexEdges() {
  out_begin.assign(n + 1, 0);
  for (const GraphEdge& e : edges) ++out_begin[e.u + 1];
  for (std::uint32_t u = 0; u < n; ++u) out_begin[u + 1] += out_begin[u];
}

std::vector<std::uint32_t> EssentialGraph::ShortestPath(std::uint32_t u, std::uint32_t v) const {
  std::vector<std::uint32_t> path{u};
  if (u == v) return path;
  if (next_hop(u, v) == kNoNode) return {};
  while (u != v) {
    u = next_hop(u, v);
    path.push_back(u);
    if (path.size() > n) return {};  // corrupt next-hop data; never loop forever
  }
  return path;
}

namespace {

using Clock = std::chrono::steady_clock;

struct Candidate {
  float d;
  std::uint32_t s, t;
  std::uint32_t via;  ///< last node before t on the path (s for a direct edge)
  bool direct;
  // Min-heap order, deterministic on ties.
  bool operator>(const Candidate& o) const {
    if (d != o.d) return d > o.d;
    if (s != o.s) return s > o.s;
    if (t != o.t) return t > o.t;
    return via > o.via;
  }
};

/// Returns false when the essential fraction crossed `switch_edges` (caller falls back to dense).
StatusOr<bool> HiddenPaths(const SquareMatrix& cost, std::uint64_t switch_edges, const EssentialGraphOptions& opt,
                           EssentialGraph& g) {
  const std::uint32_t n = cost.n;
  const std::size_t nn = std::size_t(n) * n;
  g.dist = SquareMatrix(n, kInfCost);
  g.next.assign(nn, kNoNode);
  std::vector<std::uint8_t> settled(nn, 0);
  std::vector<std::vector<std::uint32_t>> ess_out(n), settled_in(n);
  // Each row's direct edges, sorted by cost: they enter the queue one at a time.
  std::vector<std::vector<std::uint32_t>> order(n);
  std::vector<std::uint32_t> cursor(n, 0);
  for (std::uint32_t s = 0; s < n; ++s) {
    auto& o = order[s];
    const float* row = cost.row(s);
    for (std::uint32_t t = 0; t < n; ++t)
      if (t != s && row[t] < kInfCost) o.push_back(t);
    std::sort(o.begin(), o.end(),
              [&](std::uint32_t a, std::uint32_t b) { return row[a] != row[b] ? row[a] < row[b] : a < b; });
    g.dist(s, s) = 0;
    settled[std::size_t(s) * n + s] = 1;
  }
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<>> heap;
  auto push_direct = [&](std::uint32_t s) {
    auto& c = cursor[s];
    while (c < order[s].size() && settled[std::size_t(s) * n + order[s][c]]) ++c;
    if (c < order[s].size()) {
      const std::uint32_t t = order[s][c++];
      heap.push({cost(s, t), s, t, s, true});
    }
  };
  for (std::uint32_t s = 0; s < n; ++s) push_direct(s);
  // Tentative distances through essential edges (direct edges are only in the queue).
  std::vector<float> tent(nn, kInfCost);
  auto offer = [&](std::uint32_t s, std::uint32_t t, std::uint32_t via, float d) {
    const std::size_t k = std::size_t(s) * n + t;
    // Not better than what is queued already, or than the direct edge (queued lazily): drop it.
    if (settled[k] || !(d < tent[k]) || !(d < cost.v[k])) return;
    tent[k] = d;
    heap.push({d, s, t, via, false});
  };

  const std::uint64_t total = std::uint64_t(n) * (n - 1);
  std::uint64_t settled_count = 0, essential = 0;
  const auto t0 = Clock::now();
  auto last = t0;
  while (!heap.empty()) {
    const Candidate c = heap.top();
    heap.pop();
    if (c.direct) push_direct(c.s);
    const std::size_t k = std::size_t(c.s) * n + c.t;
    if (settled[k]) continue;
    settled[k] = 1;
    g.dist.v[k] = c.d;
    g.next[k] = c.via == c.s ? c.t : g.next[std::size_t(c.s) * n + c.via];
    ++settled_count;
    // The direct edge is essential when it is itself a shortest path.
    if (cost(c.s, c.t) <= c.d) {
      ess_out[c.s].push_back(c.t);
      ++essential;
      if (essential > switch_edges) return false;
      const float e = cost(c.s, c.t);
      for (std::uint32_t u : settled_in[c.s]) offer(u, c.t, c.s, g.dist(u, c.s) + e);
    }
    settled_in[c.t].push_back(c.s);
    for (std::uint32_t w : ess_out[c.t]) offer(c.s, w, c.t, c.d + cost(c.t, w));
    if ((settled_count & 0xffff) == 0) {
      if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return CancelledError("graph build cancelled");
      const auto now = Clock::now();
      if (opt.progress && now - last > std::chrono::milliseconds(500)) {
        last = now;
        opt.progress(settled_count, total, std::chrono::duration<double>(now - t0).count());
      }
    }
  }
  g.edges.clear();
  for (std::uint32_t s = 0; s < n; ++s) {
    std::sort(ess_out[s].begin(), ess_out[s].end());
    for (std::uint32_t t : ess_out[s]) g.edges.push_back({s, t, cost(s, t)});
  }
  if (opt.progress) opt.progress(total, total, std::chrono::duration<double>(Clock::now() - t0).count());
  return true;
}

Status Dense(const SquareMatrix& cost, const EssentialGraphOptions& opt, EssentialGraph& g) {
  const std::uint32_t n = cost.n;
  g.dist = cost;
  g.next.assign(std::size_t(n) * n, kNoNode);
  for (std::uint32_t u = 0; u < n; ++u) {
    for (std::uint32_t v = 0; v < n; ++v)
      if (g.dist(u, v) < kInfCost) g.next[std::size_t(u) * n + v] = v;
    g.dist(u, u) = 0;
    g.next[std::size_t(u) * n + u] = kNoNode;
  }
  ForkJoinPool pool(WorkerCount(opt.threads, n / 64 + 1));
  const auto t0 = Clock::now();
  auto last = t0;
  // Floyd-Warshall, row-parallel per pivot. Row k does not change during pivot k (dist(k, k) = 0), so
  // rows are independent. The inner loop is branch-free min-plus with a select: it vectorises.
  for (std::uint32_t k = 0; k < n; ++k) {
    const float* dk = g.dist.row(k);
    auto rows = [&](std::uint32_t lo, std::uint32_t hi) {
      for (std::uint32_t i = lo; i < hi; ++i) {
        float* di = g.dist.v.data() + std::size_t(i) * n;
        const float dik = di[k];
        if (!(dik < kInfCost) || i == k) continue;
        std::uint32_t* ni = g.next.data() + std::size_t(i) * n;
        const std::uint32_t nik = ni[k];
        for (std::uint32_t j = 0; j < n; ++j) {
          const float c = dik + dk[j];
          const bool better = c < di[j];
          di[j] = better ? c : di[j];
          ni[j] = better ? nik : ni[j];
        }
      }
    };
    pool.Run([&](unsigned w) {
      const auto [lo, hi] = PartRange(n, pool.size(), w);
      rows(static_cast<std::uint32_t>(lo), static_cast<std::uint32_t>(hi));
    });
    if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return CancelledError("graph build cancelled");
    const auto now = Clock::now();
    if (opt.progress && (now - last > std::chrono::milliseconds(500) || k + 1 == n)) {
      last = now;
      opt.progress(std::uint64_t(k + 1) * n * n, std::uint64_t(n) * n * n,
                   std::chrono::duration<double>(now - t0).count());
    }
  }
  g.edges.clear();
  for (std::uint32_t u = 0; u < n; ++u)
    for (std::uint32_t v = 0; v < n; ++v)
      if (u != v && cost(u, v) < kInfCost && cost(u, v) <= g.dist(u, v)) g.edges.push_back({u, v, cost(u, v)});
  return Status::Ok();
}

/// Fraction of edges that are essential, estimated from `samples` evenly spaced sources: array-based
/// Dijkstra (O(N^2) each) on the complete graph, counting the source's direct edges that are
/// shortest paths. Exact per sampled row, so the estimate is unbiased over rows.
double EstimateEssentialFraction(const SquareMatrix& cost, std::uint32_t samples) {
  const std::uint32_t n = cost.n;
  samples = std::min(samples, n);
  std::vector<float> d(n);
  std::vector<std::uint8_t> done(n);
  std::uint64_t essential = 0;
  for (std::uint32_t k = 0; k < samples; ++k) {
    const std::uint32_t s = static_cast<std::uint32_t>((std::uint64_t(k) * n) / samples);
    std::fill(d.begin(), d.end(), kInfCost);
    std::fill(done.begin(), done.end(), 0);
    d[s] = 0;
    for (std::uint32_t it = 0; it < n; ++it) {
      std::uint32_t u = kNoNode;
      float best = kInfCost;
      for (std::uint32_t v = 0; v < n; ++v)
        if (!done[v] && d[v] < best) best = d[v], u = v;
      if (u == kNoNode) break;
      done[u] = 1;
      const float* row = cost.row(u);
      for (std::uint32_t v = 0; v < n; ++v)
        if (v != u && best + row[v] < d[v]) d[v] = best + row[v];
    }
    for (std::uint32_t v = 0; v < n; ++v)
      if (v != s && cost(s, v) < kInfCost && cost(s, v) <= d[v]) ++essential;
  }
  return samples ? double(essential) / (double(samples) * n) : 0;
}

}  // namespace

StatusOr<EssentialGraph> BuildEssentialGraph(const SquareMatrix& cost, const EssentialGraphOptions& opt) {
  if (cost.n == 0 || cost.v.size() != std::size_t(cost.n) * cost.n)
    return InvalidArgumentError("cost matrix is empty or not square");
  for (std::size_t k = 0; k < cost.v.size(); ++k)
    if (k / cost.n != k % cost.n && !(cost.v[k] > 0))
      return InvalidArgumentError("cost matrix entry (" + std::to_string(k / cost.n) + ", " +
                                  std::to_string(k % cost.n) + ") is " + std::to_string(cost.v[k]) +
                                  "; edge costs must be > 0 (or +inf)");
  const auto t0 = Clock::now();
  EssentialGraph g;
  g.n = cost.n;
  bool done = false;
  ApspMethod method = opt.method;
  if (method == ApspMethod::kAuto) {
    // Decide up front from a sample of rows (cheap: 16 dense Dijkstra runs), so the slower method
    // never runs first; hidden paths still falls back if the estimate was far too low.
    g.estimated_fraction = EstimateEssentialFraction(cost, 16);
    if (g.estimated_fraction > opt.dense_switch_fraction) method = ApspMethod::kDense;
  }
  if (method != ApspMethod::kDense) {
    const std::uint64_t limit =
        opt.method == ApspMethod::kAuto
            ? static_cast<std::uint64_t>(2.5 * opt.dense_switch_fraction * double(cost.n) * cost.n)
            : std::uint64_t(-1);
    ESSGRAPH_ASSIGN_OR_RETURN(done, HiddenPaths(cost, limit, opt, g));
    if (done) g.method_used = ApspMethod::kHiddenPaths;
  }
  if (!done) {
    ESSGRAPH_RETURN_IF_ERROR(Dense(cost, opt, g));
    g.method_used = ApspMethod::kDense;
  }
  g.IndexEdges();
  g.build_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return g;
}

SquareMatrix AllPairsOnEdges(std::uint32_t n, const std::vector<GraphEdge>& edges) {
  std::vector<std::vector<std::pair<std::uint32_t, float>>> adj(n);
  for (const GraphEdge& e : edges) adj[e.u].push_back({e.v, e.cost});
  SquareMatrix d(n, kInfCost);
  using Item = std::pair<float, std::uint32_t>;
  for (std::uint32_t s = 0; s < n; ++s) {
    float* ds = d.v.data() + std::size_t(s) * n;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
    ds[s] = 0;
    q.push({0.f, s});
    while (!q.empty()) {
      auto [du, u] = q.top();
      q.pop();
      if (du > ds[u]) continue;
      for (auto [v, w] : adj[u])
        if (du + w < ds[v]) {
          ds[v] = du + w;
          q.push({ds[v], v});
        }
    }
  }
  return d;
}

}  // namespace essgraph
