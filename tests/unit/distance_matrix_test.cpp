#include "essgraph/metric/distance_matrix.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <random>
#include <thread>
#include <utility>

#include "essgraph/data/dataset_loader.h"
#include "essgraph/metric/pose_distance.h"
#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

// A subdivided cube surface (n x n quads per face), as in pose_distance_test.cpp.
Dataset CubeDataset(int n, const std::vector<std::uint32_t>& clip_frames, std::uint32_t seed) {
  Dataset ds;
  ds.name = "cube";
  std::map<std::array<int, 3>, std::uint32_t> index;
  std::vector<Eigen::Vector3d> pts;
  auto vertex = [&](std::array<int, 3> ijk) {
    auto [it, inserted] = index.try_emplace(ijk, std::uint32_t(pts.size()));
    if (inserted) pts.emplace_back(2.0 * ijk[0] / n - 1, 2.0 * ijk[1] / n, 2.0 * ijk[2] / n - 1);
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side : {0, n})
      for (int u = 0; u < n; ++u)
        for (int v = 0; v < n; ++v) {
          auto corner = [&](int du, int dv) {
            std::array<int, 3> p{};
            p[axis] = side;
            p[(axis + 1) % 3] = u + du;
            p[(axis + 2) % 3] = v + dv;
            return vertex(p);
          };
          Triangle t1{corner(0, 0), corner(1, 0), corner(1, 1)}, t2{corner(0, 0), corner(1, 1), corner(0, 1)};
          if (side == 0) std::swap(t1[1], t1[2]), std::swap(t2[1], t2[2]);
          ds.topology.triangles.push_back(t1);
          ds.topology.triangles.push_back(t2);
        }
  ds.topology.num_vertices = std::uint32_t(pts.size());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-1, 1);
  for (std::size_t c = 0; c < clip_frames.size(); ++c) {
    Clip clip;
    clip.name = "clip" + std::to_string(c);
    clip.num_vertices = ds.topology.num_vertices;
    const double phase = uni(rng);
    for (std::uint32_t f = 0; f < clip_frames[c]; ++f) {
      // A swaying, twisting, walking cube with a little noise.
      const double t = 0.2 * f + phase;
      FramePositions p(pts.size(), 3);
      for (std::size_t i = 0; i < pts.size(); ++i) {
        Eigen::Vector3d v = pts[i];
        v = Eigen::AngleAxisd(0.4 * std::sin(t) * v.y(), Eigen::Vector3d::UnitY()) * v;
        v.x() += 0.15 * std::sin(1.3 * t) * v.y() * v.y();
        v += 0.01 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
        v = Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitY()) * v + Eigen::Vector3d(0.5 * t, 0, 0.1 * t);
        p.row(i) = v.cast<float>().transpose();
      }
      clip.append_frame(p);
    }
    ds.clips.push_back(std::move(clip));
  }
  return ds;
}

TEST(DistanceMatrix, StoresThePackedUpperTriangle) {
  DistanceMatrix m(5);
  EXPECT_EQ(m.size(), 5u);
  EXPECT_EQ(DistanceMatrix::PackedSize(5), 10u);
  EXPECT_EQ(m.packed().size(), 10u);
  EXPECT_EQ(m.bytes(), 40u);
  std::uint64_t expected = 0;
  for (std::uint32_t i = 0; i < 5; ++i)
    for (std::uint32_t j = i + 1; j < 5; ++j) EXPECT_EQ(m.Index(i, j), expected++);
  m.set(3, 1, 2.5f);
  EXPECT_EQ(m(1, 3), 2.5f);
  EXPECT_EQ(m(3, 1), 2.5f);
  EXPECT_EQ(m(FrameId(1), FrameId(3)), 2.5f);
  EXPECT_EQ(m(2, 2), 0.0f);
  EXPECT_EQ(DistanceMatrix::PackedSize(0), 0u);
  EXPECT_EQ(DistanceMatrix::PackedSize(1), 0u);
  EXPECT_EQ(DistanceMatrix::PackedSize(5000), 12497500u);
}

