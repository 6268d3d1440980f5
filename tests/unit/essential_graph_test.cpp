#include "essgraph/graph/essential_graph.h"

#include <gtest/gtest.h>

#include <random>

#include "essgraph/graph/transitions.h"
#include "status_matchers.h"

namespace essgraph {
namespace {

SquareMatrix RandomCosts(std::uint32_t n, double density, unsigned seed, double lo = 1.0, double hi = 10.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> w(lo, hi), p(0, 1);
  SquareMatrix c(n, kInfCost);
  for (std::uint32_t u = 0; u < n; ++u)
    for (std::uint32_t v = 0; v < n; ++v)
      if (u != v && p(rng) < density) c(u, v) = static_cast<float>(w(rng));
  return c;
}

std::vector<GraphEdge> AllEdges(const SquareMatrix& c) {
  std::vector<GraphEdge> e;
  for (std::uint32_t u = 0; u < c.n; ++u)
    for (std::uint32_t v = 0; v < c.n; ++v)
      if (u != v && c(u, v) < kInfCost) e.push_back({u, v, c(u, v)});
  return e;
}

TEST(EssentialGraph, KnownAnswerOnATriangle) {
  // 0 -> 1 (1), 1 -> 2 (1), 0 -> 2 (3): the long edge is not essential; 0 -> 2 (2) would tie and stay.
  SquareMatrix c(3, kInfCost);
  c(0, 1) = 1;
  c(1, 2) = 1;
  c(0, 2) = 3;
  for (ApspMethod m : {ApspMethod::kHiddenPaths, ApspMethod::kDense}) {
    EssentialGraphOptions o;
    o.method = m;
    auto g = BuildEssentialGraph(c, o);
    ASSERT_TRUE(g.ok());
    EXPECT_EQ(g->edges, (std::vector<GraphEdge>{{0, 1, 1}, {1, 2, 1}})) << ApspMethodName(m);
    EXPECT_EQ(g->dist(0, 2), 2);
    EXPECT_EQ(g->ShortestPath(0, 2), (std::vector<std::uint32_t>{0, 1, 2}));
    EXPECT_TRUE(g->ShortestPath(2, 0).empty());
    EXPECT_EQ(g->dist(2, 0), kInfCost);
  }
  c(0, 2) = 2;  // tie: kept by both
  for (ApspMethod m : {ApspMethod::kHiddenPaths, ApspMethod::kDense}) {
    EssentialGraphOptions o;
    o.method = m;
    auto g = BuildEssentialGraph(c, o);
    ASSERT_TRUE(g.ok());
    EXPECT_EQ(g->edges.size(), 3u) << ApspMethodName(m);
  }
}

TEST(EssentialGraph, BothMethodsAgreeAndPreserveAllShortestDistances) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const std::uint32_t n = 40 + 7 * seed;
    const SquareMatrix c = RandomCosts(n, seed % 2 ? 1.0 : 0.3, seed);
    const SquareMatrix truth = AllPairsOnEdges(n, AllEdges(c));
    EssentialGraphOptions hp, dense;
    hp.method = ApspMethod::kHiddenPaths;
    dense.method = ApspMethod::kDense;
    auto a = BuildEssentialGraph(c, hp);
    auto b = BuildEssentialGraph(c, dense);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->method_used, ApspMethod::kHiddenPaths);
    EXPECT_EQ(b->method_used, ApspMethod::kDense);
    EXPECT_EQ(a->edges, b->edges) << "seed " << seed;
    EXPECT_LT(a->edges.size(), AllEdges(c).size()) << "a random complete graph has non-essential edges";
    // Distances on the essential subgraph alone equal those of the full graph.
    const SquareMatrix on_essential = AllPairsOnEdges(n, a->edges);
    for (std::uint32_t u = 0; u < n; ++u)
      for (std::uint32_t v = 0; v < n; ++v) {
        ASSERT_NEAR(on_essential(u, v), truth(u, v), 1e-4f * std::max(1.f, truth(u, v))) << u << "," << v;
        ASSERT_NEAR(a->dist(u, v), truth(u, v), 1e-4f * std::max(1.f, truth(u, v)));
        ASSERT_NEAR(b->dist(u, v), truth(u, v), 1e-4f * std::max(1.f, truth(u, v)));
        // Next-hop paths have the shortest length.
        const auto path = a->ShortestPath(u, v);
        if (truth(u, v) < kInfCost) {
          ASSERT_FALSE(path.empty());
          double len = 0;
          for (std::size_t k = 0; k + 1 < path.size(); ++k) len += c(path[k], path[k + 1]);
          ASSERT_NEAR(len, truth(u, v), 1e-4 * std::max(1.f, truth(u, v)));
        }
      }
    // Minimality: every essential edge is the only shortest path between its ends (continuous weights).
    for (const GraphEdge& e : a->edges) EXPECT_LE(e.cost, truth(e.u, e.v) * (1 + 1e-6));
  }
}

