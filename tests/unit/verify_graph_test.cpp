// The independent check of `essgraph graph verify` (verify_graph.h) on graphs made in code, and the
// figures `graph info --json` adds (unreachable pairs, the essential mean over the baseline's pairs).
#include "essgraph/graph/verify_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "essgraph/graph/graph_build.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_stats.h"
#include "status_matchers.h"
#include "tiny_graph.h"

namespace essgraph {
namespace {

/// 0 -> 1 (1), 1 -> 2 (1), 0 -> 2 (3): the essential edges are 0 -> 1 and 1 -> 2.
SquareMatrix TriangleCosts() {
  SquareMatrix c(3, kInfCost);
  c(0, 1) = 1;
  c(1, 2) = 1;
  c(0, 2) = 3;
  return c;
}

SquareMatrix TriangleDistances() {
  SquareMatrix d(3, kInfCost);
  for (std::uint32_t u = 0; u < 3; ++u) d(u, u) = 0;
  d(0, 1) = 1;
  d(0, 2) = 2;
  d(1, 2) = 1;
  return d;
}

const std::vector<GraphEdge> kTriangleEssential = {{0, 1, 1}, {1, 2, 1}};

SquareMatrix RandomCosts(std::uint32_t n, double density, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> w(1, 10), p(0, 1);
  SquareMatrix c(n, kInfCost);
  for (std::uint32_t u = 0; u < n; ++u)
    for (std::uint32_t v = 0; v < n; ++v)
      if (u != v && p(rng) < density) c(u, v) = static_cast<float>(w(rng));
  return c;
}

TEST(VerifyGraph, DenseDijkstraKnownAnswer) {
  std::vector<double> d;
  DenseDijkstra(TriangleCosts(), 0, d);
  EXPECT_EQ(d, (std::vector<double>{0, 1, 2}));
  DenseDijkstra(TriangleCosts(), 2, d);
  EXPECT_EQ(d[2], 0);
  EXPECT_TRUE(std::isinf(d[0]) && std::isinf(d[1]));
}

TEST(VerifyGraph, ACorrectEssentialGraphHasNoMismatch) {
  auto r = VerifyShortestDistances(TriangleCosts(), kTriangleEssential, TriangleDistances());
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->pairs, 6u);
  EXPECT_EQ(r->mismatches, 0u);
  EXPECT_EQ(r->unreachable_pairs, 3u);  // 1 -> 0, 2 -> 0, 2 -> 1
  EXPECT_EQ(r->max_relative_error, 0);
  EXPECT_TRUE(r->listed.empty());
}

TEST(VerifyGraph, ARemovedEssentialEdgeIsFound) {
  // Without 1 -> 2, the essential edges reach 2 from neither 0 nor 1.
  auto r = VerifyShortestDistances(TriangleCosts(), {{0, 1, 1}}, TriangleDistances());
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->mismatches, 2u);
  ASSERT_EQ(r->listed.size(), 2u);
  EXPECT_EQ(r->listed[0].u, 0u);
  EXPECT_EQ(r->listed[0].v, 2u);
  EXPECT_EQ(r->listed[0].reference, 2);
  EXPECT_EQ(r->listed[0].stored, 2);
  EXPECT_TRUE(std::isinf(r->listed[0].essential));
  EXPECT_EQ(r->listed[1].u, 1u);
  EXPECT_EQ(r->listed[1].v, 2u);
}

TEST(VerifyGraph, AnAlteredStoredDistanceIsFoundBeyondTheTolerance) {
  SquareMatrix d = TriangleDistances();
  d(0, 2) = 2.5f;
  auto r = VerifyShortestDistances(TriangleCosts(), kTriangleEssential, d);
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->mismatches, 1u);
  ASSERT_EQ(r->listed.size(), 1u);
  EXPECT_EQ(r->listed[0].stored, 2.5);
  EXPECT_EQ(r->listed[0].essential, 2);
  EXPECT_NEAR(r->max_relative_error, 0.25, 1e-12);

  d(0, 2) = 2 * (1 + 4e-6f);  // inside the relative tolerance 1e-5
  r = VerifyShortestDistances(TriangleCosts(), kTriangleEssential, d);
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->mismatches, 0u);
  EXPECT_GT(r->max_relative_error, 0);
  d(0, 2) = 2 * (1 + 4e-5f);
  r = VerifyShortestDistances(TriangleCosts(), kTriangleEssential, d);
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->mismatches, 1u);

  d = TriangleDistances();
  d(2, 0) = 7;  // a stored path where there is none
  r = VerifyShortestDistances(TriangleCosts(), kTriangleEssential, d);
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->mismatches, 1u);
  EXPECT_EQ(r->max_relative_error, 0);  // unreachable pairs have no relative error
}

TEST(VerifyGraph, BothEssentialGraphMethodsPassAndEveryRemovedEdgeIsFound) {
  const SquareMatrix c = RandomCosts(60, 0.15, 7);
  for (ApspMethod m : {ApspMethod::kHiddenPaths, ApspMethod::kDense}) {
    EssentialGraphOptions o;
    o.method = m;
    auto g = BuildEssentialGraph(c, o);
    ASSERT_THAT(g, IsOk());
    VerifyOptions vo;
    vo.threads = 3;
    auto r = VerifyShortestDistances(c, g->edges, g->dist, vo);
    ASSERT_THAT(r, IsOk());
    EXPECT_EQ(r->pairs, 60u * 59u);
    EXPECT_EQ(r->mismatches, 0u) << ApspMethodName(m);
    EXPECT_EQ(r->unreachable_pairs, UnreachablePairs(g->dist));
    EXPECT_LT(r->max_relative_error, 1e-6);
    // Real-valued random costs have no ties: every essential edge is the only shortest path of its pair.
    for (std::size_t k = 0; k < g->edges.size(); k += 37) {
      std::vector<GraphEdge> fewer = g->edges;
      fewer.erase(fewer.begin() + static_cast<std::ptrdiff_t>(k));
      auto bad = VerifyShortestDistances(c, fewer, g->dist, vo);
      ASSERT_THAT(bad, IsOk());
      EXPECT_GT(bad->mismatches, 0u) << "edge " << k;
    }
  }
}

