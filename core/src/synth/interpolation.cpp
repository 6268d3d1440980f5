#include "essgraph/synth/interpolation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

#include "synth/geodesic_kernel.h"
#include "util/cephes_math.h"
#include "util/frame_math.h"

namespace essgraph {
namespace {

/// Orthonormal frame Q = [q1, q2, q3] of a triangle (q1 along v1 - v3, q3 the unit normal) and its
/// in-plane edge coordinates, [v1 - v3, v2 - v3] = Q[:, 0:2] [[p11, p12], [0, p22]]; regularised as
/// pose_distance.cpp does (p11 >= kDegenerateEdge, p11 p22 >= kDegenerateDoubleArea).
struct Frame {
  Eigen::Matrix3d q;
  double p11, p12, p22;
};

inline Frame MakeFrame(const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
  Frame t;
  const double len1 = e1.norm();
  const Eigen::Vector3d q1 = len1 > 0 ? Eigen::Vector3d(e1 / len1) : Eigen::Vector3d::UnitX();
  t.p11 = std::max(len1, kDegenerateEdge);
  const Eigen::Vector3d c = q1.cross(e2);
  const double h = c.norm();
  const Eigen::Vector3d q3 = h > 0 ? Eigen::Vector3d(c / h) : frame_math::AnyPerpendicular(q1);
  t.p12 = e2.dot(q1);
  t.p22 = std::max(h, kDegenerateDoubleArea / t.p11);
  t.q.col(0) = q1;
  t.q.col(1) = q3.cross(q1);
  t.q.col(2) = q3;
  return t;
}

inline Eigen::Vector3d Row(const FrameView& f, std::uint32_t v) { return f.row(v).cast<double>().transpose(); }

inline void Edges(const FrameView& f, const Triangle& t, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  const Eigen::Vector3d v3 = Row(f, t[2]);
  e1 = Row(f, t[0]) - v3;
  e2 = Row(f, t[1]) - v3;
}

/// Rotation power R^lambda of a unit quaternion along the shortest geodesic (w >= 0).
inline Eigen::Matrix3d RotationPower(Eigen::Quaterniond q, double lambda) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double vn = q.vec().norm();
  if (!(vn > 0)) return Eigen::Matrix3d::Identity();
  const double half = cephes::AtanPositive(vn, q.w());  // [0, pi/2]
  const double scale = std::sin(lambda * half) / vn;
  const Eigen::Quaterniond ql(std::cos(lambda * half), scale * q.x(), scale * q.y(), scale * q.z());
  return ql.toRotationMatrix();
}

/// The closed form of the header for one triangle: a's edges (ea1, ea2) and b's, already rotated by R_y.
inline TriangleEdges GeodesicEdges(const Eigen::Vector3d& ea1, const Eigen::Vector3d& ea2, const Eigen::Vector3d& eb1,
                                   const Eigen::Vector3d& eb2, double lambda) {
  const Frame fa = MakeFrame(ea1, ea2);
  const Frame fb = MakeFrame(eb1, eb2);
  // A = P_b P_a^-1 = [[al, be], [0, ga]], det A = al * ga > 0.
  const double al = fb.p11 / fa.p11, ga = fb.p22 / fa.p22;
  const double be = (fb.p12 * fa.p11 - fb.p11 * fa.p12) / (fa.p11 * fa.p22);
  const double hs = std::sqrt((al + ga) * (al + ga) + be * be);  // sigma1 + sigma2
  const double ks = std::sqrt((al - ga) * (al - ga) + be * be);  // sigma1 - sigma2
  // 2D polar: R_phi = [[c, -s], [s, c]], (c, s) = (al + ga, -be) / H; S_2 = R_phi^T A.
  const double c = (al + ga) / hs, s = -be / hs;
  const double s00 = c * al, s11 = c * ga - s * be, s01 = 0.5 * ((c * be + s * ga) - s * al);
  const double m = 0.5 * hs, d = 0.5 * ks;
  const double det = al * ga;
  // ln sigma1 = ln((H + K) / 2), ln sigma2 = ln det - ln sigma1 (no cancellation in sigma2 = det / sigma1).
  const double ls1 = std::log(0.5 * (hs + ks)), ls2 = std::log(det) - ls1;
  // S_2^lambda = sigma2^lambda (I + (sigma1^lambda / sigma2^lambda - 1) (S_2 - sigma2 I) / (2 d)):
  // with e2 = sigma2^lambda and em = expm1(lambda (ls1 - ls2)) (accurate for nearly equal sigmas),
  // S_2^lambda = e2 ((1 + em / 2) I + (em / 2) D / d), D = S_2 - m I.
  const double e2 = std::exp(lambda * ls2);
  const double em = std::expm1(lambda * (ls1 - ls2));
  const double ch = e2 * (1.0 + 0.5 * em);
  // em / (2 d) -> lambda (ls1 - ls2) / (2 d) -> lambda / m as d -> 0 (ls1 - ls2 = 2 atanh(d / m)).
  const double sd = d > 1e-8 * m ? e2 * 0.5 * em / d : e2 * lambda / m;
  const double t00 = ch + sd * (s00 - m), t11 = ch + sd * (s11 - m), t01 = sd * s01;
  // Y = S_2^lambda P_a
  const double y00 = t00 * fa.p11, y01 = t00 * fa.p12 + t01 * fa.p22;
  const double y10 = t01 * fa.p11, y11 = t01 * fa.p12 + t11 * fa.p22;
  // U = Q_a[:, 0:2] Y
  TriangleEdges u;
  u.col(0) = y00 * fa.q.col(0) + y10 * fa.q.col(1);
  u.col(1) = y01 * fa.q.col(0) + y11 * fa.q.col(1);
  // R = Q_b blockdiag(R_phi, 1) Q_a^T
  Eigen::Matrix3d mb;
  mb.col(0) = c * fb.q.col(0) + s * fb.q.col(1);
  mb.col(1) = -s * fb.q.col(0) + c * fb.q.col(1);
  mb.col(2) = fb.q.col(2);
  const Eigen::Matrix3d rot = mb * fa.q.transpose();
  if (lambda == 1.0) return rot * u;  // exactly R (no power round-off)
  return RotationPower(Eigen::Quaterniond(rot), lambda) * u;
}

template <class Fn>
void ForEachTrianglePair(const std::vector<Triangle>& tris, const FrameView& a, const FrameView& b,
                         const RigidAlignment& alignment, std::vector<TriangleEdges>& out, Fn&& fn) {
  assert(a.rows() == b.rows());
  const Eigen::Matrix3d ry = alignment.rotation();
  out.resize(tris.size());
  for (std::size_t k = 0; k < tris.size(); ++k) {
    Eigen::Vector3d ea1, ea2, eb1, eb2;
    Edges(a, tris[k], ea1, ea2);
    Edges(b, tris[k], eb1, eb2);
    out[k] = fn(ea1, ea2, Eigen::Vector3d(ry * eb1), Eigen::Vector3d(ry * eb2));
  }
}

/// One triangle by the scalar form (the batched kernel's fallback).
struct ScalarFallback {
  const std::vector<Triangle>* tris;
  const FrameView* a;
  const FrameView* b;
  Eigen::Matrix3d ry;
  double lambda;
  TriangleEdges* out;

