#include "essgraph/graph/essential_graph.h"

#include <algorithm>
#include <cassert>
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

/// A candidate shortest path s -> t of length d whose last step leaves `via` (s for the direct edge),
/// 16 bytes. Popped in the order (d, s, t, via), so that ties are broken the same way on every run.
struct Candidate {
  float d;
  std::uint32_t s, t;
  std::uint32_t via_direct;  ///< via, and in the top bit whether this is the direct edge s -> t
  static constexpr std::uint32_t kDirect = 0x80000000u;
  std::uint32_t via() const { return via_direct & ~kDirect; }
  bool direct() const { return (via_direct & kDirect) != 0; }
  /// The tie order among candidates of equal d.
  bool TieBefore(const Candidate& o) const {
    if (s != o.s) return s < o.s;
    if (t != o.t) return t < o.t;
    return via() < o.via();
  }
};

/// A monotone priority queue for candidates (a radix heap on the bits of d, which order like the values
/// for d >= 0): hidden paths pops lengths in non-decreasing order and never pushes one below the last
/// popped, so a push is O(1) and a pop O(32) amortised, against O(log size) cache misses in a binary
/// heap of N^2 entries (measured: BENCHMARKS.md, "Essential graph"). Bucket 0 holds the candidates of the
/// current length, sorted so that they leave in the tie order.
class CandidateQueue {
 public:
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  /// \pre c.d >= the last popped length (hidden paths only offers extensions of settled paths).
  void push(const Candidate& c) {
    const std::uint32_t key = Key(c);
    assert(key >= last_);
    const int b = Bucket(key);
    if (b == 0) {
      // Equal to the current length (a step too small to change d in float): keep bucket 0 in order.
      auto& b0 = buckets_[0];
      b0.insert(std::upper_bound(b0.begin(), b0.end(), c,
                                 [](const Candidate& x, const Candidate& y) { return y.TieBefore(x); }),
                c);
    } else {
      buckets_[b].push_back(c);
    }
    ++size_;
  }
  /// The least candidate. \pre !empty().
  Candidate pop() {
    if (buckets_[0].empty()) Refill();
    const Candidate c = buckets_[0].back();
    buckets_[0].pop_back();
    --size_;
    return c;
  }

 private:
  static std::uint32_t Key(const Candidate& c) { return __builtin_bit_cast(std::uint32_t, c.d); }
  int Bucket(std::uint32_t key) const { return key == last_ ? 0 : 32 - __builtin_clz(key ^ last_); }
  void Refill() {
    int b = 1;
    while (buckets_[b].empty()) ++b;
    auto& from = buckets_[b];
    std::uint32_t least = Key(from[0]);
    for (const Candidate& c : from) least = std::min(least, Key(c));
    last_ = least;
    for (const Candidate& c : from) buckets_[Bucket(Key(c))].push_back(c);
    from.clear();
    // Descending in the tie order: the least leaves first, from the back.
    std::sort(buckets_[0].begin(), buckets_[0].end(),
              [](const Candidate& x, const Candidate& y) { return y.TieBefore(x); });
  }

  std::vector<Candidate> buckets_[33];
  std::uint32_t last_ = 0;
  std::size_t size_ = 0;
};

constexpr float kSettled = -1.0f;  ///< tent[] of a settled pair

/// Returns false when the essential fraction crossed `switch_edges` (caller falls back to dense).
StatusOr<bool> HiddenPaths(const SquareMatrix& cost, std::uint64_t switch_edges, const EssentialGraphOptions& opt,
                           EssentialGraph& g) {
  const std::uint32_t n = cost.n;
  const std::size_t nn = std::size_t(n) * n;
  g.dist = SquareMatrix(n, kInfCost);
  g.next.assign(nn, kNoNode);
  // tent[s n + t]: the best length queued for s -> t, starting at the direct edge's (which is queued
  // lazily), kSettled once settled. One array for both tests of every offer.
  std::vector<float> tent(cost.v);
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
    tent[std::size_t(s) * n + s] = kSettled;
  }
  CandidateQueue heap;
  auto push_direct = [&](std::uint32_t s) {
    auto& c = cursor[s];
    const float* ts = tent.data() + std::size_t(s) * n;
    while (c < order[s].size() && ts[order[s][c]] == kSettled) ++c;
    if (c < order[s].size()) {
      const std::uint32_t t = order[s][c++];
      heap.push({cost(s, t), s, t, s | Candidate::kDirect});
    }
  };
  for (std::uint32_t s = 0; s < n; ++s) push_direct(s);
  auto offer = [&](std::uint32_t s, std::uint32_t t, std::uint32_t via, float d) {
    float& best = tent[std::size_t(s) * n + t];
    // Settled, or not better than what is queued already or than the direct edge: drop it.
    if (!(d < best)) return;
    best = d;
    heap.push({d, s, t, via});
  };

  const std::uint64_t total = std::uint64_t(n) * (n - 1);
  std::uint64_t settled_count = 0, essential = 0;
  const auto t0 = Clock::now();
  auto last = t0;
  while (!heap.empty()) {
    const Candidate c = heap.pop();
    if (c.direct()) push_direct(c.s);
    const std::size_t k = std::size_t(c.s) * n + c.t;
    if (tent[k] == kSettled) continue;
    tent[k] = kSettled;
    const std::uint32_t via = c.via();
    g.dist.v[k] = c.d;
    g.next[k] = via == c.s ? c.t : g.next[std::size_t(c.s) * n + via];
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
