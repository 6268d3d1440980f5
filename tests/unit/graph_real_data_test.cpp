// The essential graph on real captures: the horse gallop (cyclic) and the horse poses, one topology.
#include <gtest/gtest.h>

#include <fstream>

#include "essgraph/data/dataset_loader.h"
#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/graph_build.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_stats.h"
#include "essgraph/metric/distance_matrix.h"
#include "test_data.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;

StatusOr<Dataset> Horse() {
  const fs::path root = testing::ExtractedData();
  const fs::path manifest = fs::temp_directory_path() / "essgraph_tests_horse.json";
  std::ofstream(manifest) << R"({"name": "horse", "clips": [
      {"name": "gallop", "frames": ")" +
                                 (root / "horse-gallop").string() + R"(", "labels": ["gallop"], "cyclic": true},
      {"name": "poses", "frames": ")" +
                                 (root / "horse-poses").string() + R"(", "fps": 30, "labels": ["pose"]}]})";
  return LoadDataset(manifest.string());
}

SquareMatrix Full(const DistanceMatrix& p) {
  SquareMatrix d(p.size(), 0);
  for (std::uint32_t u = 0; u < p.size(); ++u)
    for (std::uint32_t v = 0; v < p.size(); ++v) d(u, v) = p(u, v);
  return d;
}

TEST(GraphRealData, HorseEssentialGraphPreservesEveryShortestDistance) {
  ESSGRAPH_REQUIRE_PATH(testing::ExtractedData() / "horse-gallop");
  auto ds = Horse();
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  auto packed = ComputeDistanceMatrix(*ds);
  ASSERT_TRUE(packed.ok());
  const SquareMatrix d = Full(*packed);
  const double scale = MedianDistance(d);
  ASSERT_GT(scale, 0);
  const FrameLayout layout = FrameLayout::Of(*ds);
  for (double alpha_rel : {0.01, 0.05, 0.3}) {
    TransitionOptions to;
    to.l_min = 3;
    to.l_max = 8;
    to.alpha = alpha_rel * scale;
    auto costs = ComputeTransitionCosts(d, layout, to);
    ASSERT_TRUE(costs.ok());
    std::vector<GraphEdge> all;
    for (std::uint32_t u = 0; u < d.n; ++u)
      for (std::uint32_t v = 0; v < d.n; ++v)
        if (u != v && costs->cost(u, v) < kInfCost) all.push_back({u, v, costs->cost(u, v)});
    const SquareMatrix truth = AllPairsOnEdges(d.n, all);
    EssentialGraphOptions hp, dense;
    hp.method = ApspMethod::kHiddenPaths;
    dense.method = ApspMethod::kDense;
    auto a = BuildEssentialGraph(costs->cost, hp);
    auto b = BuildEssentialGraph(costs->cost, dense);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->edges.size(), b->edges.size()) << alpha_rel;
    const SquareMatrix kept = AllPairsOnEdges(d.n, a->edges);
    std::size_t unreachable = 0;
    for (std::size_t k = 0; k < truth.v.size(); ++k) {
      if (truth.v[k] == kInfCost) {
        ++unreachable;
        ASSERT_EQ(kept.v[k], kInfCost);
        ASSERT_EQ(a->dist.v[k], kInfCost);
        continue;
      }
      ASSERT_NEAR(kept.v[k], truth.v[k], 1e-5 * std::max(1.f, truth.v[k]));
      ASSERT_NEAR(a->dist.v[k], truth.v[k], 1e-5 * std::max(1.f, truth.v[k]));
    }
    EXPECT_LT(unreachable, truth.v.size() / 4) << "most frames reach each other";
    const MotionGraph mg = BuildMotionGraph(*costs, layout);
    const GraphStats es = ComputeGraphStats(d.n, a->edges, a->dist, &*costs);
    // On pairs both graphs connect, the essential graph is never more expensive.
    for (std::size_t k = 0; k < truth.v.size(); ++k)
      if (mg.dist.v[k] < kInfCost) {
        ASSERT_LE(a->dist.v[k], mg.dist.v[k] * (1 + 1e-6));
      }
    EXPECT_GE(es.reachable_fraction, mg.stats.reachable_fraction);
    RecordProperty("alpha_" + std::to_string(alpha_rel) + "_edge_fraction", std::to_string(es.edge_fraction));
  }
}

TEST(GraphRealData, GraphIsInvariantToMovingAClipOnTheFloor) {
  ESSGRAPH_REQUIRE_PATH(testing::ExtractedData() / "horse-gallop");
  auto ds = Horse();
  ASSERT_TRUE(ds.ok());
  Dataset moved = *ds;
  // Turn the poses clip 70 degrees about +Y and move it 3 m: every pose distance stays the same, so the
  // graph keeps the same edges.
  const double c = std::cos(1.2217), s = std::sin(1.2217);
  Clip& poses = moved.clips[1];
  for (std::size_t i = 0; i < poses.positions.size(); i += 3) {
    const float x = poses.positions[i], z = poses.positions[i + 2];
    poses.positions[i] = static_cast<float>(c * x + s * z + 3.0);
    poses.positions[i + 2] = static_cast<float>(-s * x + c * z - 1.0);
  }
  GraphBuildOptions o;
  o.params.l_min = 3;
  o.params.l_max = 8;
  auto g1 = BuildGraph(*ds, o);
  auto g2 = BuildGraph(moved, o);
  ASSERT_TRUE(g1.ok() && g2.ok());
  EXPECT_NE(g1->dataset_hash, g2->dataset_hash);
  ASSERT_EQ(g1->graph.edges.size(), g2->graph.edges.size());
  for (std::size_t k = 0; k < g1->graph.edges.size(); ++k) {
    EXPECT_EQ(g1->graph.edges[k].u, g2->graph.edges[k].u);
    EXPECT_EQ(g1->graph.edges[k].v, g2->graph.edges[k].v);
    EXPECT_NEAR(g1->graph.edges[k].cost, g2->graph.edges[k].cost, 1e-4 * g1->params.distance_scale);
  }
}

}  // namespace
}  // namespace essgraph
