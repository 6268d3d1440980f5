// A small built graph made in code (two clips of 6 frames, distances chosen by hand, through the real
// transition and essential-graph code) for the graph-file tests.
#pragma once

#include <cmath>
#include <cstdint>

#include "essgraph/graph/built_graph.h"
#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/graph_stats.h"
#include "essgraph/graph/transitions.h"

namespace essgraph::testing {

/// Two clips of 6 frames, the first cyclic.
inline FrameLayout TinyLayout() {
  FrameLayout layout;
  layout.clip_first = {0, 6};
  layout.clip_frames = {6, 6};
  layout.clip_cyclic = {true, false};
  for (std::uint32_t f = 0; f < 12; ++f) layout.clip_of.push_back(f / 6);
  return layout;
}

/// Pose distances over TinyLayout's frames, chosen by hand.
inline SquareMatrix TinyDistances() {
  SquareMatrix d(12, 0);
  for (std::uint32_t a = 0; a < 12; ++a)
    for (std::uint32_t b = 0; b < 12; ++b)
      d(a, b) =
          (a / 6 == b / 6) ? 0.5f * std::abs(int(a % 6) - int(b % 6)) : 0.2f + 0.1f * std::abs(int(a % 6) - int(b % 6));
  return d;
}

inline BuiltGraph TinyGraph() {
  const FrameLayout layout = TinyLayout();
  const SquareMatrix d = TinyDistances();
  TransitionOptions o;
  o.l_min = 2;
  o.l_max = 3;
  o.alpha = 0.05;
  auto t = ComputeTransitionCosts(d, layout, o);
  auto e = BuildEssentialGraph(t->cost);
  BuiltGraph g;
  g.dataset_name = "tiny";
  g.dataset_hash = 0x1234abcd5678ef90ULL;
  g.params = {2, 3, 0.1, 0.05, 0.5};
  g.clip_frames = layout.clip_frames;
  g.graph = std::move(*e);
  for (const GraphEdge& edge : g.graph.edges) {
    EdgeDetail det;
    det.kind = t->kind_of(edge.u, edge.v);
    if (det.kind == EdgeKind::kTransition) {
      det.l_src = t->l_src[edge.u * 12 + edge.v];
      det.l_dst = t->l_dst[edge.u * 12 + edge.v];
      det.warp_begin = static_cast<std::uint32_t>(g.warp.size());
      for (const WarpStep& s : TransitionWarp(d, *t, edge.u, edge.v))
        g.warp.push_back(
            {static_cast<std::uint8_t>(s.src - edge.u), static_cast<std::uint8_t>(s.dst - (edge.v + 1 - det.l_dst))});
      det.warp_len = static_cast<std::uint32_t>(g.warp.size()) - det.warp_begin;
    }
    g.details.push_back(det);
  }
  g.stats = ComputeGraphStats(12, g.graph.edges, g.graph.dist, &*t);
  return g;
}

}  // namespace essgraph::testing
