// PoissonSolver (poisson.h) and pose interpolation (interpolation.h).
#include "essgraph/synth/interpolation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <random>

#include "essgraph/data/dataset_loader.h"
#include "essgraph/synth/poisson.h"
#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

constexpr double kPi = std::numbers::pi;

// A closed capped tube along +X from x = 0 to x = length, radius `radius`: `rings` rings of `around`
// vertices, then the two cap centres (x = 0, x = length). Outward counter-clockwise.
struct Tube {
  Topology topology;
  FramePositions rest;
  double length = 0, radius = 0;
};

Tube MakeTube(std::uint32_t around, std::uint32_t rings, double length = 4.0, double radius = 0.5) {
  Tube t;
  t.length = length;
  t.radius = radius;
  const std::uint32_t nv = around * rings + 2;
  t.topology.num_vertices = nv;
  t.rest.resize(nv, 3);
  for (std::uint32_t i = 0; i < rings; ++i)
    for (std::uint32_t j = 0; j < around; ++j) {
      const double th = 2 * kPi * j / around;
      t.rest.row(i * around + j) << float(length * i / (rings - 1)), float(radius * std::cos(th)),
          float(radius * std::sin(th));
    }
  const std::uint32_t c0 = around * rings, c1 = c0 + 1;
  t.rest.row(c0) << 0.f, 0.f, 0.f;
  t.rest.row(c1) << float(length), 0.f, 0.f;
  auto id = [&](std::uint32_t i, std::uint32_t j) { return i * around + (j % around); };
  for (std::uint32_t i = 0; i + 1 < rings; ++i)
    for (std::uint32_t j = 0; j < around; ++j) {
      t.topology.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j)});
      t.topology.triangles.push_back({id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)});
    }
  for (std::uint32_t j = 0; j < around; ++j) {
    t.topology.triangles.push_back({c0, id(0, j + 1), id(0, j)});
    t.topology.triangles.push_back({c1, id(rings - 1, j), id(rings - 1, j + 1)});
  }
  return t;
}

FrameView View(const FramePositions& p) { return FrameView(p.data(), p.rows(), 3); }

// Twist about the tube axis (the X axis through y = z = 0): angle from `from` at x = 0 to `to` at x = length.
FramePositions Twist(const Tube& t, double from, double to) {
  FramePositions out = t.rest;
  for (Eigen::Index v = 0; v < out.rows(); ++v) {
    const double x = t.rest(v, 0), y = t.rest(v, 1), z = t.rest(v, 2);
    const double th = from + (to - from) * x / t.length;
    out(v, 1) = float(std::cos(th) * y - std::sin(th) * z);
    out(v, 2) = float(std::sin(th) * y + std::cos(th) * z);
  }
  return out;
}

// Bends the tube upwards (towards +Y, in the vertical XY plane) into a circular arc of total angle `angle`,
// keeping the axis length: the point at axis parameter x with offset (y, z) goes to
// C(phi) + y N(phi) + z e_z, phi = angle * x / length, C the arc, N its inward normal.
FramePositions Bend(const Tube& t, double angle) {
  FramePositions out = t.rest;
  if (angle == 0) return out;
  const double rho = t.length / angle;
  for (Eigen::Index v = 0; v < out.rows(); ++v) {
    const double x = t.rest(v, 0), y = t.rest(v, 1), z = t.rest(v, 2);
    const double phi = x / rho;
    out(v, 0) = float(rho * std::sin(phi) - y * std::sin(phi));
    out(v, 1) = float(rho * (1 - std::cos(phi)) + y * std::cos(phi));
    out(v, 2) = float(z);
  }
  return out;
}

double BodySize(const FrameView& f) { return (f.colwise().maxCoeff() - f.colwise().minCoeff()).cast<double>().norm(); }

double MaxDiff(const FrameView& a, const FrameView& b) {
  return (a.cast<double>() - b.cast<double>()).rowwise().norm().maxCoeff();
}

PositionsXd ToXd(const FrameView& f) { return f.cast<double>(); }

FramePositions Centred(const FrameView& f) {
  FramePositions out = f;
  const Eigen::RowVector3f mean = f.colwise().mean();
  out.rowwise() -= mean;
  return out;
}

std::vector<TriangleEdges> EdgesOf(const Topology& topo, const FrameView& f) {
  std::vector<TriangleEdges> e(topo.num_triangles());
  for (std::size_t k = 0; k < e.size(); ++k) {
    const auto& t = topo.triangles[k];
    e[k].col(0) = (f.row(t[0]).cast<double>() - f.row(t[2]).cast<double>()).transpose();
    e[k].col(1) = (f.row(t[1]).cast<double>() - f.row(t[2]).cast<double>()).transpose();
  }
  return e;
}

