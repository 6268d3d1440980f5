#include "essgraph/graph/graph_file.h"

#include <gtest/gtest.h>

#include <cmath>

#include "essgraph/util/file_util.h"
#include "status_matchers.h"
#include "test_data.h"
#include "tiny_graph.h"

namespace essgraph {
namespace {

using testing::TinyGraph;

TEST(GraphFile, RoundTripsEverything) {
  const BuiltGraph g = TinyGraph();
  ASSERT_GT(g.warp.size(), 0u);
  const auto path = testing::ScratchDir() / "g.esg";
  ASSERT_TRUE(WriteGraphFile(g, path).ok());
  auto back = ReadGraphFile(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->dataset_name, "tiny");
  EXPECT_EQ(back->dataset_hash, g.dataset_hash);
  EXPECT_EQ(back->graph.edges, g.graph.edges);
  EXPECT_EQ(back->graph.dist.v, g.graph.dist.v);
  EXPECT_EQ(back->graph.next, g.graph.next);
  EXPECT_EQ(back->warp, g.warp);
  EXPECT_EQ(back->stats.edges, g.stats.edges);
  EXPECT_EQ(back->params.alpha_relative, 0.1);
  for (std::size_t k = 0; k < g.graph.edges.size(); ++k) EXPECT_EQ(back->EdgeWarp(k), g.EdgeWarp(k));
  const auto& e0 = g.graph.edges[3];
  EXPECT_EQ(back->FindEdge(e0.u, e0.v), 3);
  EXPECT_TRUE(CheckGraphMatches(*back, g.dataset_hash, g.clip_frames, g.params).ok());
}

TEST(GraphFile, CorruptTruncatedAndStaleFilesAreRefused) {
  const BuiltGraph g = TinyGraph();
  const std::vector<std::uint8_t> bytes = EncodeGraph(g);
  for (std::size_t i = 0; i < bytes.size(); i += 13) {
    std::vector<std::uint8_t> bad = bytes;
    bad[i] ^= 0x01;
    auto r = DecodeGraph(bad, "g");
    ASSERT_FALSE(r.ok()) << i;
    EXPECT_THAT(r.status(), StatusIs(StatusCode::kDataLoss));
  }
  for (std::size_t n : {std::size_t{0}, std::size_t{39}, bytes.size() / 2, bytes.size() - 8}) {
    auto r = DecodeGraph(std::span(bytes.data(), n), "g");
    ASSERT_FALSE(r.ok());
    EXPECT_THAT(r.status(), StatusIs(StatusCode::kDataLoss)) << r.status().ToString();
  }
  GraphParams other = g.params;
  other.alpha_relative = 0.2;
  EXPECT_THAT(CheckGraphMatches(g, g.dataset_hash, g.clip_frames, other), StatusIs(StatusCode::kFailedPrecondition));
  const Status stale = CheckGraphMatches(g, 42, g.clip_frames, g.params);
  EXPECT_THAT(stale, StatusIs(StatusCode::kFailedPrecondition));
  EXPECT_NE(stale.message().find("stale"), std::string::npos);
  EXPECT_THAT(ReadGraphFile(testing::ScratchDir() / "none.esg").status(), StatusIs(StatusCode::kNotFound));
}

TEST(GraphFile, AGraphWithoutTransitionsRoundTrips) {
  // No transition edge, so no warp steps: the decoder copied zero bytes into an empty vector's null data()
  // (undefined behaviour, reported by UBSan in the sanitizer tree).
  BuiltGraph g = TinyGraph();
  BuiltGraph originals = g;
  originals.graph.edges.clear();
  originals.details.clear();
  originals.warp.clear();
  for (std::size_t k = 0; k < g.graph.edges.size(); ++k)
    if (g.details[k].kind == EdgeKind::kOriginal) {
      originals.graph.edges.push_back(g.graph.edges[k]);
      originals.details.push_back(g.details[k]);
    }
  ASSERT_LT(originals.graph.edges.size(), g.graph.edges.size());
  originals.graph.IndexEdges();
  auto back = DecodeGraph(EncodeGraph(originals), "g.esg");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->graph.edges, originals.graph.edges);
  EXPECT_TRUE(back->warp.empty());
}

TEST(GraphFile, ContentHashIsTheGraphNotItsTimings) {
  const BuiltGraph g = TinyGraph();
  const std::uint64_t h = GraphContentHash(g);
  auto back = DecodeGraph(EncodeGraph(g), "g.esg");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(GraphContentHash(*back), h) << "the file holds the whole graph";
  BuiltGraph timed = g;
  timed.distance_seconds += 1;
  timed.graph.build_seconds += 1;
  EXPECT_EQ(GraphContentHash(timed), h);
  // One ulp of one edge cost, one first hop, one distance, one warp step, the parameters: another graph.
  std::vector<BuiltGraph> changed(5, g);
  changed[0].graph.edges[2].cost = std::nextafter(g.graph.edges[2].cost, 1e9f);
  changed[1].graph.next[1] = g.graph.next[1] == 0 ? 1 : 0;
  changed[2].graph.dist.v[5] = std::nextafter(g.graph.dist.v[5], 1e9f);
  changed[3].warp[0][1] ^= 1;
  changed[4].params.alpha_relative *= 2;
  for (std::size_t i = 0; i < changed.size(); ++i) EXPECT_NE(GraphContentHash(changed[i]), h) << i;
}

}  // namespace
}  // namespace essgraph
