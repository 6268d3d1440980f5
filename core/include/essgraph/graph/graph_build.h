// The whole construction, dataset -> essential graph: pose distances, transition costs (DTW), the
// essential graph, the motion-graph baseline, per-edge warps. Long-running: progress per stage and
// cancellation.
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/graph/graph_stats.h"
#include "essgraph/metric/distance_matrix.h"

namespace essgraph {

/// stage: "distances", "transitions", "essential_graph", "baseline".
using StageProgressFn =
    std::function<void(const std::string& stage, std::uint64_t done, std::uint64_t total, double elapsed_s)>;

/// The per-stage progress function that reports to `fn` as `stage` (empty when fn is).
ProgressFn StageProgress(const StageProgressFn& fn, const char* stage);

struct GraphBuildOptions {
  GraphParams params;  ///< l_min, l_max, alpha_relative (alpha and distance_scale are outputs)
  ApspMethod method = ApspMethod::kAuto;
  int threads = 0;  ///< 0: all hardware threads
  bool baseline = true;
  MotionGraphOptions baseline_options;
  StageProgressFn progress;
  const std::atomic<bool>* cancel = nullptr;
  /// Precomputed pose distances of the dataset (e.g. assembled from shards, distance_shards.h), used
  /// instead of computing them; not owned. INVALID_ARGUMENT if its size is not the dataset's frame count.
  const DistanceMatrix* distances = nullptr;
};

/// The distance scale alpha is relative to: the median of d(u, v) over u < v (0 if N < 2).
double MedianDistance(const SquareMatrix& d);

/// From a full N x N pose-distance matrix (symmetric, zero diagonal) and the frame layout.
StatusOr<BuiltGraph> BuildGraphFromDistances(const SquareMatrix& d, const FrameLayout& layout,
                                             const GraphBuildOptions& opt);

/// The full N x N pose-distance matrix of a dataset (all cores, progress as stage "distances").
StatusOr<SquareMatrix> ComputeFullDistances(const Dataset& ds, const GraphBuildOptions& opt);

/// From a dataset: computes the pose-distance matrix first. Sets dataset_name/hash and clip_frames.
StatusOr<BuiltGraph> BuildGraph(const Dataset& ds, const GraphBuildOptions& opt);

}  // namespace essgraph
