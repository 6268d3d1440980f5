// BVH files as datasets through the public loader: several clips on one template give ONE dataset.
#include <gtest/gtest.h>

#include <fstream>

#include "essgraph/data/dataset_loader.h"
#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;

fs::path BandaiManifest(const std::string& tmpl) {
  const fs::path b = testing::SharedData() / "mocap/bandai";
  const fs::path m = testing::ScratchDir() / "bandai.json";
  std::ofstream(m) << R"({"name": "bandai", "units": "cm", "fps": 30, "template": )" << tmpl << R"(,
    "clips": [
      {"name": "walk", "bvh": ")"
                   << (b / "dataset-2_walk_normal_001.bvh").string() << R"(", "labels": ["walk"]},
      {"name": "run", "bvh": ")"
                   << (b / "dataset-2_run_normal_001.bvh").string() << R"(", "labels": ["run"]},
      {"name": "left", "bvh": ")"
                   << (b / "dataset-2_walk-turn-left_normal_001.bvh").string()
                   << R"(", "labels": ["walk", "turn_left"]},
      {"name": "right", "bvh": ")"
                   << (b / "dataset-2_walk-turn-right_normal_001.bvh").string()
                   << R"(", "labels": ["walk", "turn_right"],
       "first_frame": 10, "last_frame": 69}]})";
  return m;
}

void ExpectOneHumanDataset(const Dataset& ds, std::uint32_t vertices) {
  ASSERT_EQ(ds.clips.size(), 4u);
  EXPECT_EQ(ds.num_vertices(), vertices);
  EXPECT_TRUE(ValidateDataset(ds).ok());
  EXPECT_EQ(ds.clips[0].labels, std::vector<std::string>{"walk"});
  EXPECT_EQ(ds.clips[2].labels, (std::vector<std::string>{"walk", "turn_left"}));
  EXPECT_EQ(ds.clips[0].num_frames, 273u);
  EXPECT_EQ(ds.clips[3].num_frames, 60u) << "frame range 10..69";
  for (const Clip& c : ds.clips) {
    EXPECT_EQ(c.num_vertices, vertices);
    EXPECT_DOUBLE_EQ(c.fps, 30);
  }
  const auto [lo, hi] = BoundingBox(ds);
  EXPECT_NEAR(lo.y(), 0.0, 0.01) << "feet on the floor";
  EXPECT_GT(hi.y(), 1.5);
  EXPECT_LT(hi.y(), 2.0);
  // The walk covers metres: the centroid moves about 10 m along the capture.
  const Eigen::Vector3d a = FrameCentroid(ds.clips[0].frame(0)), b = FrameCentroid(ds.clips[0].frame(272));
  EXPECT_GT(Eigen::Vector2d(b.x() - a.x(), b.z() - a.z()).norm(), 8.0);
}

TEST(BvhDataset, BandaiClipsOnMakeHumanAreOneDataset) {
  ESSGRAPH_REQUIRE_PATH(testing::SharedData() / "mocap/bandai");
  ESSGRAPH_REQUIRE_PATH(testing::SharedData() / "template/makehuman");
  const std::string tmpl = R"({"makehuman": ")" + (testing::SharedData() / "template/makehuman").string() + R"("})";
  auto ds = LoadDataset(BandaiManifest(tmpl).string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ExpectOneHumanDataset(*ds, 13380);
  EXPECT_EQ(ds->topology.num_triangles(), 26756u);
}

TEST(BvhDataset, BandaiClipsOnTheGeneratedBodyAreOneDataset) {
  ESSGRAPH_REQUIRE_PATH(testing::SharedData() / "mocap/bandai");
  auto ds = LoadDataset(BandaiManifest(R"("generated")").string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ExpectOneHumanDataset(*ds, ds->num_vertices());
  const TopologyReport t = AnalyseTopology(ds->topology);
  EXPECT_TRUE(t.watertight());
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_GT(ds->topology.num_triangles(), 3000u);
}

TEST(BvhDataset, AnyBvhFileBecomesADataset) {
  const fs::path cmu = testing::SharedData() / "mocap/cmu/131_01.bvh";
  ESSGRAPH_REQUIRE_PATH(cmu);
  LoadOptions o;
  o.fps = 30;
  o.labels = {"walk"};
  auto ds = LoadDataset(cmu.string(), o);
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ASSERT_EQ(ds->clips.size(), 1u);
  EXPECT_EQ(ds->clips[0].num_frames, 249u) << "994 frames at 120 fps resampled to 30";
  EXPECT_EQ(ds->clips[0].labels, std::vector<std::string>{"walk"});
  EXPECT_TRUE(AnalyseTopology(ds->topology).watertight());
  const auto [lo, hi] = BoundingBox(*ds);
  EXPECT_GT(hi.y() - lo.y(), 1.4);
}

TEST(BvhDataset, MismatchedSkeletonsAndBadFilesAreRefused) {
  const fs::path b = testing::SharedData() / "mocap/bandai/dataset-2_walk_normal_001.bvh";
  const fs::path cmu = testing::SharedData() / "mocap/cmu/131_01.bvh";
  ESSGRAPH_REQUIRE_PATH(b);
  ESSGRAPH_REQUIRE_PATH(cmu);
  const fs::path dir = testing::ScratchDir();
  std::ofstream(dir / "mixed.json") << R"({"units": "auto", "clips": [{"bvh": ")" << b.string() << R"("}, {"bvh": ")"
                                    << cmu.string() << R"("}]})";
  auto mixed = LoadDataset((dir / "mixed.json").string());
  ASSERT_FALSE(mixed.ok());
  EXPECT_NE(mixed.status().message().find("one skeleton per dataset"), std::string::npos) << mixed.status().ToString();
  std::ofstream(dir / "bad.bvh") << "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
                                    "End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0\n0 0 0\n0 0 0\n";
  auto bad = LoadDataset((dir / "bad.bvh").string());
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_NE(bad.status().message().find("bad.bvh"), std::string::npos) << bad.status().ToString();
}

TEST(Builtin, LoadsThroughTheLoaderAsBuiltin) {
  auto ds = LoadDataset("builtin");
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  EXPECT_EQ(ds->name, "builtin");
  EXPECT_GE(ds->clips.size(), 6u);
  auto again = LoadDataset("builtin");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(ds->clips[0].positions, again->clips[0].positions);
}

}  // namespace
}  // namespace essgraph
