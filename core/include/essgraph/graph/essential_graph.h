// The essential graph (METHOD section 4): the union of the shortest-path trees rooted at every node of
// the complete digraph weighted by E. It keeps exactly the edges (u, v) with E(u, v) equal to the
// shortest-path distance from u to v, so every all-pairs shortest distance is preserved.
//
// Two constructions, same result:
// - kHiddenPaths: McGeoch's essential-subgraph algorithm (Algorithmica 13, 1995; the "hidden paths" of
//   Karger, Koller & Phillips). All sources advance together in one priority queue in global order of
//   distance; only essential edges are ever relaxed, so the work is O(N s + N^2 log N) for s essential
//   edges. Each row's direct edges enter the queue lazily, in sorted order, so the queue stays small. The
//   queue is a radix heap on the bits of the length (lengths pop in non-decreasing order), ties broken by
//   (source, target, via) so that every run gives the same graph. At motion-graph densities the N s term
//   dominates: s = 5 % of N^2 makes it 0.05 N^3 cache-missing offers, so dense wins from a few percent.
// - kDense: Floyd-Warshall over the N x N matrix, O(N^3) but branch-free, vectorised and threaded.
// kAuto estimates the essential fraction from 16 sampled rows (exact single-source runs, O(16 N^2)) and
// runs hidden paths below `dense_switch_fraction`, dense above (crossover measured in BENCHMARKS.md);
// hidden paths still falls back to dense if it finds 2.5x more essential edges than that.
//
// Ties: an edge is essential when E(u, v) <= dist(u, v) as computed (so a direct edge tied with another
// shortest path is kept), in both methods.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/graph/transitions.h"

namespace essgraph {

struct GraphEdge {
  std::uint32_t u = 0, v = 0;
  float cost = 0;
  bool operator==(const GraphEdge&) const = default;
};

enum class ApspMethod { kAuto, kHiddenPaths, kDense };
const char* ApspMethodName(ApspMethod m);

struct EssentialGraphOptions {
  ApspMethod method = ApspMethod::kAuto;
  /// kAuto: use dense when the estimated essential fraction of N^2 is above this.
  double dense_switch_fraction = 0.02;
  int threads = 0;  ///< dense method: 0 = all hardware threads
  ProgressFn progress;
  const std::atomic<bool>* cancel = nullptr;
};

inline constexpr std::uint32_t kNoNode = 0xffffffffu;

struct EssentialGraph {
  std::uint32_t n = 0;
  std::vector<GraphEdge> edges;          ///< sorted by (u, v)
  std::vector<std::uint32_t> out_begin;  ///< n + 1 offsets into edges (CSR by source)
  SquareMatrix dist;                     ///< all-pairs shortest distances; +inf if unreachable; 0 on the diagonal
  std::vector<std::uint32_t> next;       ///< n * n: first hop of a shortest u -> v path; kNoNode if none / u == v
  ApspMethod method_used = ApspMethod::kAuto;
  double estimated_fraction = -1;  ///< kAuto's sampled estimate of edges / N^2 (-1: not estimated)
  double build_seconds = 0;

  std::uint32_t next_hop(std::uint32_t u, std::uint32_t v) const { return next[std::size_t(u) * n + v]; }
  /// Nodes of a shortest path u -> v, both ends included; empty if v is unreachable.
  std::vector<std::uint32_t> ShortestPath(std::uint32_t u, std::uint32_t v) const;
  /// Rebuilds out_begin from edges (after edges were filled or read).
  void IndexEdges();
};

/// \pre cost.n >= 1; off-diagonal costs > 0 or +inf (= no edge); zero, negative or NaN costs are
/// rejected with INVALID_ARGUMENT. The diagonal is ignored.
StatusOr<EssentialGraph> BuildEssentialGraph(const SquareMatrix& cost, const EssentialGraphOptions& opt = {});

/// Shortest distances on an explicit sparse graph (Dijkstra from every source; for the baseline and
/// for checks). Returns the N x N matrix.
SquareMatrix AllPairsOnEdges(std::uint32_t n, const std::vector<GraphEdge>& edges);

}  // namespace essgraph
