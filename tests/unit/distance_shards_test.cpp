// The distance matrix in shards (distance_shards.h): the plan covers every row once with balanced pairs,
// the rows of any range are the full matrix's bits, and shard files are checked before they count.
#include "essgraph/metric/distance_shards.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>

#include "essgraph/data/builtin.h"
#include "essgraph/graph/graph_build.h"
#include "status_matchers.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;

/// A small dataset of the built-in character: its first `frames` frames.
Dataset Small(std::uint32_t frames) {
  Dataset ds = BuiltinDataset();
  Clip& c = ds.clips[0];
  Clip cut = c;
  cut.positions.clear();
  cut.num_frames = 0;
  for (std::uint32_t f = 0; f < frames && f < c.num_frames; ++f) cut.append_frame(FramePositions(c.frame(f)));
  ds.clips = {cut};
  return ds;
}

fs::path FreshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("essgraph_shards_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  return d;
}

TEST(DistanceShards, PlanCoversEveryRowOnceWithBalancedPairs) {
  for (std::uint32_t n : {2u, 3u, 17u, 490u, 20000u})
    for (std::uint32_t count : {1u, 2u, 3u, 8u, 64u}) {
      std::uint64_t pairs = 0;
      std::uint32_t next = 0;
      const double share = double(DistanceMatrix::PackedSize(n)) / count;
      for (std::uint32_t k = 0; k < count; ++k) {
        const ShardRange r = PlanShard(n, k, count);
        EXPECT_EQ(r.row_begin, next) << n << " " << count << " " << k;
        EXPECT_LE(r.row_begin, r.row_end);
        next = r.row_end;
        pairs += r.pairs;
        // Within one row's pairs (at most n - 1) of the even share.
        EXPECT_LE(std::abs(double(r.pairs) - share), double(n)) << n << " " << count << " " << k;
      }
      EXPECT_EQ(next, n);
      EXPECT_EQ(pairs, DistanceMatrix::PackedSize(n));
    }
  EXPECT_EQ(ShardFileName(3, 8), "distances-0003-of-0008.egs");
}

TEST(DistanceShards, RowsOfAnyRangeAreTheFullMatrixBits) {
  const Dataset ds = Small(41);
  auto full = ComputeDistanceMatrix(ds);
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  for (auto [a, b] : {std::pair{0u, 41u}, {0u, 1u}, {5u, 22u}, {17u, 18u}, {40u, 41u}, {12u, 12u}}) {
    auto rows = ComputeDistanceRows(ds, a, b);
    ASSERT_TRUE(rows.ok()) << rows.status().ToString();
    const std::uint64_t first = DistanceMatrix::PairsBeforeRow(41, a);
    ASSERT_EQ(rows->size(), DistanceMatrix::PairsBeforeRow(41, b) - first);
    EXPECT_TRUE(std::equal(rows->begin(), rows->end(), full->packed().begin() + std::ptrdiff_t(first)))
        << a << "-" << b;
  }
  EXPECT_THAT(ComputeDistanceRows(ds, 3, 42).status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(ComputeDistanceRows(ds, 9, 8).status(), StatusIs(StatusCode::kInvalidArgument));
}

TEST(DistanceShards, AssembledShardsAreTheMatrixAndEveryBadShardIsRefused) {
  const Dataset ds = Small(37);
  auto full = ComputeDistanceMatrix(ds);
  ASSERT_TRUE(full.ok());
  const fs::path dir = FreshDir("assemble");
  EXPECT_THAT(AssembleDistanceShards(ds, dir).status(), StatusIs(StatusCode::kNotFound));
  for (std::uint32_t k : {0u, 2u}) ASSERT_TRUE(ComputeDistanceShard(ds, k, 3, dir).ok());
  auto partial = AssembleDistanceShards(ds, dir);
  EXPECT_THAT(partial.status(), StatusIs(StatusCode::kNotFound));
  EXPECT_NE(partial.status().message().find("1 of 3 shards missing (1)"), std::string::npos)
      << partial.status().ToString();
  auto one = ComputeDistanceShard(ds, 1, 3, dir);
  ASSERT_TRUE(one.ok());
  EXPECT_FALSE(one->kept);
  auto again = ComputeDistanceShard(ds, 1, 3, dir);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->kept);
  auto m = AssembleDistanceShards(ds, dir);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_TRUE(std::equal(m->packed().begin(), m->packed().end(), full->packed().begin()));

  // Another dataset (one frame fewer) is refused by every shard.
  const Dataset other = Small(36);
  EXPECT_THAT(AssembleDistanceShards(other, dir).status(), StatusIs(StatusCode::kFailedPrecondition));
  // Shards of two counts in one folder.
  ASSERT_TRUE(ComputeDistanceShard(ds, 0, 2, dir).ok());
  EXPECT_THAT(AssembleDistanceShards(ds, dir).status(), StatusIs(StatusCode::kFailedPrecondition));
  fs::remove(dir / ShardFileName(0, 2));
  // A flipped byte: DATA_LOSS naming the file, and the shard command recomputes it.
  const fs::path f = dir / ShardFileName(1, 3);
  {
    std::fstream io(f, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(std::streamoff(fs::file_size(f) / 2));
    io.put('\x5a');
  }
  auto damaged = AssembleDistanceShards(ds, dir);
  EXPECT_THAT(damaged.status(), StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(damaged.status().message().find(f.filename().string()), std::string::npos) << damaged.status().ToString();
  auto repaired = ComputeDistanceShard(ds, 1, 3, dir);
  ASSERT_TRUE(repaired.ok());
  EXPECT_FALSE(repaired->kept);
  EXPECT_TRUE(AssembleDistanceShards(ds, dir).ok());
  EXPECT_THAT(ComputeDistanceShard(ds, 3, 3, dir).status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(ComputeDistanceShard(ds, 0, 0, dir).status(), StatusIs(StatusCode::kInvalidArgument));
  fs::remove_all(dir);
}

TEST(DistanceShards, AGraphBuiltFromAssembledShardsIsTheGraphBuiltInOneGo) {
  const Dataset ds = Small(60);
  const fs::path dir = FreshDir("graph");
  for (std::uint32_t k = 0; k < 4; ++k) ASSERT_TRUE(ComputeDistanceShard(ds, k, 4, dir).ok());
  auto m = AssembleDistanceShards(ds, dir);
  ASSERT_TRUE(m.ok());
  GraphBuildOptions opt;
  opt.baseline = false;
  auto single = BuildGraph(ds, opt);
  opt.distances = &*m;
  auto sharded = BuildGraph(ds, opt);
  ASSERT_TRUE(single.ok() && sharded.ok());
  EXPECT_EQ(GraphContentHash(*single), GraphContentHash(*sharded));
  const Dataset other = Small(59);
  EXPECT_THAT(BuildGraph(other, opt).status(), StatusIs(StatusCode::kInvalidArgument));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace essgraph
