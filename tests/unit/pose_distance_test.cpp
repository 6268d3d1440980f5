#include "essgraph/metric/pose_distance.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "essgraph/data/dataset_loader.h"
#include "test_data.h"

namespace essgraph {
namespace {

struct Mesh {
  Topology topology;
  FramePositions rest;
};

FrameView View(const FramePositions& p) { return FrameView(p.data(), p.rows(), 3); }

// Regular tetrahedron-like solid with outward counter-clockwise triangles.
Mesh Tetrahedron() {
  Mesh m;
  m.topology.num_vertices = 4;
  m.topology.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  m.rest.resize(4, 3);
  m.rest << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  return m;
}

// The surface of a cube subdivided into n x n quads per face (2 triangles each), centred at the origin,
// (mirror-symmetric when n is even),
// coordinates (2 i - n) * scale: integers, so that rotations by Pythagorean angles are exact in float.
Mesh SubdividedCube(int n, int scale) {
  Mesh m;
  std::map<std::array<int, 3>, std::uint32_t> index;
  std::vector<Eigen::Vector3f> pts;
  auto vertex = [&](std::array<int, 3> ijk) {
    auto [it, inserted] = index.try_emplace(ijk, std::uint32_t(pts.size()));
    if (inserted)
      pts.emplace_back(float((2 * ijk[0] - n) * scale), float((2 * ijk[1] - n) * scale),
                       float((2 * ijk[2] - n) * scale));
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
          const std::uint32_t c00 = corner(0, 0), c10 = corner(1, 0), c11 = corner(1, 1), c01 = corner(0, 1);
          // Checkerboard diagonals: with n even the mesh is mirror-symmetric in x, y and z.
          Triangle t1{c00, c10, c11}, t2{c00, c11, c01};
          if ((u + v) % 2) t1 = {c00, c10, c01}, t2 = {c10, c11, c01};
          // (axis+1, axis+2) is a right-handed pair with +axis as normal: flip on the low side.
          if (side == 0) {
            std::swap(t1[1], t1[2]);
            std::swap(t2[1], t2[2]);
          }
          m.topology.triangles.push_back(t1);
          m.topology.triangles.push_back(t2);
        }
  m.topology.num_vertices = std::uint32_t(pts.size());
  m.rest.resize(pts.size(), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) m.rest.row(i) = pts[i].transpose();
  return m;
}

FramePositions Transform(const FramePositions& p, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  FramePositions q(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    q.row(i) = (r * p.row(i).cast<double>().transpose() + t).cast<float>().transpose();
  return q;
}

Eigen::Matrix3d RotY(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d RotX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }

// Smooth deformation: twist about Y by `twist` rad per unit height, bend, plus random per-vertex noise of
// amplitude `noise` (in units of the mesh extent), then a random rigid motion when `rigid`.
FramePositions Deform(const FramePositions& p, std::mt19937& rng, double twist, double noise, bool rigid) {
  const double extent = (p.colwise().maxCoeff() - p.colwise().minCoeff()).cast<double>().norm();
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  FramePositions q(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Eigen::Vector3d v = p.row(i).cast<double>().transpose();
    const double h = v.y() / extent;
    v = RotY(twist * h) * v;
    v.x() += 0.2 * twist * extent * h * h;  // bend
    v += noise * extent * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
    q.row(i) = v.cast<float>().transpose();
  }
  if (!rigid) return q;
  std::normal_distribution<double> gauss;
  const Eigen::Matrix3d r =
      Eigen::Quaterniond(gauss(rng), gauss(rng), gauss(rng), gauss(rng)).normalized().toRotationMatrix();
  return Transform(q, r, extent * Eigen::Vector3d(uni(rng), uni(rng), uni(rng)));
}

std::string Sci(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", x);
  return buf;
}

double RelDiff(double a, double b) { return std::abs(a - b) / std::max({std::abs(a), std::abs(b), 1e-300}); }

TEST(PoseDistance, IdenticalPosesAreExactlyZero) {
  const Mesh m = SubdividedCube(3, 5);
  std::mt19937 rng(1);
  const FramePositions p = Deform(m.rest, rng, 0.5, 0.05, true);
  const auto w = VertexAreaWeights(m.topology, View(m.rest));
  const PoseFeatures f = ComputePoseFeatures(m.topology, View(p), w);
  EXPECT_EQ(PoseDistance(f, f), 0.0);
  const CompactPoseFeatures ff = ComputeBasicPoseFeatures<float>(m.topology, View(p), w);
  EXPECT_EQ(PoseDistance(ff, ff), 0.0);
  EXPECT_LT(PoseDistanceReference(m.topology, View(p), View(p), w), 1e-12 * m.topology.num_triangles());
}

TEST(PoseDistance, SingleTriangleStretchHasTheClosedFormValue) {
  // Right triangle in the vertical xy plane, stretched by 2 along x: T = diag(2, 1, sqrt2) (the normal
  // column scales with sqrt(area)), no rotation: d = ||log S|| / sqrt2 = sqrt(1.25) ln 2 / sqrt2.
  Topology t;
  t.num_vertices = 3;
  t.triangles = {{0, 1, 2}};
  FramePositions a(3, 3), b(3, 3);
  a << 1, 0, 0, 0, 1, 0, 0, 0, 0;
  b << 2, 0, 0, 0, 1, 0, 0, 0, 0;
  const double expected = std::sqrt(1.25) * std::log(2.0) / std::sqrt(2.0);
  EXPECT_NEAR(PoseDistance(ComputePoseFeatures(t, View(a)), ComputePoseFeatures(t, View(b))), expected, 1e-15);
  EXPECT_NEAR(PoseDistanceReference(t, View(a), View(b)), expected, 1e-14);
}

TEST(PoseDistance, SingleTriangleSweepOfRotationsAndStretchesMatchesReference) {
  // Every branch of the closed form: rotation angles over [0, pi] about tilted axes, in-plane stretch
  // ratios from 1 to 1e4 (s1 / s2 > 3 uses the log branch), shears, and area changes.
  Topology t;
  t.num_vertices = 3;
  t.triangles = {{0, 1, 2}};
  FramePositions a(3, 3);
  a << 0.3, 0.1, 0.05, -0.1, 0.4, 0.2, 0.0, 0.0, 0.0;
  const PoseFeatures fa = ComputePoseFeatures(t, View(a));
  double worst = 0;
  for (double angle = 0; angle <= M_PI + 1e-9; angle += M_PI / 16)
    for (double stretch : {1.0, 1.0001, 1.5, 2.9, 3.1, 10.0, 1e4})
      for (double shear : {0.0, 0.3, -2.0}) {
        Eigen::Matrix3d def = Eigen::Matrix3d::Identity();
        def(0, 0) = stretch;
        def(0, 1) = shear;
        def(2, 2) = 0.7;
        const Eigen::Matrix3d m = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 0.5).normalized()) * def;
        const FramePositions b = Transform(a, m, Eigen::Vector3d(1, 0, 2));
        const double fast = PoseDistance(fa, ComputePoseFeatures(t, View(b)));
        const double ref = PoseDistanceReference(t, View(a), View(b));
        ASSERT_TRUE(std::isfinite(fast));
        EXPECT_LT(RelDiff(fast, ref), 1e-11) << angle << " " << stretch << " " << shear;
        worst = std::max(worst, RelDiff(fast, ref));
      }
  RecordProperty("worst_relative_difference", Sci(worst));
}

TEST(PoseDistance, InvariantToExactFloorMotions) {
  // Integer coordinates and rotations with rational cos/sin (3/5, 4/5), 90 and 180 degrees: the moved
  // poses are exact in float, so d must vanish to double rounding.
  const Mesh m = SubdividedCube(4, 25);
  std::mt19937 rng(2);
  // An integer-valued deformation (multiples of 5), so that the moved deformed pose is exact too.
  FramePositions b = m.rest;
  std::uniform_int_distribution<int> off(-4, 4);
  for (Eigen::Index i = 0; i < b.rows(); ++i)
    for (int k = 0; k < 3; ++k) b(i, k) += float(5 * off(rng));
  Eigen::Matrix3d r1, r2, r3, r4;
  r1 << 0.6, 0, 0.8, 0, 1, 0, -0.8, 0, 0.6;    // yaw = atan2(0.8, 0.6)
  r2 << -0.8, 0, 0.6, 0, 1, 0, -0.6, 0, -0.8;  // yaw = atan2(0.6, -0.8), about 143 degrees
  r3 << 0, 0, -1, 0, 1, 0, 1, 0, 0;            // -90 degrees
  r4 << -1, 0, 0, 0, 1, 0, 0, 0, -1;           // 180 degrees
  for (const auto& weights : {std::vector<double>{}, VertexAreaWeights(m.topology, View(m.rest))}) {
    const PoseFeatures fa = ComputePoseFeatures(m.topology, View(m.rest), weights);
    const PoseFeatures fb = ComputePoseFeatures(m.topology, View(b), weights);
    const double typical = PoseDistance(fa, fb);
    ASSERT_GT(typical, 1.0);
    for (const Eigen::Matrix3d& r : {r1, r2, r3, r4}) {
      const Eigen::Vector3d t(125, 0, -375);
      const FramePositions am = Transform(m.rest, r, t), bm = Transform(b, r, t);
      const PoseFeatures fam = ComputePoseFeatures(m.topology, View(am), weights);
      const PoseFeatures fbm = ComputePoseFeatures(m.topology, View(bm), weights);
      EXPECT_LT(PoseDistance(fa, fam), 1e-9 * typical);
      EXPECT_LT(PoseDistance(fam, fa), 1e-9 * typical);
      EXPECT_LT(RelDiff(PoseDistance(fa, fbm), typical), 1e-9);
      EXPECT_LT(RelDiff(PoseDistance(fam, fb), typical), 1e-9);
      EXPECT_LT(RelDiff(PoseDistance(fam, fbm), typical), 1e-9);
    }
  }
}

TEST(PoseDistance, InvariantToAnyYawUpToFloatRounding) {
  // A general angle rounds the moved positions to float (relative 6e-8 of the coordinates), which is a
  // genuine (tiny) deformation: d stays below 1e-6 of a typical distance.
  const Mesh m = SubdividedCube(4, 1);
  std::mt19937 rng(3);
  const FramePositions a = Deform(m.rest, rng, 0.3, 0.02, false);
  const FramePositions b = Deform(m.rest, rng, -0.4, 0.02, false);
  const auto w = VertexAreaWeights(m.topology, View(m.rest));
  const PoseFeatures fa = ComputePoseFeatures(m.topology, View(a), w);
  const double typical = PoseDistance(fa, ComputePoseFeatures(m.topology, View(b), w));
  for (double yaw : {0.3, 1.0, 2.5, -3.0, M_PI, 10.0}) {
    const FramePositions am = Transform(a, RotY(yaw), Eigen::Vector3d(3.7, 0.0, -1.9));
    const PoseFeatures fam = ComputePoseFeatures(m.topology, View(am), w);
    EXPECT_LT(PoseDistance(fa, fam), 1e-6 * typical) << "yaw " << yaw;
    EXPECT_LT(PoseDistanceReference(m.topology, View(a), View(am), w), 1e-6 * typical) << "yaw " << yaw;
    // ...and the alignment recovers the motion: it takes am back onto a.
    const RigidAlignment al = AlignOnFloor(View(a), View(am), w);
    EXPECT_NEAR(std::remainder(al.yaw + yaw, 2 * M_PI), 0.0, 1e-6);
  }
  // A vertical translation is not a floor motion: it does not change d either (gradients ignore it).
  const FramePositions up = Transform(a, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0.5, 0));
  EXPECT_LT(PoseDistance(fa, ComputePoseFeatures(m.topology, View(up), w)), 1e-6 * typical);
}

