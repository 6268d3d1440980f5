// Golden files for the two binary file formats, `.esd` (dataset) and `.esg` (graph): the bytes written
// for a small dataset and a small graph made in code must equal the committed files, and the committed
// files must still read back to the same content. An unintended format change fails here; an intended
// one bumps the format version and regenerates with
//   ESSGRAPH_REGENERATE_GOLDEN=1 build/tests/essgraph_unit_tests --gtest_filter='FileGolden.*'
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "essgraph/data/dataset_file.h"
#include "essgraph/graph/graph_file.h"
#include "golden.h"
#include "status_matchers.h"
#include "tiny_graph.h"

namespace essgraph {
namespace {

const std::filesystem::path kGoldenDir = ESSGRAPH_UNIT_GOLDEN_DIR;

/// A tetrahedron in two clips (3 and 2 frames), with labels, rates and a cyclic flag.
Dataset TinyDataset() {
  Dataset ds;
  ds.name = "tiny";
  ds.source = "made in code";
  ds.source_units = "cm";
  ds.source_up = "z";
  ds.topology.num_vertices = 4;
  ds.topology.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  for (int c = 0; c < 2; ++c) {
    Clip clip;
    clip.name = c == 0 ? "walk" : "jump";
    clip.fps = c == 0 ? 30 : 24;
    clip.labels = c == 0 ? std::vector<std::string>{"walk", "turn_left"} : std::vector<std::string>{"jump"};
    clip.cyclic = c == 0;
    clip.num_vertices = 4;
    for (int f = 0; f < 3 - c; ++f) {
      FramePositions p(4, 3);
      p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
      p.col(0).array() += 0.25f * float(f) + float(c);
      p(3, 1) = 0.1f * float(f);
      clip.append_frame(p);
    }
    ds.clips.push_back(std::move(clip));
  }
  return ds;
}

/// testing::TinyGraph with its timings zeroed (the only values that differ between builds).
BuiltGraph TinyGraphWithoutTimings() {
  BuiltGraph g = testing::TinyGraph();
  g.graph.build_seconds = 0;
  g.stats.build_seconds = 0;
  g.dataset_source = "builtin";
  return g;
}

TEST(FileGolden, DatasetFileBytesAreStable) {
  const Dataset ds = TinyDataset();
  ASSERT_THAT(ValidateDataset(ds), IsOk());
  const std::vector<std::uint8_t> golden = testing::CompareGoldenBytes(kGoldenDir / "tiny.esd", EncodeDataset(ds));
  if (golden.empty()) return;
  auto back = DecodeDataset(golden, "tiny.esd");
  ASSERT_THAT(back, IsOk());
  EXPECT_EQ(back->name, ds.name);
  EXPECT_EQ(back->source_units, "cm");
  EXPECT_EQ(back->source_up, "z");
  EXPECT_EQ(back->topology, ds.topology);
  ASSERT_EQ(back->clips.size(), 2u);
  for (std::size_t c = 0; c < 2; ++c) {
    EXPECT_EQ(back->clips[c].name, ds.clips[c].name);
    EXPECT_EQ(back->clips[c].fps, ds.clips[c].fps);
    EXPECT_EQ(back->clips[c].labels, ds.clips[c].labels);
    EXPECT_EQ(back->clips[c].cyclic, ds.clips[c].cyclic);
    EXPECT_EQ(back->clips[c].positions, ds.clips[c].positions);
  }
  EXPECT_EQ(DatasetContentHash(*back), DatasetContentHash(ds));
}

TEST(FileGolden, GraphFileBytesAreStable) {
  const BuiltGraph g = TinyGraphWithoutTimings();
  ASSERT_GT(g.warp.size(), 0u);
  const std::vector<std::uint8_t> golden = testing::CompareGoldenBytes(kGoldenDir / "tiny.esg", EncodeGraph(g));
  if (golden.empty()) return;
  auto back = DecodeGraph(golden, "tiny.esg");
  ASSERT_THAT(back, IsOk());
  EXPECT_EQ(back->dataset_name, g.dataset_name);
  EXPECT_EQ(back->dataset_source, g.dataset_source);
  EXPECT_EQ(back->dataset_hash, g.dataset_hash);
  EXPECT_EQ(back->clip_frames, g.clip_frames);
  EXPECT_EQ(back->graph.edges, g.graph.edges);
  EXPECT_EQ(back->warp, g.warp);
  ASSERT_EQ(back->details.size(), g.details.size());
  for (std::size_t k = 0; k < g.details.size(); ++k) {
    EXPECT_EQ(back->details[k].kind, g.details[k].kind);
    EXPECT_EQ(back->EdgeWarp(k), g.EdgeWarp(k));
  }
  EXPECT_EQ(back->graph.dist.n, g.graph.dist.n);
  EXPECT_EQ(back->graph.dist.v, g.graph.dist.v);  // +inf compares equal to +inf
  EXPECT_EQ(back->graph.next, g.graph.next);
}

}  // namespace
}  // namespace essgraph