Eigen::Matrix3d FullFrame(const FrameView& f, const Triangle& t) {
  const Eigen::Vector3d e1 = (f.row(t[0]).cast<double>() - f.row(t[2]).cast<double>()).transpose();
  const Eigen::Vector3d e2 = (f.row(t[1]).cast<double>() - f.row(t[2]).cast<double>()).transpose();
  const Eigen::Vector3d c = e1.cross(e2);
  Eigen::Matrix3d m;
  m << e1, e2, c / std::sqrt(c.norm());
  return m;
}

// A smooth non-rigid pose of the tube: twisted, bent, with a little noise.
FramePositions WobblyPose(const Tube& t, unsigned seed) {
  Tube tmp = t;
  tmp.rest = Twist(t, 0.0, 1.3);
  FramePositions p = Bend(tmp, 1.1);
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.f, 0.004f);
  for (Eigen::Index i = 0; i < p.size(); ++i) p.data()[i] += n(rng);
  return p;
}

FramePositions RigidlyMoved(const FrameView& f, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  FramePositions out(f.rows(), 3);
  for (Eigen::Index v = 0; v < f.rows(); ++v)
    out.row(v) = (r * f.row(v).cast<double>().transpose() + t).transpose().cast<float>();
  return out;
}

// ---------------------------------------------------------------- PoissonSolver

TEST(PoissonSolverTest, ExactGradientsGiveThePoseBackUpToTranslation) {
  const Tube tube = MakeTube(48, 30);
  auto solver = PoissonSolver::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(solver.ok()) << solver.status().ToString();
  EXPECT_EQ(solver->num_components(), 1u);

  const FramePositions y = WobblyPose(tube, 1);
  const double size = BodySize(View(y));
  // From target edges.
  const PositionsXd x1 = solver->ReconstructFromEdges(EdgesOf(tube.topology, View(y)));
  const PositionsXd expect = ToXd(View(Centred(View(y))));
  EXPECT_LT((x1 - expect).rowwise().norm().maxCoeff() / size, 1e-6);
  // From full 3x3 gradients T = F_y F_ref^-1 (the normal column is ignored, as documented).
  std::vector<Eigen::Matrix3d> grads(tube.topology.num_triangles());
  for (std::size_t k = 0; k < grads.size(); ++k)
    grads[k] = FullFrame(View(y), tube.topology.triangles[k]) *
               FullFrame(View(tube.rest), tube.topology.triangles[k]).inverse();
  const PositionsXd x2 = solver->Reconstruct(grads);
  EXPECT_LT((x2 - expect).rowwise().norm().maxCoeff() / size, 1e-6);
  // A rigid motion of it (any rotation, not only yaw).
  const Eigen::Matrix3d r = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
  const FramePositions ym = RigidlyMoved(View(y), r, Eigen::Vector3d(3, -2, 7));
  const PositionsXd x3 = solver->ReconstructFromEdges(EdgesOf(tube.topology, View(ym)));
  EXPECT_LT((x3 - ToXd(View(Centred(View(ym))))).rowwise().norm().maxCoeff() / size, 1e-6);
  // And the reference itself.
  const PositionsXd x4 = solver->ReconstructFromEdges(EdgesOf(tube.topology, View(tube.rest)));
  EXPECT_LT((x4 - ToXd(View(Centred(View(tube.rest))))).rowwise().norm().maxCoeff() / BodySize(View(tube.rest)), 1e-6);
}