TEST(PoseDistance, TiltAboutXIsMeasuredAndNotUndoneByTheAlignment) {
  // The cube is mirror-symmetric in x, so the best yaw stays 0 and every triangle rotates by phi:
  // d = F * phi (||log R|| = sqrt2 phi, times 1/sqrt2; S = I).
  const Mesh m = SubdividedCube(4, 25);
  const double nf = m.topology.num_triangles();
  Eigen::Matrix3d exact;  // rotation about X by atan2(0.8, 0.6): exact on these integer coordinates
  exact << 1, 0, 0, 0, 0.6, -0.8, 0, 0.8, 0.6;
  const double phi = std::atan2(0.8, 0.6);
  for (const auto& weights : {std::vector<double>{}, VertexAreaWeights(m.topology, View(m.rest))}) {
    const PoseFeatures fa = ComputePoseFeatures(m.topology, View(m.rest), weights);
    const FramePositions tilted = Transform(m.rest, exact, Eigen::Vector3d(50, 0, 0));
    const PoseFeatures ft = ComputePoseFeatures(m.topology, View(tilted), weights);
    EXPECT_LT(RelDiff(PoseDistance(fa, ft), nf * phi), 1e-12);
    EXPECT_LT(RelDiff(PoseDistanceReference(m.topology, View(m.rest), View(tilted), weights), nf * phi), 1e-12);
    EXPECT_NEAR(AlignOnFloor(fa, ft).yaw, 0.0, 1e-15);
    for (double p : {0.05, 0.4, 1.3}) {
      const FramePositions t2 = Transform(m.rest, RotX(p), Eigen::Vector3d::Zero());
      // Float rounding of the tilted positions: a strain of ~1e-7 per triangle.
      EXPECT_NEAR(PoseDistance(fa, ComputePoseFeatures(m.topology, View(t2), weights)), nf * p, 1e-6 * nf) << p;
    }
  }
}