  static void Run(void* context, std::size_t k) {
    const ScalarFallback& f = *static_cast<const ScalarFallback*>(context);
    Eigen::Vector3d ea1, ea2, eb1, eb2;
    Edges(*f.a, (*f.tris)[k], ea1, ea2);
    Edges(*f.b, (*f.tris)[k], eb1, eb2);
    f.out[k] = GeodesicEdges(ea1, ea2, Eigen::Vector3d(f.ry * eb1), Eigen::Vector3d(f.ry * eb2), f.lambda);
  }
};

bool CpuHasAvx2Fma() {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has && geodesic_kernel::Avx2Compiled();
#else
  return false;
#endif
}

GeodesicKernel KernelFromEnvironment() {
  static const GeodesicKernel k = [] {
    const char* v = std::getenv("ESSGRAPH_GEODESIC_KERNEL");
    if (v == nullptr) return GeodesicKernel::kAuto;
    if (std::strcmp(v, "scalar") == 0) return GeodesicKernel::kScalar;
    if (std::strcmp(v, "portable") == 0) return GeodesicKernel::kPortable;
    if (std::strcmp(v, "avx2") == 0) return GeodesicKernel::kAvx2;
    return GeodesicKernel::kAuto;
  }();
  return k;
}

void GeodesicEdgesAll(const std::vector<Triangle>& tris, const FrameView& a, const FrameView& b,
                      const RigidAlignment& alignment, double lambda, std::vector<TriangleEdges>& out,
                      GeodesicKernel kernel) {
  assert(a.rows() == b.rows());
  kernel = ResolveGeodesicKernel(kernel);
  if (kernel == GeodesicKernel::kScalar) {
    ForEachTrianglePair(tris, a, b, alignment, out,
                        [lambda](const Eigen::Vector3d& ea1, const Eigen::Vector3d& ea2, const Eigen::Vector3d& eb1,
                                 const Eigen::Vector3d& eb2) { return GeodesicEdges(ea1, ea2, eb1, eb2, lambda); });
    return;
  }
  out.resize(tris.size());
  ScalarFallback fallback{&tris, &a, &b, alignment.rotation(), lambda, out.data()};
  geodesic_kernel::Args args;
  args.a = a.data();
  args.b = b.data();
  static_assert(sizeof(Triangle) == 3 * sizeof(std::uint32_t) && sizeof(TriangleEdges) == 6 * sizeof(double));
  args.triangles = tris.empty() ? nullptr : tris.front().data();
  args.num_triangles = tris.size();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) args.ry[3 * r + c] = fallback.ry(r, c);
  args.lambda = lambda;
  args.degenerate_edge = kDegenerateEdge;
  args.degenerate_double_area = kDegenerateDoubleArea;
  args.out = out.empty() ? nullptr : out.front().data();
  args.fallback = &ScalarFallback::Run;
  args.fallback_context = &fallback;
  if (kernel == GeodesicKernel::kAvx2)
    geodesic_kernel::RunAvx2(args);
  else
    geodesic_kernel::RunPortable(args);
}