TEST(PoissonSolverTest, LaplacianIsTheCotangentLaplacian) {
  const Tube tube = MakeTube(12, 5);
  auto solver = PoissonSolver::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(solver.ok());
  const Eigen::SparseMatrix<double>& l = solver->laplacian();
  const Eigen::MatrixXd d = Eigen::MatrixXd(l);
  EXPECT_LT((d - d.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(d.rowwise().sum().cwiseAbs().maxCoeff(), 1e-9);
  // Edge (i, j) shared by triangles with opposite vertices k, m: L_ij = -(cot k + cot m) / 2.
  std::map<std::pair<std::uint32_t, std::uint32_t>, double> cot;
  for (const auto& t : tube.topology.triangles)
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t o = t[c], i = t[(c + 1) % 3], j = t[(c + 2) % 3];
      const Eigen::Vector3d u = (tube.rest.row(i) - tube.rest.row(o)).cast<double>().transpose();
      const Eigen::Vector3d w = (tube.rest.row(j) - tube.rest.row(o)).cast<double>().transpose();
      cot[{std::min(i, j), std::max(i, j)}] += u.dot(w) / u.cross(w).norm();
    }
  double worst = 0;
  for (const auto& [e, c] : cot) worst = std::max(worst, std::abs(d(e.first, e.second) + 0.5 * c));
  EXPECT_LT(worst, 1e-9);
}

TEST(PoissonSolverTest, RejectsDegenerateReferenceAndBadSizes) {
  Tube tube = MakeTube(8, 4);
  FramePositions bad = tube.rest;
  const Triangle t = tube.topology.triangles[5];
  bad.row(t[0]) = bad.row(t[1]);  // zero-area triangle
  auto s = PoissonSolver::Create(tube.topology, View(bad));
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_NE(s.status().message().find("degenerate"), std::string::npos) << s.status().message();

  FramePositions fewer = tube.rest.topRows(tube.rest.rows() - 1);
  EXPECT_THAT(PoissonSolver::Create(tube.topology, View(fewer)).status(), StatusIs(StatusCode::kInvalidArgument));
  Topology oob = tube.topology;
  oob.triangles[0][1] = oob.num_vertices + 3;
  EXPECT_THAT(PoissonSolver::Create(oob, View(tube.rest)).status(), StatusIs(StatusCode::kInvalidArgument));
  FramePositions nan = tube.rest;
  nan(3, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT(PoissonSolver::Create(tube.topology, View(nan)).status(), StatusIs(StatusCode::kInvalidArgument));

  auto ctx = InterpolationContext::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(ctx.ok());
  auto r = InterpolatePosesWithAlignment(*ctx, View(tube.rest), View(fewer), 0.5);
  EXPECT_THAT(r.status(), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_EQ(InterpolatePoses(*ctx, View(tube.rest), View(fewer), 0.5).rows(), 0);
}

TEST(PoissonSolverTest, EveryComponentIsCentredAndExact) {
  // Two tubes side by side plus one unreferenced vertex: three components.
  const Tube a = MakeTube(16, 8), b = MakeTube(10, 6, 2.0, 0.3);
  Topology topo;
  const std::uint32_t na = a.topology.num_vertices, nb = b.topology.num_vertices;
  topo.num_vertices = na + nb + 1;
  topo.triangles = a.topology.triangles;
  for (auto t : b.topology.triangles) topo.triangles.push_back({t[0] + na, t[1] + na, t[2] + na});
  FramePositions rest(topo.num_vertices, 3);
  rest.topRows(na) = a.rest;
  rest.middleRows(na, nb) = b.rest;
  rest.middleRows(na, nb).col(2).array() += 3.0f;
  rest.row(na + nb) << 5.f, 5.f, 5.f;
  auto solver = PoissonSolver::Create(topo, View(rest));
  ASSERT_TRUE(solver.ok()) << solver.status().ToString();
  ASSERT_EQ(solver->num_components(), 3u);

  FramePositions y = rest;
  y.topRows(na) = WobblyPose(a, 2);
  const PositionsXd x = solver->ReconstructFromEdges(EdgesOf(topo, View(y)));
  for (const auto& m : solver->ComponentMeans(x)) EXPECT_LT(m.norm(), 1e-9);
  // Each component equals the pose minus that component's mean.
  const auto my = solver->ComponentMeans(View(y));
  double worst = 0;
  for (std::uint32_t v = 0; v < topo.num_vertices; ++v)
    worst = std::max(
        worst,
        (x.row(v).transpose() - (y.row(v).cast<double>().transpose() - my[solver->vertex_component()[v]])).norm());
  EXPECT_LT(worst / BodySize(View(y)), 1e-6);
}

TEST(PoissonSolverTest, PositionalConstraintsAndTheirCache) {
  const Tube tube = MakeTube(32, 20);
  auto solver = PoissonSolver::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(solver.ok());
  const FramePositions y = WobblyPose(tube, 3);
  PositionsXd rhs;
  solver->BuildRhs(EdgesOf(tube.topology, View(y)), rhs);

  // Constraints consistent with y: the constrained solve returns y itself (not centred).
  std::vector<PositionConstraint> cons;
  for (std::uint32_t v : {0u, 5u, 200u}) cons.push_back({v, y.row(v).cast<double>().transpose(), 10.0});
  PositionsXd x;
  ASSERT_TRUE(solver->Solve(rhs, cons, x).ok());
  EXPECT_LT((x - ToXd(View(y))).rowwise().norm().maxCoeff() / BodySize(View(y)), 1e-6);
  EXPECT_EQ(solver->cached_factorizations(), 1u);
  // Same set (other order, other targets): cached. Other weights: a new factorisation.
  std::swap(cons[0], cons[2]);
  cons[1].position += Eigen::Vector3d(0, 0.1, 0);
  ASSERT_TRUE(solver->Solve(rhs, cons, x).ok());
  EXPECT_EQ(solver->cached_factorizations(), 1u);
  cons[1].weight = 1e6;
  ASSERT_TRUE(solver->Solve(rhs, cons, x).ok());
  EXPECT_EQ(solver->cached_factorizations(), 2u);
  // A nearly hard constraint pulls its vertex (almost) to the target; the shape follows smoothly.
  EXPECT_LT((x.row(5).transpose() - cons[1].position).norm(), 1e-3);
  // Prepare ahead; the LRU bound holds.
  for (std::uint32_t i = 0; i < PoissonSolver::kConstraintCacheSize + 3; ++i) {
    const std::uint32_t v[] = {i, i + 40};
    const double w[] = {1.0, 2.0};
    ASSERT_TRUE(solver->PrepareConstraints(v, w).ok());
  }
  EXPECT_EQ(solver->cached_factorizations(), PoissonSolver::kConstraintCacheSize);
  // Bad constraints.
  std::vector<PositionConstraint> bad = {{tube.topology.num_vertices, Eigen::Vector3d::Zero(), 1.0}};
  EXPECT_THAT(solver->Solve(rhs, bad, x), StatusIs(StatusCode::kInvalidArgument));
  bad = {{3, Eigen::Vector3d::Zero(), 0.0}};
  EXPECT_THAT(solver->Solve(rhs, bad, x), StatusIs(StatusCode::kInvalidArgument));
  bad = {{3, Eigen::Vector3d::Zero(), std::nan("")}};
  EXPECT_THAT(solver->Solve(rhs, bad, x), StatusIs(StatusCode::kInvalidArgument));
}

// ---------------------------------------------------------------- Interpolation

/// A small tube, a wobbly pose a of it, a twisted and bent pose b and a floor motion of b: the closed form's
/// test case.
struct EdgeCase {
  Tube tube;
  FramePositions a, b;
  RigidAlignment al;
};

EdgeCase TwistedAndBent() {
  EdgeCase c{MakeTube(24, 12), {}, {}, {}};
  c.a = WobblyPose(c.tube, 4);
  Tube t2 = c.tube;
  t2.rest = Twist(c.tube, 0.2, -1.9);
  c.b = Bend(t2, 2.5);
  c.al.yaw = 0.4;
  c.al.translation = Eigen::Vector2d(0.3, -1);
  return c;
}

TEST(InterpolationTest, ClosedFormMatchesTheReference) {
  const EdgeCase ec = TwistedAndBent();
  const Tube& tube = ec.tube;
  const FramePositions &a = ec.a, &b = ec.b;
  const RigidAlignment& al = ec.al;
  std::vector<TriangleEdges> fast, ref;
  double overall = 0;
  for (double lambda : {0.0, 0.25, 0.5, 0.8, 1.0, 1.3, -0.2}) {
    InterpolateTriangleEdges(tube.topology, View(a), View(b), al, lambda, fast);
    InterpolateTriangleEdgesReference(tube.topology, View(a), View(b), al, lambda, ref);
    double worst = 0, scale = 0;
    for (std::size_t k = 0; k < fast.size(); ++k) {
      worst = std::max(worst, (fast[k] - ref[k]).norm());
      scale = std::max(scale, ref[k].norm());
    }
    EXPECT_LT(worst / scale, 1e-10) << "lambda " << lambda;
    overall = std::max(overall, worst / scale);
  }
  std::printf("closed form vs 3x3 reference: max relative edge difference %.2e\n", overall);
  // lambda 0: a's edges; lambda 1: b's rotated by R_y.
  InterpolateTriangleEdges(tube.topology, View(a), View(b), al, 0.0, fast);
  const auto ea = EdgesOf(tube.topology, View(a));
  const auto eb = EdgesOf(tube.topology, View(b));
  double w0 = 0, w1 = 0;
  for (std::size_t k = 0; k < fast.size(); ++k) w0 = std::max(w0, (fast[k] - ea[k]).norm());
  InterpolateTriangleEdges(tube.topology, View(a), View(b), al, 1.0, fast);
  for (std::size_t k = 0; k < fast.size(); ++k) w1 = std::max(w1, (fast[k] - al.rotation() * eb[k]).norm());
  EXPECT_LT(w0, 1e-12);
  EXPECT_LT(w1, 1e-12);
}

TEST(InterpolationTest, EndpointsAreAAndAlignedB) {
  const Tube tube = MakeTube(40, 25);
  auto ctx = InterpolationContext::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(ctx.ok()) << ctx.status().ToString();
  const FramePositions a = WobblyPose(tube, 5);
  Tube t2 = tube;
  t2.rest = Twist(tube, 0, 2.0);
  const FramePositions b0 = Bend(t2, 1.5);
  const FramePositions b = RigidlyMoved(View(b0), Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                                        Eigen::Vector3d(2, 0.3, -1));
  const double size = BodySize(View(a));

  auto r0 = InterpolatePosesWithAlignment(*ctx, View(a), View(b), 0.0);
  ASSERT_TRUE(r0.ok());
  EXPECT_LT(MaxDiff(View(r0->positions), View(a)) / size, 1e-6);
  auto r1 = InterpolatePosesWithAlignment(*ctx, View(a), View(b), 1.0);
  ASSERT_TRUE(r1.ok());
  const FramePositions b_aligned =
      RigidlyMoved(View(b), r1->alignment.rotation(),
                   Eigen::Vector3d(r1->alignment.translation.x(), 0, r1->alignment.translation.y()));
  EXPECT_LT(MaxDiff(View(r1->positions), View(b_aligned)) / size, 1e-6);
  // The alignment is the documented default and undoes most of the yaw put in.
  const RigidAlignment expect = AlignForInterpolation(*ctx, View(a), View(b));
  EXPECT_DOUBLE_EQ(r1->alignment.yaw, expect.yaw);
  // Linear interpolation has the same endpoints.
  InterpolationOptions lo;
  lo.weights = ctx->alignment_weights;
  EXPECT_LT(MaxDiff(View(LinearInterpolate(View(a), View(b), 0.0, lo)), View(a)) / size, 1e-6);
  EXPECT_LT(MaxDiff(View(LinearInterpolate(View(a), View(b), 1.0, lo)), View(b_aligned)) / size, 1e-6);
  // The centroid follows the straight line; it can be overridden.
  auto rh = InterpolatePosesWithAlignment(*ctx, View(a), View(b), 0.5);
  ASSERT_TRUE(rh.ok());
  const Eigen::Vector3d mid = 0.5 * (FrameCentroid(View(a)) + FrameCentroid(View(b_aligned)));
  EXPECT_LT((FrameCentroid(View(rh->positions)) - mid).norm(), 1e-5);
  InterpolationOptions opt;
  opt.centroid = Eigen::Vector3d(10, 1, 2);
  const FramePositions moved = InterpolatePoses(*ctx, View(a), View(b), 0.5, opt);
  EXPECT_LT((FrameCentroid(View(moved)) - *opt.centroid).norm(), 1e-5);
  EXPECT_LT(MaxDiff(View(Centred(View(moved))), View(Centred(View(rh->positions)))) / size, 1e-6);
}

TEST(InterpolationTest, InvariantToFloorMotionOfTheTarget) {
  const Tube tube = MakeTube(32, 20);
  auto ctx = InterpolationContext::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(ctx.ok());
  const FramePositions a = WobblyPose(tube, 6);
  const FramePositions b = Bend(tube, 2.0);
  const FramePositions b2 = RigidlyMoved(View(b), Eigen::AngleAxisd(-2.5, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                                         Eigen::Vector3d(-4, 0, 9));
  const FramePositions p1 = InterpolatePoses(*ctx, View(a), View(b), 0.4);
  const FramePositions p2 = InterpolatePoses(*ctx, View(a), View(b2), 0.4);
  EXPECT_LT(MaxDiff(View(p1), View(p2)) / BodySize(View(a)), 1e-5);
}

TEST(InterpolationTest, FlippedAndDegenerateTrianglesStayFinite) {
  const Tube tube = MakeTube(20, 10);
  auto ctx = InterpolationContext::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(ctx.ok());
  FramePositions b = tube.rest;
  b.row(45) = -2.0f * b.row(45) + Eigen::RowVector3f(b(45, 0) * 3, 0, 0);  // pushed through the axis: folds
  const Triangle t = tube.topology.triangles[70];
  b.row(t[0]) = b.row(t[1]);  // a zero-area triangle
  b.row(t[2]) = b.row(t[1]);
  FramePositions fold = tube.rest;  // one vertex folded over its neighbours (normals reversed)
  fold.row(120) = fold.row(120) * -0.2f + Eigen::RowVector3f(fold(120, 0) * 1.2f, 0, 0);
  for (const FramePositions* bb : {&b, &fold})
    for (double lambda : {0.0, 0.3, 0.5, 1.0}) {
      const FramePositions p = InterpolatePoses(*ctx, View(tube.rest), View(*bb), lambda);
      ASSERT_EQ(p.rows(), tube.rest.rows());
      EXPECT_TRUE(p.allFinite()) << lambda;
      std::vector<TriangleEdges> e;
      InterpolateTriangleEdges(tube.topology, View(*bb), View(tube.rest), RigidAlignment{}, lambda, e);
      for (const auto& m : e) ASSERT_TRUE(m.allFinite());
    }
}

// ---------------------------------------------------------------- The batched kernels

/// The batched implementations this machine can run (kPortable always, kAvx2 where the CPU has it).
std::vector<GeodesicKernel> BatchedKernels() {
  std::vector<GeodesicKernel> k = {GeodesicKernel::kPortable};
  if (ResolveGeodesicKernel(GeodesicKernel::kAvx2) == GeodesicKernel::kAvx2) k.push_back(GeodesicKernel::kAvx2);
  return k;
}

TEST(GeodesicKernelTest, BatchedKernelsMatchTheScalarForm) {
  const EdgeCase ec = TwistedAndBent();
  const Tube& tube = ec.tube;
  const FramePositions &a = ec.a, &b = ec.b;
  const RigidAlignment& al = ec.al;
  // Special triangles for the fallback: a zero-area one, a zero edge, a fold, and one equal in a and b.
  FramePositions bs = b;
  const Triangle t = tube.topology.triangles[70];
  bs.row(t[0]) = bs.row(t[1]);
  bs.row(t[2]) = bs.row(t[1]);
  const Triangle t3 = tube.topology.triangles[150];
  bs.row(t3[0]) = bs.row(t3[2]);
  bs.row(120) = bs.row(120) * -0.2f + Eigen::RowVector3f(bs(120, 0) * 1.2f, 0, 0);
  std::vector<TriangleEdges> fast, ref;
  for (const GeodesicKernel kernel : BatchedKernels())
    for (const FramePositions* bb : std::initializer_list<const FramePositions*>{&b, &bs, &a})
      for (double lambda : {0.0, 0.25, 0.5, 0.8, 1.0, 1.3, -0.2, 7.0, 1e7}) {
        InterpolateTriangleEdges(tube.topology, View(a), View(*bb), al, lambda, ref, GeodesicKernel::kScalar);
        InterpolateTriangleEdges(tube.topology, View(a), View(*bb), al, lambda, fast, kernel);
        ASSERT_EQ(fast.size(), ref.size());
        double worst = 0, scale = 0;
        for (std::size_t k = 0; k < fast.size(); ++k) {
          if (!ref[k].allFinite()) {  // lambda 1e7: both overflow the same way (scalar fallback)
            EXPECT_EQ(fast[k].allFinite(), ref[k].allFinite());
            continue;
          }
          worst = std::max(worst, (fast[k] - ref[k]).norm());
          scale = std::max(scale, ref[k].norm());
        }
        EXPECT_LE(worst, 1e-13 * scale) << GeodesicKernelName(kernel) << " lambda " << lambda;
      }
}

struct Comparison {
  double geo_volume, lin_volume;          // relative to the rest volume
  double geo_dist_ideal, lin_dist_ideal;  // mean edge distortion against the ideal half-way pose
  double geo_dist_rest, lin_dist_rest;    // ... against the rest pose
  double geo_rms_ideal, lin_rms_ideal;    // RMS vertex distance to the ideal half-way pose / radius
};

Comparison CompareAtHalf(const Tube& tube, const FramePositions& target, const FramePositions& ideal_half,
                         const char* name) {
  auto ctx = InterpolationContext::Create(tube.topology, View(tube.rest));
  EXPECT_TRUE(ctx.ok());
  const FramePositions geo = InterpolatePoses(*ctx, View(tube.rest), View(target), 0.5);
  InterpolationOptions lo;
  lo.weights = ctx->alignment_weights;
  const FramePositions lin = LinearInterpolate(View(tube.rest), View(target), 0.5, lo);
  const double v0 = SignedVolume(tube.topology, View(tube.rest));
  // The ideal half pose, placed like the results (centroid on the straight line, same alignment).
  const RigidAlignment al = AlignForInterpolation(*ctx, View(tube.rest), View(target));
  FramePositions ideal = Centred(View(ideal_half));
  const Eigen::Vector3d c = 0.5 * (FrameCentroid(View(tube.rest)) + al.apply(FrameCentroid(View(target))));
  ideal.rowwise() += c.transpose().cast<float>();
  auto rms = [&](const FramePositions& p) {
    return std::sqrt((p.cast<double>() - ideal.cast<double>()).rowwise().squaredNorm().mean()) / tube.radius;
  };
  Comparison r;
  r.geo_volume = SignedVolume(tube.topology, View(geo)) / v0;
  r.lin_volume = SignedVolume(tube.topology, View(lin)) / v0;
  r.geo_dist_ideal = MeanEdgeLengthDistortion(tube.topology, View(geo), View(ideal));
  r.lin_dist_ideal = MeanEdgeLengthDistortion(tube.topology, View(lin), View(ideal));
  r.geo_dist_rest = MeanEdgeLengthDistortion(tube.topology, View(geo), View(tube.rest));
  r.lin_dist_rest = MeanEdgeLengthDistortion(tube.topology, View(lin), View(tube.rest));
  r.geo_rms_ideal = rms(geo);
  r.lin_rms_ideal = rms(lin);
  std::printf(
      "[%s] %u V, %u F, lambda 0.5: volume / rest  geodesic %.4f  linear %.4f;  mean edge distortion vs ideal half "
      "pose  geodesic %.4f  linear %.4f  (vs rest %.4f / %.4f; target vs rest %.4f);  RMS to ideal / radius  "
      "geodesic %.4f  linear %.4f;  target volume / rest %.4f\n",
      name, tube.topology.num_vertices, tube.topology.num_triangles(), r.geo_volume, r.lin_volume, r.geo_dist_ideal,
      r.lin_dist_ideal, r.geo_dist_rest, r.lin_dist_rest,
      MeanEdgeLengthDistortion(tube.topology, View(target), View(tube.rest)), r.geo_rms_ideal, r.lin_rms_ideal,
      SignedVolume(tube.topology, View(target)) / v0);
  return r;
}

TEST(InterpolationTest, TwistBy180DegreesKeepsVolumeLinearCollapses) {
  const Tube tube = MakeTube(64, 41);  // 2626 vertices, 5248 triangles
  // 0 -> 180 degrees along the axis: the far end turns by pi. At exactly pi the shortest rotation is
  // ambiguous, so the far cap's triangles could go either way; stop just short of it (179 degrees).
  const double angle = 179.0 * kPi / 180.0;
  const Comparison c = CompareAtHalf(tube, Twist(tube, 0, angle), Twist(tube, 0, 0.5 * angle), "twist 0..179 deg");
  EXPECT_NEAR(c.geo_volume, 1.0, 0.02);
  EXPECT_LT(c.lin_volume, 0.6);  // loses more than 40%
  EXPECT_LT(c.geo_dist_ideal, 0.01);
  EXPECT_GT(c.lin_dist_ideal, 0.1);
  // The symmetric twist (-90 .. +90 degrees, the same 180-degree total).
  const Comparison s =
      CompareAtHalf(tube, Twist(tube, -kPi / 2, kPi / 2), Twist(tube, -kPi / 4, kPi / 4), "twist -90..90 deg");
  EXPECT_NEAR(s.geo_volume, 1.0, 0.02);
  EXPECT_LT(s.lin_volume, 0.85);
}

TEST(InterpolationTest, BendBy90And150DegreesKeepsVolume) {
  const Tube tube = MakeTube(64, 41);
  const Comparison c90 = CompareAtHalf(tube, Bend(tube, kPi / 2), Bend(tube, kPi / 4), "bend 90 deg");
  EXPECT_NEAR(c90.geo_volume, 1.0, 0.02);
  const Comparison c = CompareAtHalf(tube, Bend(tube, 150 * kPi / 180), Bend(tube, 75 * kPi / 180), "bend 150 deg");
  EXPECT_NEAR(c.geo_volume, 1.0, 0.02);
  EXPECT_LT(c.lin_volume, c.geo_volume);
  EXPECT_LT(c.geo_dist_ideal, c.lin_dist_ideal);
}

TEST(InterpolationTest, ConstraintsPinVerticesDuringTheBlend) {
  const Tube tube = MakeTube(32, 20);
  auto ctx = InterpolationContext::Create(tube.topology, View(tube.rest));
  ASSERT_TRUE(ctx.ok());
  const FramePositions b = Bend(tube, 1.5);
  // Pin the first ring where it is in the rest pose (a "planted" end).
  InterpolationOptions opt;
  std::vector<PositionConstraint> cons;
  for (std::uint32_t j = 0; j < 32; ++j) cons.push_back({j, tube.rest.row(j).cast<double>().transpose(), 1e4});
  opt.constraints = cons;
  opt.alignment = RigidAlignment{};
  auto r = InterpolatePosesWithAlignment(*ctx, View(tube.rest), View(b), 0.5, opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  double worst = 0;
  for (const auto& c : cons)
    worst = std::max(worst, (r->positions.row(c.vertex).cast<double>().transpose() - c.position).norm());
  EXPECT_LT(worst, 1e-3);
  EXPECT_EQ(ctx->solver.cached_factorizations(), 1u);
}

// ---------------------------------------------------------------- Real data: the crane

TEST(InterpolationTest, CraneFrames) {
  const auto dir = essgraph::testing::ExtractedData() / "crane";
  ESSGRAPH_REQUIRE_PATH(dir);
  auto ds = LoadDataset(dir.string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  const Clip& clip = ds->clips[0];
  ASSERT_GE(clip.num_frames, 41u);
  auto ctx = InterpolationContext::Create(ds->topology, clip.frame(0));
  ASSERT_TRUE(ctx.ok()) << ctx.status().ToString();
  const TopologyReport topo = AnalyseTopology(ds->topology);
  const double size = BodySize(clip.frame(0));
  for (std::uint32_t gap : {4u, 10u, 40u, 80u, 120u, 174u}) {
    const std::uint32_t fa = 0, fb = fa + gap, fm = fa + gap / 2;
    const FrameView a = clip.frame(fa), b = clip.frame(fb), mid = clip.frame(fm);
    auto geo = InterpolatePosesWithAlignment(*ctx, a, b, 0.5);
    ASSERT_TRUE(geo.ok());
    InterpolationOptions lo;
    lo.weights = ctx->alignment_weights;
    const FramePositions lin = LinearInterpolate(a, b, 0.5, lo);
    ASSERT_TRUE(geo->positions.allFinite());
    // Endpoints.
    EXPECT_LT(MaxDiff(View(InterpolatePoses(*ctx, a, b, 0.0)), a) / size, 1e-6);
    // Against the recorded middle frame (moved like the results: b's alignment applied halfway is not
    // the same as the recorded motion, so compare shapes: centred, with the middle frame aligned onto a).
    const RigidAlignment am = AlignForInterpolation(*ctx, a, mid);
    const FramePositions mid_al =
        RigidlyMoved(mid, am.rotation(), Eigen::Vector3d(am.translation.x(), 0, am.translation.y()));
    auto rms = [&](const FramePositions& p) {
      return std::sqrt(
          (Centred(View(p)).cast<double>() - Centred(View(mid_al)).cast<double>()).rowwise().squaredNorm().mean());
    };
    const double va = SignedVolume(ds->topology, a), vb = SignedVolume(ds->topology, b);
    const double vg = SignedVolume(ds->topology, View(geo->positions)), vl = SignedVolume(ds->topology, View(lin));
    const double dg = MeanEdgeLengthDistortion(ds->topology, View(geo->positions), View(mid_al));
    const double dl = MeanEdgeLengthDistortion(ds->topology, View(lin), View(mid_al));
    std::printf(
        "[crane %u V %u F, watertight %d] frames %u,%u (mid %u), yaw %.3f rad: volume / mean(end volumes)  geodesic "
        "%.4f  linear %.4f;  RMS to recorded mid frame  geodesic %.2f mm  linear %.2f mm;  mean edge distortion vs "
        "mid frame  geodesic %.4f  linear %.4f\n",
        ds->topology.num_vertices, ds->topology.num_triangles(), int(topo.watertight()), fa, fb, fm, geo->alignment.yaw,
        vg / (0.5 * (va + vb)), vl / (0.5 * (va + vb)), 1e3 * rms(geo->positions), 1e3 * rms(lin), dg, dl);
    if (gap <= 10) {
      EXPECT_LT(rms(geo->positions), 0.01 * size);  // short gaps: nearly the recorded middle frame
    }
    // Measured: geodesic within 0.4% of the mean end volume for every gap; linear loses 4-12% for gaps
    // of 40 frames and more (11.7% for 0 -> 120, where the body has turned by 153 degrees).
    EXPECT_NEAR(vg / (0.5 * (va + vb)), 1.0, 0.01);
    if (gap == 120) {
      EXPECT_LT(vl / (0.5 * (va + vb)), 0.93);
    }
  }
}

}  // namespace
}  // namespace essgraph