TEST(PoseDistance, UniformScalingGivesSqrt3LnK) {
  const Mesh m = SubdividedCube(3, 1);
  const double nf = m.topology.num_triangles();
  const PoseFeatures fa = ComputePoseFeatures(m.topology, View(m.rest));
  for (double k : {2.0, 0.5, 4.0}) {  // exact in float
    const FramePositions s = Transform(m.rest, k * Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 2, 3));
    const double expected = nf * std::sqrt(3.0) * std::abs(std::log(k)) / std::sqrt(2.0);
    EXPECT_LT(RelDiff(PoseDistance(fa, ComputePoseFeatures(m.topology, View(s))), expected), 1e-13) << k;
    EXPECT_LT(RelDiff(PoseDistanceReference(m.topology, View(m.rest), View(s)), expected), 1e-12) << k;
  }
  const FramePositions s = Transform(m.rest, 1.3 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  EXPECT_LT(RelDiff(PoseDistance(fa, ComputePoseFeatures(m.topology, View(s))),
                    nf * std::sqrt(3.0) * std::log(1.3) / std::sqrt(2.0)),
            1e-6);
}

TEST(PoseDistance, IsSymmetric) {
  const Mesh m = SubdividedCube(4, 1);
  std::mt19937 rng(4);
  const auto w = VertexAreaWeights(m.topology, View(m.rest));
  for (int trial = 0; trial < 10; ++trial) {
    const FramePositions a = Deform(m.rest, rng, 0.8, 0.03, true), b = Deform(m.rest, rng, -0.5, 0.03, true);
    const PoseFeatures fa = ComputePoseFeatures(m.topology, View(a), w),
                       fb = ComputePoseFeatures(m.topology, View(b), w);
    EXPECT_LT(RelDiff(PoseDistance(fa, fb), PoseDistance(fb, fa)), 1e-12);
    const CompactPoseFeatures ga = ComputeBasicPoseFeatures<float>(m.topology, View(a), w);
    const CompactPoseFeatures gb = ComputeBasicPoseFeatures<float>(m.topology, View(b), w);
    EXPECT_LT(RelDiff(PoseDistance(ga, gb), PoseDistance(gb, ga)), 1e-12);
    // The alignment of a onto b is the inverse of that of b onto a.
    const RigidAlignment ab = AlignOnFloor(fa, fb), ba = AlignOnFloor(fb, fa);
    EXPECT_NEAR(ab.yaw, -ba.yaw, 1e-14);
    EXPECT_LT((ab.inverse().translation - ba.translation).norm(), 1e-12);
  }
}