TEST(VerifyGraph, TheReportDoesNotDependOnTheThreadCount) {
  const SquareMatrix c = RandomCosts(80, 0.1, 3);
  auto g = BuildEssentialGraph(c);
  ASSERT_THAT(g, IsOk());
  std::vector<GraphEdge> fewer(g->edges.begin() + 40, g->edges.end());
  VerifyOptions one, four;
  one.threads = 1;
  four.threads = 4;
  one.max_listed = four.max_listed = 5;
  auto a = VerifyShortestDistances(c, fewer, g->dist, one);
  auto b = VerifyShortestDistances(c, fewer, g->dist, four);
  ASSERT_THAT(a, IsOk());
  ASSERT_THAT(b, IsOk());
  EXPECT_GT(a->mismatches, 5u);
  EXPECT_EQ(a->mismatches, b->mismatches);
  EXPECT_EQ(a->unreachable_pairs, b->unreachable_pairs);
  EXPECT_EQ(a->max_relative_error, b->max_relative_error);
  ASSERT_EQ(a->listed.size(), 5u);
  ASSERT_EQ(b->listed.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(a->listed[k].u, b->listed[k].u);
    EXPECT_EQ(a->listed[k].v, b->listed[k].v);
  }
  for (std::size_t k = 1; k < 5; ++k)  // the first mismatches in (u, v) order
    EXPECT_LT(std::pair(a->listed[k - 1].u, a->listed[k - 1].v), std::pair(a->listed[k].u, a->listed[k].v));
}

TEST(VerifyGraph, BadInputsAndCancellation) {
  EXPECT_THAT(VerifyShortestDistances(TriangleCosts(), kTriangleEssential, SquareMatrix(4, 0)),
              StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(VerifyShortestDistances(TriangleCosts(), {{0, 3, 1}}, TriangleDistances()),
              StatusIs(StatusCode::kInvalidArgument));
  const std::atomic<bool> cancel{true};
  VerifyOptions o;
  o.cancel = &cancel;
  EXPECT_THAT(VerifyShortestDistances(TriangleCosts(), kTriangleEssential, TriangleDistances(), o),
              StatusIs(StatusCode::kCancelled));
}

TEST(GraphInfoFigures, UnreachablePairsKnownAnswer) {
  EXPECT_EQ(UnreachablePairs(TriangleDistances()), 3u);
  EXPECT_EQ(UnreachablePairs(SquareMatrix(4, 0)), 0u);
  EXPECT_EQ(UnreachablePairs(SquareMatrix(4, kInfCost)), 12u);  // the diagonal does not count
}

TEST(GraphInfoFigures, EssentialMeanOverTheBaselinesPairsIsRecordedAndStored) {
  const SquareMatrix d = testing::TinyDistances();
  GraphBuildOptions opt;
  opt.params.l_min = 2;
  opt.params.l_max = 3;
  opt.params.alpha_relative = 0.1;
  auto g = BuildGraphFromDistances(d, testing::TinyLayout(), opt);
  ASSERT_THAT(g, IsOk());
  ASSERT_GT(g->baseline_common_pairs, 0u);
  // The same mean from scratch: the baseline on the same costs, the essential distances on its pairs.
  TransitionOptions to;
  to.l_min = 2;
  to.l_max = 3;
  to.alpha = g->params.alpha;
  auto costs = ComputeTransitionCosts(d, testing::TinyLayout(), to);
  ASSERT_THAT(costs, IsOk());
  const MotionGraph mg = BuildMotionGraph(*costs, testing::TinyLayout(), opt.baseline_options);
  double sum = 0;
  std::uint64_t pairs = 0;
  for (std::uint32_t u = 0; u < 12; ++u)
    for (std::uint32_t v = 0; v < 12; ++v)
      if (u != v && mg.dist(u, v) < kInfCost) sum += g->graph.dist(u, v), ++pairs;
  EXPECT_EQ(pairs, g->baseline_common_pairs);
  EXPECT_DOUBLE_EQ(g->baseline_essential_mean_cost, sum / double(pairs));
  // Shortest paths cost no more than the baseline's on the same pairs.
  EXPECT_LE(g->baseline_essential_mean_cost, g->baseline.mean_path_cost);

  auto back = DecodeGraph(EncodeGraph(*g), "tiny.esg");
  ASSERT_THAT(back, IsOk());
  EXPECT_EQ(back->baseline_essential_mean_cost, g->baseline_essential_mean_cost);
  // A graph whose baseline connects no pair stores nothing and reads 0.
  BuiltGraph none = testing::TinyGraph();
  ASSERT_EQ(none.baseline_common_pairs, 0u);
  back = DecodeGraph(EncodeGraph(none), "none.esg");
  ASSERT_THAT(back, IsOk());
  EXPECT_EQ(back->baseline_essential_mean_cost, 0);
}

}  // namespace
}  // namespace essgraph