Eigen::Matrix3d FrameMatrix(const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
  const Frame f = MakeFrame(e1, e2);
  Eigen::Matrix3d p;
  p << f.p11, f.p12, 0, 0, f.p22, 0, 0, 0, std::sqrt(f.p11 * f.p22);
  return f.q * p;
}

Eigen::Vector3d AlignedMean(const Eigen::Vector3d& mean_b, const RigidAlignment& alignment) {
  return alignment.apply(mean_b);
}

}  // namespace

GeodesicKernel ResolveGeodesicKernel(GeodesicKernel requested) {
  if (requested == GeodesicKernel::kAuto) requested = KernelFromEnvironment();
  if (requested == GeodesicKernel::kAuto) requested = GeodesicKernel::kAvx2;
  if (requested == GeodesicKernel::kAvx2 && !CpuHasAvx2Fma()) requested = GeodesicKernel::kPortable;
  return requested;
}

const char* GeodesicKernelName(GeodesicKernel kernel) {
  switch (kernel) {
    case GeodesicKernel::kScalar:
      return "scalar";
    case GeodesicKernel::kPortable:
      return "portable";
    case GeodesicKernel::kAvx2:
      return "avx2";
    case GeodesicKernel::kAuto:
      break;
  }
  return "auto";
}

StatusOr<InterpolationContext> InterpolationContext::Create(const Topology& topology, const FrameView& reference) {
  ESSGRAPH_ASSIGN_OR_RETURN(PoissonSolver solver, PoissonSolver::Create(topology, reference));
  InterpolationContext ctx{std::move(solver), VertexAreaWeights(topology, reference)};
  return ctx;
}

