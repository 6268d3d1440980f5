#include "essgraph/graph/graph_file.h"

#include <gtest/gtest.h>

#include "essgraph/util/file_util.h"
#include "test_data.h"

namespace essgraph {
namespace {

BuiltGraph TinyGraph() {
  FrameLayout layout;
  layout.clip_first = {0, 6};
  layout.clip_frames = {6, 6};
  layout.clip_cyclic = {true, false};
  for (std::uint32_t f = 0; f < 12; ++f) layout.clip_of.push_back(f / 6);
  SquareMatrix d(12, 0);
  for (std::uint32_t a = 0; a < 12; ++a)
    for (std::uint32_t b = 0; b < 12; ++b)
      d(a, b) = (a / 6 == b / 6) ? 0.5f * std::abs(int(a % 6) - int(b % 6)) : 0.2f + 0.1f * std::abs(int(a % 6) - int(b % 6));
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
        g.warp.push_back({static_cast<std::uint8_t>(s.src - edge.u), static_cast<std::uint8_t>(s.dst - (edge.v + 1 - det.l_dst))});
      det.warp_len = static_cast<std::uint32_t>(g.warp.size()) - det.warp_begin;
    }
    g.details.push_back(det);
  }
  g.stats = ComputeGraphStats(12, g.graph.edges, g.graph.dist, &*t);
  return g;
}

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
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  }
  for (std::size_t n : {std::size_t{0}, std::size_t{39}, bytes.size() / 2, bytes.size() - 8}) {
    auto r = DecodeGraph(std::span(bytes.data(), n), "g");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
  }
  GraphParams other = g.params;
  other.alpha_relative = 0.2;
  EXPECT_EQ(CheckGraphMatches(g, g.dataset_hash, g.clip_frames, other).code(), StatusCode::kFailedPrecondition);
  const Status stale = CheckGraphMatches(g, 42, g.clip_frames, g.params);
  EXPECT_EQ(stale.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(stale.message().find("stale"), std::string::npos);
  EXPECT_EQ(ReadGraphFile(testing::ScratchDir() / "none.esg").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace essgraph