TEST(DistanceMatrix, EqualsPairwisePoseDistance) {
  const Dataset ds = CubeDataset(3, {7, 5}, 1);
  for (AlignmentWeights aw : {AlignmentWeights::kRestVertexArea, AlignmentWeights::kUniform}) {
    std::vector<double> w;
    if (aw == AlignmentWeights::kRestVertexArea) w = VertexAreaWeights(ds.topology, ds.clips[0].frame(0));
    DistanceMatrixOptions opt;
    opt.weights = aw;
    opt.threads = 2;
    opt.kernel = PoseKernel::kScalar;
    opt.compact_features = false;
    DistanceMatrixStats stats;
    auto m = ComputeDistanceMatrix(ds, opt, &stats);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    ASSERT_EQ(m->size(), 12u);
    EXPECT_EQ(stats.pairs, 66u);
    EXPECT_FALSE(stats.blocked);
    opt.compact_features = true;
    auto mc = ComputeDistanceMatrix(ds, opt);
    ASSERT_TRUE(mc.ok());
    opt.kernel = PoseKernel::kAuto;  // the batched kernel
    auto mk = ComputeDistanceMatrix(ds, opt);
    ASSERT_TRUE(mk.ok());
    double worst = 0, worst_kernel = 0;
    for (std::uint32_t i = 0; i < 12; ++i) {
      EXPECT_EQ((*m)(i, i), 0.0f);
      const FrameView fi = ds.frame(FrameId(i));
      for (std::uint32_t j = 0; j < 12; ++j) {
        if (i == j) continue;
        const FrameView fj = ds.frame(FrameId(j));
        const double d = PoseDistance(ComputePoseFeatures(ds.topology, fi, w), ComputePoseFeatures(ds.topology, fj, w));
        // Row i of the matrix aligns the later frame onto the earlier one; d is symmetric to ~1e-15.
        EXPECT_NEAR((*m)(i, j), d, 1e-6 * d) << i << " " << j;
        EXPECT_EQ((*m)(i, j), (*m)(j, i));
        EXPECT_GT(d, 0);
        worst = std::max(worst, std::abs((*mc)(i, j) - d) / d);
        worst_kernel = std::max(worst_kernel, std::abs((*mk)(i, j) - d) / d);
        EXPECT_NEAR(d, PoseDistanceReference(ds.topology, fi, fj, w), 1e-9 * d);
      }
    }
    EXPECT_LT(worst, 1e-5);
    EXPECT_LT(worst_kernel, 1e-5);
  }
}

TEST(DistanceMatrix, SameResultWithOneAndTwoThreadsAndInBlockedMode) {
  const Dataset ds = CubeDataset(3, {13, 1, 9}, 2);
  for (PoseKernel kernel : {PoseKernel::kScalar, PoseKernel::kAuto}) {
    SCOPED_TRACE(PoseKernelName(kernel));
    const std::size_t per_frame = kernel == PoseKernel::kScalar
                                      ? CompactPoseFeatures::BytesFor(ds.num_vertices(), ds.topology.num_triangles())
                                      : KernelPoseFeatures::BytesFor(ds.num_vertices(), ds.topology.num_triangles());
    DistanceMatrixOptions opt;
    opt.kernel = kernel;
    opt.threads = 1;
    DistanceMatrixStats resident;
    auto m1 = ComputeDistanceMatrix(ds, opt, &resident);
    opt.threads = 2;
    auto m2 = ComputeDistanceMatrix(ds, opt);
    opt.threads = 2;
    opt.max_feature_bytes = 1;  // nothing fits: blocks of 1 frame
    DistanceMatrixStats blocked1;
    auto m3 = ComputeDistanceMatrix(ds, opt, &blocked1);
    opt.max_feature_bytes = 6 * per_frame;
    opt.threads = 1;  // blocks of min(6 / 2, 23 / 4) = 3 frames
    DistanceMatrixStats blocked3;
    auto m4 = ComputeDistanceMatrix(ds, opt, &blocked3);
    ASSERT_TRUE(m1.ok() && m2.ok() && m3.ok() && m4.ok());
    EXPECT_FALSE(resident.blocked);
    EXPECT_EQ(resident.block_frames, kernel == PoseKernel::kScalar ? 1u : 16u);
    EXPECT_TRUE(blocked1.blocked);
    EXPECT_EQ(blocked1.block_frames, 1u);
    EXPECT_TRUE(blocked3.blocked);
    EXPECT_EQ(blocked3.block_frames, 3u);
    EXPECT_LE(blocked3.feature_bytes, opt.max_feature_bytes);
    const auto p1 = m1->packed(), p2 = m2->packed(), p3 = m3->packed(), p4 = m4->packed();
    ASSERT_EQ(p1.size(), DistanceMatrix::PackedSize(23));
    EXPECT_TRUE(std::equal(p1.begin(), p1.end(), p2.begin()));
    EXPECT_TRUE(std::equal(p1.begin(), p1.end(), p3.begin()));
    EXPECT_TRUE(std::equal(p1.begin(), p1.end(), p4.begin()));
    EXPECT_TRUE(std::all_of(p1.begin(), p1.end(), [](float d) { return d > 0 && std::isfinite(d); }));
  }
}

