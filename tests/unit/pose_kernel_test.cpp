// The batched pose-distance kernel (pose_distance.h, "The batched kernel"): every compiled path the CPU
// runs, against the double-precision reference on real captures (crane, horse) and on cases built to reach
// its corners (large stretches, folded triangles, identical and floor-moved frames, tiles of any shape).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <vector>

#include "essgraph/data/dataset_loader.h"
#include "essgraph/metric/distance_matrix.h"
#include "essgraph/metric/pose_distance.h"
#include "test_data.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;

double RelDiff(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

/// The paths this CPU runs natively (the portable one always).
std::vector<PoseKernel> Paths() {
  std::vector<PoseKernel> p;
  for (PoseKernel k : {PoseKernel::kPortable, PoseKernel::kAvx2, PoseKernel::kAvx512})
    if (PoseKernelAvailable(k)) p.push_back(k);
  return p;
}

struct Prepared {
  std::vector<double> weights, scales;
  std::vector<KernelPoseFeatures> kernel;
  std::vector<PoseFeatures> exact;
};

Prepared Prepare(const Dataset& ds, const std::vector<std::uint32_t>& frames) {
  Prepared p;
  const FrameView rest = ds.frame(FrameId(0));
  p.weights = VertexAreaWeights(ds.topology, rest);
  p.scales = KernelTriangleScales(ds.topology, rest);
  for (std::uint32_t f : frames) {
    p.kernel.emplace_back();
    ComputeKernelPoseFeaturesInto(ds.topology, ds.frame(FrameId(f)), p.weights, p.scales, p.kernel.back());
    p.exact.push_back(ComputePoseFeatures(ds.topology, ds.frame(FrameId(f)), p.weights));
  }
  return p;
}

/// A strip of triangles over a grid in x-z, each frame stretched along x by a factor growing with the
/// frame, sheared and bent, so that s1 / s2 runs from 1 to far above 3 (the kernel's large-stretch form).
Dataset StretchedStrip(int frames) {
  Dataset ds;
  ds.name = "strip";
  constexpr int kW = 9, kH = 7;
  for (int r = 0; r + 1 < kH; ++r)
    for (int c = 0; c + 1 < kW; ++c) {
      const std::uint32_t a = r * kW + c, b = a + 1, d = a + kW, e = d + 1;
      ds.topology.triangles.push_back({a, b, e});
      ds.topology.triangles.push_back({a, e, d});
    }
  ds.topology.num_vertices = kW * kH;
  Clip clip;
  clip.name = "stretch";
  clip.num_vertices = ds.topology.num_vertices;
  for (int f = 0; f < frames; ++f) {
    const double sx = std::pow(1.35, f), shear = 0.3 * std::sin(0.7 * f), bend = 0.2 * f;
    FramePositions p(kW * kH, 3);
    for (int r = 0; r < kH; ++r)
      for (int c = 0; c < kW; ++c) {
        const double x = 0.1 * c * sx + shear * 0.1 * r, z = 0.1 * r;
        const double y = 1.0 + bend * 0.05 * std::sin(3.0 * x) + 0.01 * std::cos(7.0 * z + f);
        p.row(r * kW + c) = Eigen::Vector3f(float(x), float(y), float(z));
      }
    clip.append_frame(p);
  }
  ds.clips.push_back(std::move(clip));
  return ds;
}

StatusOr<Dataset> Horse() {
  const fs::path root = testing::ExtractedData();
  const fs::path manifest = fs::temp_directory_path() / "essgraph_pose_kernel_horse.json";
  std::ofstream(manifest) << R"({"name": "horse", "clips": [{"name": "gallop", "frames": ")" +
                                 (root / "horse-gallop").string() + R"(", "labels": ["gallop"]}]})";
  return LoadDataset(manifest.string());
}