RigidAlignment AlignForInterpolation(const InterpolationContext& context, const FrameView& a, const FrameView& b) {
  return AlignOnFloor(a, b, context.alignment_weights);
}

void InterpolateTriangleEdges(const Topology& topology, const FrameView& a, const FrameView& b,
                              const RigidAlignment& alignment, double lambda, std::vector<TriangleEdges>& out,
                              GeodesicKernel kernel) {
  GeodesicEdgesAll(topology.triangles, a, b, alignment, lambda, out, kernel);
}

void InterpolateTriangleEdges(const InterpolationContext& context, const FrameView& a, const FrameView& b,
                              const RigidAlignment& alignment, double lambda, std::vector<TriangleEdges>& out,
                              GeodesicKernel kernel) {
  GeodesicEdgesAll(context.solver.triangles(), a, b, alignment, lambda, out, kernel);
}

void InterpolateTriangleEdgesReference(const Topology& topology, const FrameView& a, const FrameView& b,
                                       const RigidAlignment& alignment, double lambda,
                                       std::vector<TriangleEdges>& out) {
  ForEachTrianglePair(
      topology.triangles, a, b, alignment, out,
      [lambda](const Eigen::Vector3d& ea1, const Eigen::Vector3d& ea2, const Eigen::Vector3d& eb1,
               const Eigen::Vector3d& eb2) -> TriangleEdges {
        const Eigen::Matrix3d fa = FrameMatrix(ea1, ea2), fb = FrameMatrix(eb1, eb2);
        const Eigen::Matrix3d t = fb * fa.inverse();
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(t, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Eigen::Matrix3d u = svd.matrixU();
        const Eigen::Matrix3d v = svd.matrixV();
        if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);  // not reached: det T > 0
        const Eigen::Matrix3d rot = u * v.transpose();
        const Eigen::Matrix3d sym = rot.transpose() * t;  // = V Sigma V^T
        const Eigen::AngleAxisd aa(rot);
        const Eigen::Matrix3d rot_l = Eigen::AngleAxisd(lambda * aa.angle(), aa.axis()).toRotationMatrix();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(sym);
        const Eigen::Vector3d pw =
            es.eigenvalues().array().log().unaryExpr([lambda](double l) { return std::exp(lambda * l); });
        const Eigen::Matrix3d sym_l = es.eigenvectors() * pw.asDiagonal() * es.eigenvectors().transpose();
        return rot_l * sym_l * fa.leftCols<2>();
      });
}

