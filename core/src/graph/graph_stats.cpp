#include "essgraph/graph/graph_stats.h"

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

namespace essgraph {

std::vector<std::uint32_t> StronglyConnectedComponents(std::uint32_t n, const std::vector<GraphEdge>& edges,
                                                       std::uint32_t* count) {
  std::vector<std::uint32_t> begin(n + 1, 0), adj(edges.size());
  for (const GraphEdge& e : edges) ++begin[e.u + 1];
  for (std::uint32_t u = 0; u < n; ++u) begin[u + 1] += begin[u];
  {
    std::vector<std::uint32_t> fill(begin.begin(), begin.end() - 1);
    for (const GraphEdge& e : edges) adj[fill[e.u]++] = e.v;
  }
  constexpr std::uint32_t kUnset = 0xffffffffu;
  std::vector<std::uint32_t> index(n, kUnset), low(n, 0), comp(n, kUnset), stack;
  std::vector<bool> on_stack(n, false);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> call;  // node, next edge offset
  std::uint32_t next_index = 0, next_comp = 0;
  for (std::uint32_t root = 0; root < n; ++root) {
    if (index[root] != kUnset) continue;
    call.push_back({root, begin[root]});
    index[root] = low[root] = next_index++;
    stack.push_back(root);
    on_stack[root] = true;
    while (!call.empty()) {
      auto& [u, e] = call.back();
      if (e < begin[u + 1]) {
        const std::uint32_t v = adj[e++];
        if (index[v] == kUnset) {
          index[v] = low[v] = next_index++;
          stack.push_back(v);
          on_stack[v] = true;
          call.push_back({v, begin[v]});
        } else if (on_stack[v]) {
          low[u] = std::min(low[u], index[v]);
        }
        continue;
      }
      if (low[u] == index[u]) {
        std::uint32_t w;
        do {
          w = stack.back();
          stack.pop_back();
          on_stack[w] = false;
          comp[w] = next_comp;
        } while (w != u);
        ++next_comp;
      }
      const std::uint32_t done = u;
      call.pop_back();
      if (!call.empty()) low[call.back().first] = std::min(low[call.back().first], low[done]);
    }
  }
  if (count) *count = next_comp;
  return comp;
}

std::uint64_t UnreachablePairs(const SquareMatrix& dist) {
  std::uint64_t count = 0;
  for (std::uint32_t u = 0; u < dist.n; ++u)
    for (std::uint32_t v = 0; v < dist.n; ++v) count += u != v && !(dist(u, v) < kInfCost);
  return count;
}

std::string GraphStatsJson(const GraphStats& s) {
  return nlohmann::json{{"nodes", s.nodes},
                        {"edges", s.edges},
                        {"edge_fraction", s.edge_fraction},
                        {"edges_per_node", s.edges_per_node},
                        {"original_edges", s.original_edges},
                        {"transition_edges", s.transition_edges},
                        {"reachable_fraction", s.reachable_fraction},
                        {"mean_path_cost", s.mean_path_cost},
                        {"max_path_cost", s.max_path_cost},
                        {"scc_count", s.scc_count},
                        {"largest_scc", s.largest_scc},
                        {"build_seconds", s.build_seconds}}
      .dump();
}

GraphStats ComputeGraphStats(std::uint32_t n, const std::vector<GraphEdge>& edges, const SquareMatrix& dist,
                             const TransitionCosts* costs) {
  GraphStats s;
  s.nodes = n;
  s.edges = edges.size();
  s.edge_fraction = n ? double(edges.size()) / (double(n) * n) : 0;
  s.edges_per_node = n ? double(edges.size()) / n : 0;
  if (costs)
    for (const GraphEdge& e : edges)
      (costs->kind_of(e.u, e.v) == EdgeKind::kOriginal ? s.original_edges : s.transition_edges)++;
  std::uint64_t reachable = 0;
  double sum = 0, mx = 0;
  for (std::uint32_t u = 0; u < n; ++u)
    for (std::uint32_t v = 0; v < n; ++v) {
      if (u == v) continue;
      const float d = dist(u, v);
      if (d < kInfCost) {
        ++reachable;
        sum += d;
        mx = std::max<double>(mx, d);
      }
    }
  s.reachable_fraction = n > 1 ? double(reachable) / (double(n) * (n - 1)) : 0;
  s.mean_path_cost = reachable ? sum / reachable : 0;
  s.max_path_cost = mx;
  std::uint32_t count = 0;
  const auto comp = StronglyConnectedComponents(n, edges, &count);
  std::vector<std::uint32_t> size(count, 0);
  for (std::uint32_t c : comp) ++size[c];
  s.scc_count = count;
  s.largest_scc = count ? *std::max_element(size.begin(), size.end()) : 0;
  return s;
}

namespace {

/// Local-minimum transitions below `threshold`, plus original edges (before SCC pruning).
std::vector<GraphEdge> CandidateEdges(const TransitionCosts& costs, const FrameLayout& layout, float threshold) {
  const std::uint32_t n = costs.cost.n;
  std::vector<GraphEdge> edges;
  auto transition_cost = [&](long long i, long long j) {
    if (costs.kind_of(i, j) != EdgeKind::kTransition) return kInfCost;
    return costs.cost(i, j);
  };
  for (std::uint32_t i = 0; i < n; ++i)
    for (std::uint32_t j = 0; j < n; ++j) {
      const EdgeKind k = costs.kind_of(i, j);
      if (k == EdgeKind::kOriginal) {
        edges.push_back({i, j, costs.cost(i, j)});
        continue;
      }
      if (k != EdgeKind::kTransition) continue;
      const float c = costs.cost(i, j);
      if (c > threshold) continue;
      bool minimum = true;
      for (int di = -1; di <= 1 && minimum; ++di)
        for (int dj = -1; dj <= 1 && minimum; ++dj) {
          if (!di && !dj) continue;
          const long long a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= n || b >= n) continue;
          if (layout.clip_of[a] != layout.clip_of[i] || layout.clip_of[b] != layout.clip_of[j]) continue;
          const float o = transition_cost(a, b);
          // Strict on one side of the scan order, so a plateau keeps exactly one cell.
          if (o < c || (o == c && (di < 0 || (di == 0 && dj < 0)))) minimum = false;
        }
      if (minimum) edges.push_back({i, j, c});
    }
  return edges;
}

}  // namespace