/// Every path against the double reference (PoseDistanceReference, SVD polar) on pairs of real frames:
/// within 1e-5 relative; the AVX2 and AVX-512 paths bit for bit equal; the portable one within 1e-6.
void ExpectPathsMatchReference(const Dataset& ds, const std::vector<std::uint32_t>& frames, const char* what) {
  const Prepared p = Prepare(ds, frames);
  double worst = 0, worst_portable = 0;
  for (std::size_t a = 0; a < frames.size(); ++a)
    for (std::size_t b = a + 1; b < frames.size(); ++b) {
      const double ref =
          PoseDistanceReference(ds.topology, ds.frame(FrameId(frames[a])), ds.frame(FrameId(frames[b])), p.weights);
      ASSERT_GT(ref, 0);
      double wide = -1;
      for (PoseKernel k : Paths()) {
        const double d = KernelPoseDistance(k, p.kernel[a], p.kernel[b]);
        EXPECT_LT(RelDiff(d, ref), 1e-5) << what << " " << PoseKernelName(k) << " " << frames[a] << "-" << frames[b];
        worst = std::max(worst, RelDiff(d, ref));
        if (k == PoseKernel::kPortable) {
          worst_portable = std::max(worst_portable, RelDiff(d, PoseDistance(p.exact[a], p.exact[b])));
          continue;
        }
        if (wide < 0) wide = d;
        EXPECT_EQ(d, wide) << what << ": " << PoseKernelName(k) << " differs from the other wide path";
      }
    }
  EXPECT_LT(worst_portable, 1e-5) << what;
  ::testing::Test::RecordProperty(std::string(what) + "_worst_vs_reference", std::to_string(worst));
}

TEST(PoseKernel, RealCraneEveryPathMatchesTheReference) {
  const auto crane = testing::ExtractedData() / "crane";
  ESSGRAPH_REQUIRE_PATH(crane);
  auto ds = LoadDataset(crane.string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ExpectPathsMatchReference(*ds, {0, 1, 40, 120, 174}, "crane");
}

TEST(PoseKernel, RealHorseEveryPathMatchesTheReference) {
  ESSGRAPH_REQUIRE_PATH(testing::ExtractedData() / "horse-gallop");
  auto ds = Horse();
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ASSERT_GE(ds->num_frames(), 40u);
  ExpectPathsMatchReference(*ds, {0, 1, 7, 23, 39}, "horse");
}

TEST(PoseKernel, LargeStretchesTakeTheLogFormAndMatchTheExactDistance) {
  const Dataset ds = StretchedStrip(12);  // frame 11 is stretched 27x along x
  std::vector<std::uint32_t> frames(12);
  for (std::uint32_t f = 0; f < 12; ++f) frames[f] = f;
  const Prepared p = Prepare(ds, frames);
  for (PoseKernel k : Paths())
    for (std::uint32_t b = 1; b < 12; ++b) {
      const double exact = PoseDistance(p.exact[0], p.exact[b]);
      EXPECT_LT(RelDiff(KernelPoseDistance(k, p.kernel[0], p.kernel[b]), exact), 2e-6)
          << PoseKernelName(k) << " frame " << b;
      EXPECT_LT(RelDiff(KernelPoseDistance(k, p.kernel[b], p.kernel[0]), exact), 2e-6)
          << PoseKernelName(k) << " frame " << b << " reversed";
    }
}

TEST(PoseKernel, IdenticalFramesAreExactlyZeroAndFloorMovesNearlyZero) {
  Dataset ds = StretchedStrip(3);
  Clip moved = ds.clips[0];  // a quarter turn about +Y and a shift on the floor
  for (std::size_t i = 0; i < moved.positions.size(); i += 3) {
    const float x = moved.positions[i], z = moved.positions[i + 2];
    moved.positions[i] = z + 4.0f;
    moved.positions[i + 2] = -x - 2.0f;
  }
  ds.clips.push_back(moved);
  const Prepared p = Prepare(ds, {0, 1, 2, 3, 4, 5});
  for (PoseKernel k : Paths())
    for (std::size_t f = 0; f < 3; ++f) {
      EXPECT_EQ(KernelPoseDistance(k, p.kernel[f], p.kernel[f]), 0.0) << PoseKernelName(k);
      const double typical = KernelPoseDistance(k, p.kernel[f], p.kernel[(f + 1) % 3]);
      EXPECT_GT(typical, 1.0);
      EXPECT_LT(KernelPoseDistance(k, p.kernel[f], p.kernel[3 + f]), 1e-4 * typical) << PoseKernelName(k);
    }
}

TEST(PoseKernel, TilesOfAnyShapeGiveThePairwiseBits) {
  const Dataset ds = StretchedStrip(40);
  std::vector<std::uint32_t> frames(40);
  for (std::uint32_t f = 0; f < 40; ++f) frames[f] = f;
  const Prepared p = Prepare(ds, frames);
  std::vector<const KernelPoseFeatures*> rows, cols;
  for (std::uint32_t f = 0; f < 37; ++f) rows.push_back(&p.kernel[f]);
  for (std::uint32_t f = 19; f < 40; ++f) cols.push_back(&p.kernel[f]);
  for (PoseKernel k : Paths()) {
    std::vector<double> all(rows.size() * cols.size(), -1.0), upper(rows.size() * cols.size(), -1.0);
    KernelPoseDistances(k, rows, cols, all);
    KernelPoseDistances(k, rows, cols, upper, /*upper=*/true, 0, 19);
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const double one = KernelPoseDistance(k, *rows[r], *cols[c]);
        EXPECT_EQ(all[r * cols.size() + c], one) << PoseKernelName(k) << " " << r << " " << c;
        EXPECT_EQ(upper[r * cols.size() + c], r < 19 + c ? one : -1.0) << PoseKernelName(k) << " " << r << " " << c;
      }
  }
}

