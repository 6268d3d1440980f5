// An independent check of an essential graph (`essgraph graph verify`): the all-pairs shortest
// distances of the complete digraph weighted by the transition costs E, computed here by N
// array-based Dijkstra runs (O(N^2) each, sums in double; none of the essential-graph code), must equal
//   - the stored all-pairs distances (EssentialGraph::dist), and
//   - the shortest distances over the essential edges alone, weighted by E (the essential graph's
//     defining property: its edges preserve every shortest distance of the complete digraph).
//
// Tolerance: two distances a, b agree when |a - b| <= tolerance * max(|a|, |b|) (relative, default
// 1e-5: the stored distances are float sums over paths of up to hundreds of edges), or when both are
// +inf. A pair reachable in one and not in the other is a mismatch.
//
// Memory: O(N) per thread besides the inputs; sources are shared among threads, each source's work is
// the same whichever thread runs it, so the report does not depend on the thread count.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/graph_build.h"
#include "essgraph/graph/transitions.h"

namespace essgraph {

struct VerifyOptions {
  double tolerance = 1e-5;                    ///< relative, see above
  int threads = 0;                            ///< 0: all hardware threads
  std::size_t max_listed = 10;                ///< mismatching pairs listed in the report (the first in (u, v) order)
  ProgressFn progress;                        ///< sources done of N; called from one thread
  const std::atomic<bool>* cancel = nullptr;  ///< checked per source
};

/// One ordered pair whose distances disagree (+inf: unreachable).
struct DistanceMismatch {
  std::uint32_t u = 0, v = 0;
  double reference = 0;  ///< shortest distance in the complete digraph
  double stored = 0;     ///< the stored all-pairs distance
  double essential = 0;  ///< shortest distance over the essential edges only
};

struct VerifyReport {
  std::uint64_t pairs = 0;               ///< ordered pairs compared: N (N - 1)
  std::uint64_t mismatches = 0;          ///< pairs where stored or essential differs from the reference
  std::uint64_t unreachable_pairs = 0;   ///< pairs with no path in the complete digraph
  double max_relative_error = 0;         ///< over pairs reachable in all three
  std::vector<DistanceMismatch> listed;  ///< the first max_listed mismatches in (u, v) order
};

/// Shortest distances from `source` in the digraph of `cost` (+inf: no edge; diagonal ignored), by
/// array-based Dijkstra in O(N^2). `out` gets N entries (+inf: unreachable).
void DenseDijkstra(const SquareMatrix& cost, std::uint32_t source, std::vector<double>& out);

/// Compares, for every ordered pair, the shortest distance in the complete digraph of `cost` with
/// `stored_dist` and with the shortest distance over `essential` (edges weighted by cost(u, v), not by
/// their stored cost). \pre cost.n == stored_dist.n; off-diagonal costs > 0 or +inf. Errors:
/// INVALID_ARGUMENT for sizes or edges outside the graph, CANCELLED.
StatusOr<VerifyReport> VerifyShortestDistances(const SquareMatrix& cost, const std::vector<GraphEdge>& essential,
                                               const SquareMatrix& stored_dist, const VerifyOptions& opt = {});

struct VerifyGraphOptions {
  double tolerance = 1e-5;
  int threads = 0;
  std::size_t max_listed = 10;
  /// stage: "distances", "transitions", "verify" (sources done of N).
  StageProgressFn progress;
  const std::atomic<bool>* cancel = nullptr;
};

/// Recomputes the transition costs of `g`'s complete digraph from `ds` the way the build does (pose
/// distances, alpha = alpha_relative x the median pose distance, DTW with g's l_min and l_max) and runs
/// VerifyShortestDistances on g's edges and stored distances. \pre g was built from ds
/// (CheckGraphMatchesDataset). Errors: those of ComputeFullDistances, ComputeTransitionCosts and
/// VerifyShortestDistances.
StatusOr<VerifyReport> VerifyBuiltGraph(const BuiltGraph& g, const Dataset& ds, const VerifyGraphOptions& opt = {});

}  // namespace essgraph