MotionGraph BuildMotionGraph(const TransitionCosts& costs, const FrameLayout& layout, const MotionGraphOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint32_t n = costs.cost.n;
  MotionGraph mg;
  std::vector<float> finite;
  for (std::size_t k = 0; k < costs.kind.size(); ++k)
    if (costs.kind[k] == EdgeKind::kTransition) finite.push_back(costs.cost.v[k]);
  std::sort(finite.begin(), finite.end());
  auto threshold_at = [&](double q) {
    if (finite.empty()) return kInfCost;
    return finite[std::min(finite.size() - 1, static_cast<std::size_t>(q * finite.size()))];
  };
  std::vector<double> quantiles = {opt.threshold_quantile};
  if (opt.threshold_quantile <= 0) quantiles = {0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5};
  std::vector<GraphEdge> edges;
  std::vector<std::uint32_t> comp;
  std::uint32_t count = 0, big = 0;
  for (double q : quantiles) {
    mg.quantile = q;
    mg.threshold = threshold_at(q);
    edges = CandidateEdges(costs, layout, mg.threshold);
    comp = StronglyConnectedComponents(n, edges, &count);
    std::vector<std::uint32_t> size(count, 0);
    for (std::uint32_t c : comp) ++size[c];
    big = count ? static_cast<std::uint32_t>(std::max_element(size.begin(), size.end()) - size.begin()) : 0;
    if (count && size[big] >= opt.min_scc_fraction * n) break;
  }
  for (const GraphEdge& e : edges)
    if (comp[e.u] == big && comp[e.v] == big) mg.edges.push_back(e);
  for (std::uint32_t u = 0; u < n; ++u)
    if (count && comp[u] == big) mg.nodes.push_back(u);
  mg.dist = AllPairsOnEdges(n, mg.edges);
  mg.stats = ComputeGraphStats(n, mg.edges, mg.dist, &costs);
  mg.stats.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return mg;
}

}  // namespace essgraph