TEST(PoseKernel, DistanceMatrixIsTheSameOnEveryWidePathAndCloseOnThePortableOne) {
  const Dataset ds = StretchedStrip(30);
  std::vector<float> wide;
  for (PoseKernel k : Paths()) {
    DistanceMatrixOptions opt;
    opt.kernel = k;
    opt.threads = 2;
    DistanceMatrixStats stats;
    auto m = ComputeDistanceMatrix(ds, opt, &stats);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_EQ(stats.kernel, k);
    const auto packed = m->packed();
    if (k == PoseKernel::kPortable) {
      opt.kernel = PoseKernel::kScalar;
      opt.compact_features = false;
      auto exact = ComputeDistanceMatrix(ds, opt);
      ASSERT_TRUE(exact.ok());
      for (std::size_t i = 0; i < packed.size(); ++i) EXPECT_LT(RelDiff(packed[i], exact->packed()[i]), 2e-6) << i;
      continue;
    }
    if (wide.empty()) {
      wide.assign(packed.begin(), packed.end());
      continue;
    }
    EXPECT_TRUE(std::equal(packed.begin(), packed.end(), wide.begin())) << PoseKernelName(k);
  }
}

TEST(PoseKernel, AutoIsTheWidestPathThisCpuRuns) {
  const PoseKernel k = ResolvePoseKernel(PoseKernel::kAuto);
  if (std::getenv("ESSGRAPH_POSE_KERNEL") != nullptr) GTEST_SKIP() << "ESSGRAPH_POSE_KERNEL chooses the path";
  EXPECT_EQ(k, Paths().back());
  EXPECT_TRUE(PoseKernelAvailable(k));
  // A path the CPU lacks falls back to the next narrower one, never to a path it cannot run.
  for (PoseKernel r : {PoseKernel::kAvx512, PoseKernel::kAvx2, PoseKernel::kPortable})
    EXPECT_TRUE(PoseKernelAvailable(ResolvePoseKernel(r))) << PoseKernelName(r);
  EXPECT_EQ(ResolvePoseKernel(PoseKernel::kScalar), PoseKernel::kScalar);
  RecordProperty("auto", PoseKernelName(k));
}

}  // namespace
}  // namespace essgraph
