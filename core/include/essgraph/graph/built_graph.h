// The built essential graph of a dataset with everything synthesis needs: parameters, edges with their
// kinds and warps, all-pairs distances and first hops (in `graph`), statistics against the motion-graph
// baseline. Plain data; graph_build.h makes one, graph_file.h stores one (".esg").
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/graph_stats.h"
#include "essgraph/graph/transitions.h"

namespace essgraph {

struct GraphParams {
  std::uint32_t l_min = 4;
  std::uint32_t l_max = 12;
  /// alpha as a fraction of the dataset's distance scale (the median pose distance between frames);
  /// the absolute alpha is alpha_relative * distance_scale. Default chosen in docs/graph.md.
  double alpha_relative = 0.005;
  double alpha = 0;           ///< absolute, filled by the build
  double distance_scale = 0;  ///< filled by the build
};

struct EdgeDetail {
  EdgeKind kind = EdgeKind::kNone;
  std::uint8_t l_src = 0, l_dst = 0;
  std::uint32_t warp_begin = 0, warp_len = 0;
};

struct BuiltGraph {
  std::string dataset_name;
  /// How to load the dataset again (what `essgraph graph build` was given: "builtin", a manifest
  /// path made absolute, ...); the content hash decides whether what it loads is still the same.
  std::string dataset_source;
  std::uint64_t dataset_hash = 0;
  GraphParams params;
  std::vector<std::uint32_t> clip_frames;
  EssentialGraph graph;
  std::vector<EdgeDetail> details;                ///< parallel to graph.edges
  std::vector<std::array<std::uint8_t, 2>> warp;  ///< see "WARP" above
  GraphStats stats;                               ///< of the essential graph
  GraphStats baseline;                            ///< of the motion-graph baseline on the same costs
  /// Over ordered pairs the baseline connects: how many, and the mean of baseline cost / essential cost
  /// (>= 1: the essential graph holds the true shortest paths).
  std::uint64_t baseline_common_pairs = 0;
  double baseline_cost_ratio = 0;
  /// The essential graph's mean path cost over those same pairs (0 when there are none; negative when
  /// unknown: a graph file that does not record it). It compares with baseline.mean_path_cost.
  double baseline_essential_mean_cost = 0;
  double distance_seconds = 0, transition_seconds = 0, baseline_seconds = 0;

  /// Warp path of edge k (graph.edges[k]) as global frame pairs; empty for original edges.
  std::vector<WarpStep> EdgeWarp(std::size_t k) const;
  /// Index into graph.edges of edge u -> v, or -1.
  long long FindEdge(std::uint32_t u, std::uint32_t v) const;
};

/// A hash of what the build computed: the dataset hash, the parameters, the clip layout, every edge (ends,
/// the bits of its cost, kind, warp lengths and steps), the all-pairs distances and first hops. Not the
/// timings nor the statistics derived from the rest. Two graphs have the same value exactly when synthesis
/// sees the same graph in both (`essgraph graph info --json`: `content_hash`).
std::uint64_t GraphContentHash(const BuiltGraph& g);

/// FAILED_PRECONDITION with the reason if `g` was not built from this dataset (content hash, frame
/// layout) with these parameters (l_min, l_max, alpha_relative).
Status CheckGraphMatches(const BuiltGraph& g, std::uint64_t dataset_hash, const std::vector<std::uint32_t>& clip_frames,
                         const GraphParams& params);

}  // namespace essgraph