StatusOr<InterpolationResult> InterpolatePosesWithAlignment(const InterpolationContext& context, const FrameView& a,
                                                            const FrameView& b, double lambda,
                                                            const InterpolationOptions& options) {
  const std::uint32_t nv = context.num_vertices();
  if (a.rows() != Eigen::Index(nv) || b.rows() != Eigen::Index(nv))
    return InvalidArgumentError("InterpolatePoses: poses have " + std::to_string(a.rows()) + " and " +
                                std::to_string(b.rows()) + " vertices, the context " + std::to_string(nv));
  if (!options.weights.empty() && options.weights.size() != nv)
    return InvalidArgumentError("InterpolatePoses: " + std::to_string(options.weights.size()) +
                                " alignment weights for " + std::to_string(nv) + " vertices");
  if (!std::isfinite(lambda)) return InvalidArgumentError("InterpolatePoses: lambda is not finite");
  InterpolationResult result;
  result.alignment =
      options.alignment
          ? *options.alignment
          : AlignOnFloor(
                a, b, options.weights.empty() ? std::span<const double>(context.alignment_weights) : options.weights);
  const PoissonSolver& solver = context.solver;
  std::vector<TriangleEdges> edges;
  GeodesicEdgesAll(solver.triangles(), a, b, result.alignment, lambda, edges, options.kernel);
  PositionsXd rhs, x;
  solver.BuildRhs(edges, rhs);
  ESSGRAPH_RETURN_IF_ERROR(solver.Solve(rhs, options.constraints, x));

  // Placement: each unconstrained component's mean on the straight line between its means in a and b'.
  const std::vector<Eigen::Vector3d> ma = solver.ComponentMeans(a), mb = solver.ComponentMeans(b);
  std::vector<std::uint8_t> constrained(solver.num_components(), 0);
  for (const auto& c : options.constraints) constrained[solver.vertex_component()[c.vertex]] = 1;
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  if (options.centroid) {
    const Eigen::Vector3d ca = FrameCentroid(a), cb = AlignedMean(FrameCentroid(b), result.alignment);
    delta = *options.centroid - ((1 - lambda) * ca + lambda * cb);
  }
  std::vector<Eigen::Vector3d> target(solver.num_components());
  for (std::uint32_t c = 0; c < solver.num_components(); ++c)
    target[c] = constrained[c]
                    ? Eigen::Vector3d::Zero()
                    : Eigen::Vector3d((1 - lambda) * ma[c] + lambda * AlignedMean(mb[c], result.alignment) + delta);
  const auto& comp = solver.vertex_component();
  result.positions.resize(nv, 3);
  for (std::uint32_t v = 0; v < nv; ++v)
    result.positions.row(v) = (x.row(v) + target[comp[v]].transpose()).cast<float>();
  return result;
}

FramePositions InterpolatePoses(const InterpolationContext& context, const FrameView& a, const FrameView& b,
                                double lambda, const InterpolationOptions& options) {
  auto r = InterpolatePosesWithAlignment(context, a, b, lambda, options);
  if (!r.ok()) return FramePositions(0, 3);
  return std::move(r->positions);
}

FramePositions LinearInterpolate(const FrameView& a, const FrameView& b, double lambda,
                                 const InterpolationOptions& options) {
  assert(a.rows() == b.rows());
  const RigidAlignment al = options.alignment ? *options.alignment : AlignOnFloor(a, b, options.weights);
  const Eigen::Matrix3d ry = al.rotation();
  const Eigen::Vector3d t(al.translation.x(), 0, al.translation.y());
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  if (options.centroid)
    delta = *options.centroid - ((1 - lambda) * FrameCentroid(a) + lambda * al.apply(FrameCentroid(b)));
  FramePositions out(a.rows(), 3);
  for (Eigen::Index v = 0; v < a.rows(); ++v) {
    const Eigen::Vector3d pa = a.row(v).cast<double>().transpose();
    const Eigen::Vector3d pb = ry * b.row(v).cast<double>().transpose() + t;
    out.row(v) = ((1 - lambda) * pa + lambda * pb + delta).transpose().cast<float>();
  }
  return out;
}

double SignedVolume(const Topology& topology, const FrameView& positions) {
  double sum = 0;
  for (const Triangle& t : topology.triangles) {
    const Eigen::Vector3d p = Row(positions, t[0]), q = Row(positions, t[1]), r = Row(positions, t[2]);
    sum += p.dot(q.cross(r));
  }
  return sum / 6.0;
}

double MeanEdgeLengthDistortion(const Topology& topology, const FrameView& x, const FrameView& ref) {
  assert(x.rows() == ref.rows());
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  edges.reserve(3 * topology.triangles.size());
  for (const Triangle& t : topology.triangles)
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t u = t[i], v = t[(i + 1) % 3];
      edges.emplace_back(std::min(u, v), std::max(u, v));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  double sum = 0;
  std::size_t n = 0;
  for (const auto& [u, v] : edges) {
    const double lr = (Row(ref, u) - Row(ref, v)).norm();
    if (!(lr > 0)) continue;
    sum += std::abs((Row(x, u) - Row(x, v)).norm() / lr - 1.0);
    ++n;
  }
  return n ? sum / double(n) : 0.0;
}

}  // namespace essgraph