TEST(PoseDistance, FastMatchesReferenceOnRandomDeformations) {
  std::mt19937 rng(5);
  double worst = 0;
  for (const Mesh& m : {Tetrahedron(), SubdividedCube(2, 1), SubdividedCube(5, 3)}) {
    const auto area = VertexAreaWeights(m.topology, View(m.rest));
    for (const auto& w : {std::vector<double>{}, area}) {
      for (double noise : {1e-4, 1e-2, 0.05, 0.2}) {
        for (int trial = 0; trial < 6; ++trial) {
          const FramePositions a = Deform(m.rest, rng, 1.0 * (trial - 3), noise, trial % 2 == 0);
          const FramePositions b = Deform(m.rest, rng, 0.7 * (2 - trial), noise, trial % 3 != 0);
          const double fast =
              PoseDistance(ComputePoseFeatures(m.topology, View(a), w), ComputePoseFeatures(m.topology, View(b), w));
          const double ref = PoseDistanceReference(m.topology, View(a), View(b), w);
          ASSERT_TRUE(std::isfinite(fast));
          EXPECT_LT(RelDiff(fast, ref), 1e-9) << "noise " << noise << " trial " << trial;
          worst = std::max(worst, RelDiff(fast, ref));
        }
      }
    }
  }
  RecordProperty("worst_relative_difference", Sci(worst));
}