TEST(DistanceMatrix, FloorMovedCopyOfAClipIsAtDistanceZero) {
  Dataset ds = CubeDataset(3, {6}, 3);
  Clip moved = ds.clips[0];
  moved.name = "moved";
  for (std::size_t i = 0; i < moved.positions.size(); i += 3) {  // 90 degrees about +Y, then a shift
    const float x = moved.positions[i], z = moved.positions[i + 2];
    moved.positions[i] = z + 4.0f;
    moved.positions[i + 2] = -x - 2.0f;
  }
  ds.clips.push_back(moved);
  auto m = ComputeDistanceMatrix(ds);
  ASSERT_TRUE(m.ok());
  for (std::uint32_t f = 0; f < 6; ++f) {
    const float typical = (*m)(f, (f + 3) % 6);
    EXPECT_GT(typical, 1.0f);
    EXPECT_LT((*m)(f, 6 + f), 1e-4f * typical) << f;
    for (std::uint32_t g = 0; g < 6; ++g)
      if (g != f) {
        EXPECT_NEAR((*m)(f, 6 + g), (*m)(f, g), 1e-4f * (*m)(f, g));
      }
  }
}

TEST(DistanceMatrix, CancellationReturnsCancelled) {
  const Dataset ds = CubeDataset(4, {40, 40}, 4);
  std::atomic<bool> cancel{true};
  DistanceMatrixOptions opt;
  opt.cancel = &cancel;
  auto m = ComputeDistanceMatrix(ds, opt);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.status(), StatusIs(StatusCode::kCancelled));

  // Cancelled from the progress callback while pairs are being computed.
  const Dataset big = CubeDataset(6, {150, 150}, 5);  // ~0.3 s of pairs if not cancelled
  cancel = false;
  std::uint64_t seen_done = 0, seen_total = 0;
  opt.progress_interval_s = 0.001;
  opt.threads = 2;
  opt.progress = [&](std::uint64_t done, std::uint64_t total, double) {
    seen_total = total;
    if (done > 0 && !cancel) {
      seen_done = done;
      cancel = true;
    }
  };
  auto c = ComputeDistanceMatrix(big, opt);
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status(), StatusIs(StatusCode::kCancelled)) << c.status().ToString();
  EXPECT_GT(seen_done, 0u);
  EXPECT_LT(seen_done, seen_total);
}

TEST(DistanceMatrix, ProgressIsThrottledFromTheCallingThreadAndReachesTotal) {
  const Dataset ds = CubeDataset(5, {60, 40}, 6);
  DistanceMatrixOptions opt;
  opt.threads = 2;
  opt.progress_interval_s = 0.01;
  std::vector<std::pair<std::uint64_t, double>> calls;
  const std::thread::id caller = std::this_thread::get_id();
  bool other_thread = false;
  std::uint64_t total_seen = 0;
  opt.progress = [&](std::uint64_t done, std::uint64_t total, double elapsed) {
    calls.emplace_back(done, elapsed);
    total_seen = total;
    other_thread |= std::this_thread::get_id() != caller;
  };
  auto m = ComputeDistanceMatrix(ds, opt);
  ASSERT_TRUE(m.ok());
  EXPECT_FALSE(other_thread);
  ASSERT_FALSE(calls.empty());
  EXPECT_EQ(total_seen, DistanceMatrix::PackedSize(100));
  EXPECT_EQ(calls.back().first, total_seen);
  for (std::size_t k = 1; k < calls.size(); ++k) {
    EXPECT_GE(calls[k].first, calls[k - 1].first);
    if (k + 1 < calls.size()) {  // the last call is the end, which may come sooner
      EXPECT_GE(calls[k].second - calls[k - 1].second, 0.009);
    }
  }
}

TEST(DistanceMatrix, RejectsAnInvalidDataset) {
  Dataset ds = CubeDataset(2, {3}, 7);
  ds.clips[0].positions[5] = std::nanf("");
  auto m = ComputeDistanceMatrix(ds);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_NE(m.status().message().find("non-finite"), std::string::npos) << m.status().ToString();
}

TEST(DistanceMatrix, RealCraneSubsetMatchesTheReference) {
  const auto crane = testing::ExtractedData() / "crane";
  ESSGRAPH_REQUIRE_PATH(crane);
  auto full = LoadDataset(crane.string());
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  Dataset ds = *full;
  Clip& c = ds.clips[0];  // every 10th frame: 18 frames
  Clip sub = c;
  sub.positions.clear();
  sub.num_frames = 0;
  for (std::uint32_t f = 0; f < c.num_frames; f += 10) sub.append_frame(FramePositions(c.frame(f)));
  c = sub;
  DistanceMatrixStats stats;
  auto m = ComputeDistanceMatrix(ds, {}, &stats);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->size(), 18u);
  const auto w = VertexAreaWeights(ds.topology, std::as_const(ds).clips[0].frame(0));
  for (auto [i, j] : {std::pair{0u, 1u}, {3u, 11u}, {16u, 17u}}) {
    const double ref = PoseDistanceReference(ds.topology, ds.frame(FrameId(i)), ds.frame(FrameId(j)), w);
    EXPECT_NEAR((*m)(i, j), ref, 1e-6 * ref) << i << " " << j;
  }
  RecordProperty("seconds", std::to_string(stats.total_seconds));
  RecordProperty("feature_bytes", std::to_string(stats.feature_bytes));
}

}  // namespace
}  // namespace essgraph