TEST(EssentialGraph, AutoSwitchesToDenseWhenMostEdgesAreEssential) {
  // Weights in [1, 1.5]: no two-edge path beats a direct edge, so every edge is essential.
  const SquareMatrix c = RandomCosts(60, 1.0, 9, 1.0, 1.5);
  EssentialGraphOptions o;
  o.dense_switch_fraction = 0.2;
  auto g = BuildEssentialGraph(c, o);
  ASSERT_TRUE(g.ok());
  EXPECT_NEAR(g->estimated_fraction, 59.0 / 60.0, 1e-9) << "every off-diagonal edge is essential";
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->method_used, ApspMethod::kDense);
  EXPECT_EQ(g->edges.size(), 60u * 59u);
  const SquareMatrix sparse = RandomCosts(60, 1.0, 9, 1.0, 100.0);
  auto h = BuildEssentialGraph(sparse, o);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h->method_used, ApspMethod::kHiddenPaths);
}

TEST(EssentialGraph, RejectsBadCosts) {
  SquareMatrix c(3, 1.0f);
  c(0, 1) = std::nanf("");
  EXPECT_THAT(BuildEssentialGraph(c).status(), StatusIs(StatusCode::kInvalidArgument));
  c(0, 1) = 0;
  EXPECT_THAT(BuildEssentialGraph(c).status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(BuildEssentialGraph(SquareMatrix()).status(), StatusIs(StatusCode::kInvalidArgument));
}

TEST(EssentialGraph, CancellationStopsTheBuild) {
  const SquareMatrix c = RandomCosts(300, 1.0, 3);
  std::atomic<bool> cancel{true};
  for (ApspMethod m : {ApspMethod::kHiddenPaths, ApspMethod::kDense}) {
    EssentialGraphOptions o;
    o.method = m;
    o.cancel = &cancel;
    EXPECT_THAT(BuildEssentialGraph(c, o).status(), StatusIs(StatusCode::kCancelled)) << ApspMethodName(m);
  }
}

// Transition costs on a hand-made distance matrix: two clips of 6 frames.
TEST(Transitions, KnownAnswersOnTwoClips) {
  FrameLayout layout;
  layout.clip_first = {0, 6};
  layout.clip_frames = {6, 6};
  layout.clip_cyclic = {true, false};
  for (std::uint32_t f = 0; f < 12; ++f) layout.clip_of.push_back(f < 6 ? 0 : 1);
  // d = |i - j| within a clip scaled, and 1 + 0.1*|i-j'| across clips; clip B frame k "matches" A frame k.
  SquareMatrix d(12, 0);
  for (std::uint32_t a = 0; a < 12; ++a)
    for (std::uint32_t b = 0; b < 12; ++b) {
      const int ia = a % 6, ib = b % 6;
      d(a, b) = (a / 6 == b / 6) ? 0.5f * std::abs(ia - ib) : 0.2f + 0.1f * std::abs(ia - ib);
    }
  TransitionOptions o;
  o.l_min = 2;
  o.l_max = 3;
  o.alpha = 0.05;
  auto t = ComputeTransitionCosts(d, layout, o);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  // Original edges.
  EXPECT_EQ(t->kind_of(0, 1), EdgeKind::kOriginal);
  EXPECT_FLOAT_EQ(t->cost(0, 1), 0.05f);
  EXPECT_EQ(t->kind_of(5, 0), EdgeKind::kOriginal) << "cyclic clip wraps";
  EXPECT_NE(t->kind_of(11, 6), EdgeKind::kOriginal) << "acyclic clip does not wrap";
  // A0 -> B1: best is l_i = l_j = 2 on the diagonal (A0,B0), (A1,B1): D = 0.2 + 0.2, L = 2.
  EXPECT_EQ(t->kind_of(0, 7), EdgeKind::kTransition);
  EXPECT_NEAR(t->cost(0, 7), 0.4 + 2 * 0.05, 1e-6);
  double replay = 0;
  const auto warp = TransitionWarp(d, *t, 0, 7, &replay);
  EXPECT_EQ(warp, (std::vector<WarpStep>{{0, 6}, {1, 7}}));
  EXPECT_NEAR(replay, t->cost(0, 7), 1e-6);
  // Segments stay inside clips: from A5 (last frame) only 1 source frame remains < l_min.
  for (std::uint32_t j = 6; j < 12; ++j) EXPECT_EQ(t->kind_of(5, j), EdgeKind::kNone);
  // Into B6 (first frame of B), a target segment of length >= 2 cannot end there.
  for (std::uint32_t i = 0; i < 6; ++i) EXPECT_EQ(t->kind_of(i, 6), EdgeKind::kNone);
  // Every transition warp replays to its stored cost and has its stored lengths.
  for (std::uint32_t u = 0; u < 12; ++u)
    for (std::uint32_t v = 0; v < 12; ++v)
      if (t->kind_of(u, v) == EdgeKind::kTransition) {
        double c = 0;
        const auto w = TransitionWarp(d, *t, u, v, &c);
        ASSERT_NEAR(c, t->cost(u, v), 1e-5);
        EXPECT_EQ(w.front().src, u);
        EXPECT_EQ(w.back().dst, v);
        EXPECT_EQ(w.back().src - w.front().src + 1, t->l_src[u * 12 + v]);
        EXPECT_EQ(w.back().dst - w.front().dst + 1, t->l_dst[u * 12 + v]);
        EXPECT_GE(w.size(), std::max<std::size_t>(t->l_src[u * 12 + v], t->l_dst[u * 12 + v]));
      }
}

TEST(Transitions, RejectsBadOptions) {
  FrameLayout layout;
  layout.clip_first = {0};
  layout.clip_frames = {4};
  layout.clip_cyclic = {false};
  layout.clip_of = {0, 0, 0, 0};
  SquareMatrix d(4, 0);
  TransitionOptions o;
  o.alpha = 0;
  EXPECT_THAT(ComputeTransitionCosts(d, layout, o).status(), StatusIs(StatusCode::kInvalidArgument));
  o.alpha = 1;
  o.l_min = 5;
  o.l_max = 4;
  EXPECT_THAT(ComputeTransitionCosts(d, layout, o).status(), StatusIs(StatusCode::kInvalidArgument));
  o.l_min = 1;
  EXPECT_THAT(ComputeTransitionCosts(SquareMatrix(3, 0), layout, o).status(), StatusIs(StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace essgraph

#include "essgraph/graph/graph_stats.h"

namespace essgraph {
namespace {

TEST(GraphStats, SccsOfTwoCyclesJoinedOneWay) {
  // 0 <-> 1 <-> 2 -> 3 <-> 4 : SCCs {0,1,2} and {3,4}.
  std::vector<GraphEdge> e = {{0, 1, 1}, {1, 2, 1}, {2, 0, 1}, {2, 3, 1}, {3, 4, 1}, {4, 3, 1}};
  std::uint32_t count = 0;
  const auto comp = StronglyConnectedComponents(5, e, &count);
  EXPECT_EQ(count, 2u);
  EXPECT_EQ(comp[0], comp[1]);
  EXPECT_EQ(comp[1], comp[2]);
  EXPECT_EQ(comp[3], comp[4]);
  EXPECT_NE(comp[0], comp[3]);
  const GraphStats s = ComputeGraphStats(5, e, AllPairsOnEdges(5, e));
  EXPECT_EQ(s.largest_scc, 3u);
  // Reachable ordered pairs: within {0,1,2}: 6, within {3,4}: 2, from {0,1,2} to {3,4}: 6.
  EXPECT_NEAR(s.reachable_fraction, 14.0 / 20.0, 1e-12);
  EXPECT_NEAR(s.max_path_cost, 4.0, 1e-6);  // 1 -> 4: 1->2->3->4 is 3; 0 -> 4: 0->1->2->3->4 is 4
}

TEST(MotionGraph, KeepsLocalMinimaAndOriginalEdgesInLargestScc) {
  // Two cyclic clips of 8 frames; cross-clip costs with one clear minimum each way.
  FrameLayout layout;
  layout.clip_first = {0, 8};
  layout.clip_frames = {8, 8};
  layout.clip_cyclic = {true, true};
  for (std::uint32_t f = 0; f < 16; ++f) layout.clip_of.push_back(f / 8);
  SquareMatrix d(16, 1.0f);
  for (std::uint32_t a = 0; a < 16; ++a) d(a, a) = 0;
  for (std::uint32_t k = 0; k < 8; ++k) d(k, 8 + k) = d(8 + k, k) = 0.2f + 0.05f * std::abs(int(k) - 3);
  TransitionOptions o;
  o.l_min = 1;
  o.l_max = 1;
  o.alpha = 0.01;
  auto t = ComputeTransitionCosts(d, layout, o);
  ASSERT_TRUE(t.ok());
  MotionGraphOptions mo;
  mo.threshold_quantile = 0.05;
  const MotionGraph mg = BuildMotionGraph(*t, layout, mo);
  // Both clips' cycles plus A3 -> B3 and B3 -> A3 (the minima): one SCC of all 16 frames.
  EXPECT_EQ(mg.nodes.size(), 16u);
  EXPECT_EQ(mg.stats.original_edges, 16u);
  bool a3b3 = false, b3a3 = false;
  for (const GraphEdge& e : mg.edges) {
    a3b3 |= e.u == 3 && e.v == 11;
    b3a3 |= e.u == 11 && e.v == 3;
  }
  EXPECT_TRUE(a3b3 && b3a3);
  EXPECT_NEAR(mg.stats.reachable_fraction, 1.0, 1e-12);
  // The essential graph on the same costs is never worse: its distances are the true shortest ones.
  auto g = BuildEssentialGraph(t->cost);
  ASSERT_TRUE(g.ok());
  for (std::uint32_t u = 0; u < 16; ++u)
    for (std::uint32_t v = 0; v < 16; ++v) EXPECT_LE(g->dist(u, v), mg.dist(u, v) * (1 + 1e-6));
  const GraphStats es = ComputeGraphStats(16, g->edges, g->dist, &*t);
  EXPECT_LT(es.mean_path_cost, mg.stats.mean_path_cost);
}

}  // namespace
}  // namespace essgraph
