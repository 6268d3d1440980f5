// What a user wants to know about a graph over the frames, and the classical motion-graph baseline
// (Kovar, Gleicher & Pighin 2002) built on the same transition costs for comparison.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/transitions.h"

namespace essgraph {

struct GraphStats {
  std::uint32_t nodes = 0;
  std::uint64_t edges = 0;
  double edge_fraction = 0;   ///< edges / N^2
  double edges_per_node = 0;  ///< s / N
  std::uint64_t original_edges = 0, transition_edges = 0;
  double reachable_fraction = 0;  ///< ordered pairs (u != v) with a path / (N (N-1))
  double mean_path_cost = 0;      ///< over reachable ordered pairs
  double max_path_cost = 0;
  std::uint32_t scc_count = 0;    ///< strongly connected components
  std::uint32_t largest_scc = 0;  ///< nodes in the largest one
  double build_seconds = 0;
};

/// The stats as a JSON object (keys: the field names), as the graph file and `graph info --json` write them.
std::string GraphStatsJson(const GraphStats& s);

/// Stats of `edges` over n nodes given their all-pairs distances `dist` (n x n).
GraphStats ComputeGraphStats(std::uint32_t n, const std::vector<GraphEdge>& edges, const SquareMatrix& dist,
                             const TransitionCosts* costs = nullptr);

/// Ordered pairs (u, v), u != v, with no path: dist(u, v) = +inf. With reachable_fraction of the same
/// distances, unreachable + reachable_fraction N (N - 1) = N (N - 1).
std::uint64_t UnreachablePairs(const SquareMatrix& dist);

/// Strongly connected components (iterative Tarjan): component id per node, ids 0..count-1.
std::vector<std::uint32_t> StronglyConnectedComponents(std::uint32_t n, const std::vector<GraphEdge>& edges,
                                                       std::uint32_t* count);

struct MotionGraphOptions {
  /// Transitions are kept where E(i, j) is a local minimum (8-neighbourhood in (i, j), same clip pair)
  /// and below this quantile of all finite transition costs. 0 (default): the smallest quantile of
  /// {0.5%, 1%, 2%, 5%, 10%, 20%, 35%, 50%} whose graph keeps `min_scc_fraction` of the frames in its
  /// largest strongly connected component: the baseline gets the lowest threshold that still makes a
  /// usable graph, as Kovar et al. tune it by hand.
  double threshold_quantile = 0.0;
  double min_scc_fraction = 0.9;
};

struct MotionGraph {
  std::vector<GraphEdge> edges;      ///< original edges + selected transitions, inside the largest SCC
  std::vector<std::uint32_t> nodes;  ///< the nodes kept (largest SCC), ascending
  float threshold = 0;               ///< the cost threshold the quantile gave
  double quantile = 0;               ///< the quantile used
  SquareMatrix dist;                 ///< all-pairs distances on `edges` (n x n over all frames)
  GraphStats stats;
};

MotionGraph BuildMotionGraph(const TransitionCosts& costs, const FrameLayout& layout,
                             const MotionGraphOptions& opt = {});

}  // namespace essgraph