TEST(PoseDistance, FlippedAndCollapsedTrianglesGiveFiniteValues) {
  const Mesh m = SubdividedCube(3, 1);
  const PoseFeatures fa = ComputePoseFeatures(m.topology, View(m.rest));
  // Push a face-centre vertex through the cube: its triangles fold over (normals reversed).
  FramePositions folded = m.rest;
  Eigen::Index centre = 0;
  for (Eigen::Index i = 0; i < folded.rows(); ++i)
    if (std::abs(folded(i, 0)) < 1.5f && std::abs(folded(i, 1)) < 1.5f && folded(i, 2) > 2.5f) centre = i;
  ASSERT_GT(folded(centre, 2), 2.5f);
  folded(centre, 2) = -2.0f;
  const double d_fold = PoseDistance(fa, ComputePoseFeatures(m.topology, View(folded)));
  EXPECT_TRUE(std::isfinite(d_fold));
  EXPECT_GT(d_fold, 1.0);
  EXPECT_LT(RelDiff(d_fold, PoseDistanceReference(m.topology, View(m.rest), View(folded))), 1e-9);
  // Mirror the whole pose (x -> -x): every triangle's orientation reverses relative to its neighbours.
  const FramePositions mirrored = Transform(m.rest, Eigen::Vector3d(-1, 1, 1).asDiagonal(), Eigen::Vector3d::Zero());
  const double d_mirror = PoseDistance(fa, ComputePoseFeatures(m.topology, View(mirrored)));
  EXPECT_TRUE(std::isfinite(d_mirror));
  EXPECT_LT(RelDiff(d_mirror, PoseDistanceReference(m.topology, View(m.rest), View(mirrored))), 1e-9);
  // Collapse triangles: one vertex moved onto another (zero edge), and a whole face flattened to a line.
  FramePositions collapsed = m.rest;
  const Triangle t0 = m.topology.triangles[0];
  collapsed.row(t0[0]) = collapsed.row(t0[2]);
  for (Eigen::Index i = 0; i < collapsed.rows(); ++i)
    if (collapsed(i, 0) < -2.5f) collapsed(i, 1) = 0.0f;  // the x = -3 face becomes a segment
  for (const FramePositions* p : {&collapsed}) {
    const PoseFeatures fc = ComputePoseFeatures(m.topology, View(*p));
    const double d1 = PoseDistance(fa, fc), d2 = PoseDistance(fc, fa);
    EXPECT_TRUE(std::isfinite(d1));
    EXPECT_LT(RelDiff(d1, d2), 1e-12);
    EXPECT_LT(RelDiff(d1, PoseDistanceReference(m.topology, View(m.rest), View(*p))), 1e-6);
    EXPECT_EQ(PoseDistance(fc, fc), 0.0);
  }
}

TEST(PoseDistance, FloatFeaturesAgreeWithDouble) {
  const Mesh m = SubdividedCube(6, 1);
  std::mt19937 rng(6);
  const auto w = VertexAreaWeights(m.topology, View(m.rest));
  double worst = 0;
  for (double noise : {1e-3, 1e-2, 0.05}) {
    for (int trial = 0; trial < 5; ++trial) {
      const FramePositions a = Deform(m.rest, rng, 0.2 * trial, noise, true),
                           b = Deform(m.rest, rng, -0.1 * trial, noise, true);
      const double dd =
          PoseDistance(ComputePoseFeatures(m.topology, View(a), w), ComputePoseFeatures(m.topology, View(b), w));
      const double df = PoseDistance(ComputeBasicPoseFeatures<float>(m.topology, View(a), w),
                                     ComputeBasicPoseFeatures<float>(m.topology, View(b), w));
      worst = std::max(worst, RelDiff(dd, df));
    }
  }
  EXPECT_LT(worst, 1e-5);
  RecordProperty("worst_relative_difference", Sci(worst));
}

TEST(PoseDistance, AlignOnFloorTakesBOntoA) {
  const Mesh m = SubdividedCube(3, 1);
  std::mt19937 rng(7);
  const FramePositions a = Deform(m.rest, rng, 0.4, 0.0, false);
  const double yaw = 2.2;
  const Eigen::Vector3d t(1.5, 0.0, -0.25);
  const FramePositions b = Transform(a, RotY(yaw), t);  // b = R a + t, so a = R^T (b - t)
  for (const auto& w : {std::vector<double>{}, VertexAreaWeights(m.topology, View(m.rest))}) {
    const RigidAlignment al = AlignOnFloor(View(a), View(b), w);
    EXPECT_NEAR(al.yaw, -yaw, 1e-6);
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      EXPECT_LT((al.apply(b.row(i).cast<double>().transpose()) - a.row(i).cast<double>().transpose()).norm(), 1e-5);
    const RigidAlignment fl =
        AlignOnFloor(ComputePoseFeatures(m.topology, View(a), w), ComputePoseFeatures(m.topology, View(b), w));
    EXPECT_NEAR(fl.yaw, al.yaw, 1e-12);
    EXPECT_LT((fl.translation - al.translation).norm(), 1e-12);
    const RigidAlignment inv = al.inverse();  // takes a onto b
    EXPECT_NEAR(inv.yaw, yaw, 1e-6);
    EXPECT_LT((inv.translation - Eigen::Vector2d(t.x(), t.z())).norm(), 1e-5);
  }
}

TEST(PoseDistance, RealCraneFramesFastMatchesReference) {
  const auto crane = testing::ExtractedData() / "crane";
  ESSGRAPH_REQUIRE_PATH(crane);
  auto ds = LoadDataset(crane.string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  const auto w = VertexAreaWeights(ds->topology, ds->frame(FrameId(0)));
  const PoseFeatures f0 = ComputePoseFeatures(ds->topology, ds->frame(FrameId(0)), w);
  const CompactPoseFeatures g0 = ComputeBasicPoseFeatures<float>(ds->topology, ds->frame(FrameId(0)), w);
  double worst_ref = 0, worst_compact = 0;
  for (std::uint32_t j : {1u, 40u, 120u, 174u}) {
    const PoseFeatures fj = ComputePoseFeatures(ds->topology, ds->frame(FrameId(j)), w);
    const double fast = PoseDistance(f0, fj);
    const double ref = PoseDistanceReference(ds->topology, ds->frame(FrameId(0)), ds->frame(FrameId(j)), w);
    EXPECT_LT(RelDiff(fast, ref), 1e-9) << "frame " << j;
    const double compact = PoseDistance(g0, ComputeBasicPoseFeatures<float>(ds->topology, ds->frame(FrameId(j)), w));
    EXPECT_LT(RelDiff(fast, compact), 1e-5) << "frame " << j;
    EXPECT_LT(RelDiff(fast, PoseDistance(fj, f0)), 1e-12);
    worst_ref = std::max(worst_ref, RelDiff(fast, ref));
    worst_compact = std::max(worst_compact, RelDiff(fast, compact));
    RecordProperty("d_0_" + std::to_string(j), Sci(fast));
  }
  RecordProperty("worst_fast_vs_reference", Sci(worst_ref));
  RecordProperty("worst_float_vs_double", Sci(worst_compact));
}

}  // namespace
}  // namespace essgraph
