#include "essgraph/metric/pose_distance.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "metric/pose_kernel.h"
#include "util/cephes_math.h"
#include "util/frame_math.h"

namespace essgraph {
namespace {

constexpr double kSqrt2 = 1.4142135623730951;
constexpr double kInvSqrt2 = 0.7071067811865476;

/// Orthonormal frame Q = [q1, q2, q3] of a triangle and its in-plane edge coordinates P, so that
/// [v1 - v3, v2 - v3] = Q[:, 0:2] * P (exactly, unless regularised).
struct TriangleFrame {
  Eigen::Matrix3d q;
  double p11 = 0, p12 = 0, p22 = 0;
  bool regularised = false;
};

TriangleFrame MakeTriangleFrame(const Eigen::Vector3d& v1, const Eigen::Vector3d& v2, const Eigen::Vector3d& v3) {
  const Eigen::Vector3d e1 = v1 - v3, e2 = v2 - v3;
  TriangleFrame t;
  const double len1 = e1.norm();
  const Eigen::Vector3d q1 = len1 > 0 ? Eigen::Vector3d(e1 / len1) : Eigen::Vector3d::UnitX();
  t.p11 = std::max(len1, kDegenerateEdge);
  const Eigen::Vector3d c = q1.cross(e2);  // (e1 x e2) / |e1|: the normal times the height over e1
  const double h = c.norm();
  const Eigen::Vector3d q3 = h > 0 ? Eigen::Vector3d(c / h) : frame_math::AnyPerpendicular(q1);
  const double h_min = kDegenerateDoubleArea / t.p11;
  t.p12 = e2.dot(q1);
  t.p22 = std::max(h, h_min);
  t.regularised = len1 < kDegenerateEdge || h < h_min;
  t.q.col(0) = q1;
  t.q.col(1) = q3.cross(q1);
  t.q.col(2) = q3;
  return t;
}

Eigen::Vector3d Row(const FrameView& f, std::uint32_t v) { return f.row(v).cast<double>().transpose(); }

double Weight(std::span<const double> weights, std::size_t i) {
  return weights.empty() ? 1.0 : std::max(weights[i], 0.0);
}

/// Weighted means of x and z; falls back to the plain mean if the weights sum to zero.
void WeightedMeanXZ(const FrameView& f, std::span<const double> weights, double& mx, double& mz, double& wsum) {
  const std::size_t n = static_cast<std::size_t>(f.rows());
  double sx = 0, sz = 0, sw = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = Weight(weights, i);
    sx += w * f(i, 0);
    sz += w * f(i, 2);
    sw += w;
  }
  if (!(sw > 0)) {
    sx = sz = 0;
    for (std::size_t i = 0; i < n; ++i) {
      sx += f(i, 0);
      sz += f(i, 2);
    }
    mx = n ? sx / double(n) : 0;
    mz = n ? sz / double(n) : 0;
  } else {
    mx = sx / sw;
    mz = sz / sw;
  }
  wsum = sw;
}

RigidAlignment AlignmentFromSums(double c, double s, double amx, double amz, double bmx, double bmz) {
  RigidAlignment r;
  r.yaw = (c == 0 && s == 0) ? 0.0 : std::atan2(s, c);
  const double cy = std::cos(r.yaw), sy = std::sin(r.yaw);
  r.translation = Eigen::Vector2d(amx - (cy * bmx + sy * bmz), amz - (-sy * bmx + cy * bmz));
  return r;
}

// atanh(x) for 0 <= x <= 0.5 (Cephes rational approximation), within 3e-16 relative; exactly 0 at 0.
inline double AtanhHalf(double x) {
  const double z = x * x;
  const double p = (((-8.54074331929669305196E-1 * z + 1.20426861384072379242E1) * z - 4.61252884198732692637E1) * z +
                    6.54566728676544377376E1) *
                       z -
                   3.09092539379866942570E1;
  const double q =
      ((((z - 1.95638849376911654834E1) * z + 1.08938092147140262656E2) * z - 2.49839401325893582852E2) * z +
       2.52006675691344555838E2) *
          z -
      9.27277618139601130017E1;
  return x + x * z * (p / q);
}

}  // namespace

std::vector<double> VertexAreaWeights(const Topology& topology, const FrameView& frame) {
  std::vector<double> w(topology.num_vertices, 0.0);
  for (const Triangle& t : topology.triangles) {
    const Eigen::Vector3d a = Row(frame, t[0]), b = Row(frame, t[1]), c = Row(frame, t[2]);
    const double third = (b - a).cross(c - a).norm() / 6.0;
    for (std::uint32_t v : t) w[v] += third;
  }
  return w;
}

template <class Scalar>
void ComputePoseFeaturesInto(const Topology& topology, const FrameView& frame, std::span<const double> weights,
                             BasicPoseFeatures<Scalar>& out) {
  assert(frame.rows() == topology.num_vertices);
  assert(weights.empty() || weights.size() == topology.num_vertices);
  const std::size_t nf = topology.triangles.size();
  out.triangles.resize(nf);
  for (std::size_t k = 0; k < nf; ++k) {
    const Triangle& tri = topology.triangles[k];
    const TriangleFrame tf = MakeTriangleFrame(Row(frame, tri[0]), Row(frame, tri[1]), Row(frame, tri[2]));
    Eigen::Quaterniond q(tf.q);
    q.normalize();
    if (q.w() < 0) q.coeffs() = -q.coeffs();  // canonical sign (not needed by the distance; deterministic)
    auto& o = out.triangles[k];
    o.qw = Scalar(q.w());
    o.qx = Scalar(q.x());
    o.qy = Scalar(q.y());
    o.qz = Scalar(q.z());
    o.p11 = Scalar(tf.p11);
    o.p12 = Scalar(tf.p12);
    o.p22 = Scalar(tf.p22);
    // From the stored (possibly rounded) values, so that identical features give exactly D = 0.
    o.log_double_area = Scalar(std::log(double(o.p11) * double(o.p22)));
  }
  const std::size_t nv = static_cast<std::size_t>(frame.rows());
  double wsum = 0;
  WeightedMeanXZ(frame, weights, out.mean_x, out.mean_z, wsum);
  out.centred_xz.resize(2 * nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const double sw = wsum > 0 ? std::sqrt(Weight(weights, i)) : 0.0;
    out.centred_xz[2 * i] = Scalar(sw * (frame(i, 0) - out.mean_x));
    out.centred_xz[2 * i + 1] = Scalar(sw * (frame(i, 2) - out.mean_z));
  }
}

Eigen::Matrix3d RigidAlignment::rotation() const {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

RigidAlignment RigidAlignment::inverse() const {
  RigidAlignment r;
  r.yaw = -yaw;
  const Eigen::Vector3d t = r.rotation() * Eigen::Vector3d(translation.x(), 0, translation.y());
  r.translation = Eigen::Vector2d(-t.x(), -t.z());
  return r;
}

FloorMean WeightedFloorMean(const FrameView& f, std::span<const double> weights) {
  FloorMean m;
  WeightedMeanXZ(f, weights, m.x, m.z, m.weight);
  return m;
}

RigidAlignment AlignOnFloor(const FrameView& a, const FrameView& b, std::span<const double> weights) {
  return AlignOnFloor(a, b, WeightedFloorMean(a, weights), WeightedFloorMean(b, weights), weights);
}

RigidAlignment AlignOnFloor(const FrameView& a, const FrameView& b, const FloorMean& ma, const FloorMean& mb,
                            std::span<const double> weights) {
  assert(a.rows() == b.rows());
  assert(weights.empty() || weights.size() == std::size_t(a.rows()));
  const double amx = ma.x, amz = ma.z, bmx = mb.x, bmz = mb.z, wa = ma.weight;
  double c = 0, s = 0;
  if (wa > 0) {
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      const double w = Weight(weights, std::size_t(i));
      const double ax = a(i, 0) - amx, az = a(i, 2) - amz, bx = b(i, 0) - bmx, bz = b(i, 2) - bmz;
      c += w * (ax * bx + az * bz);
      s += w * (ax * bz - az * bx);
    }
  }
  return AlignmentFromSums(c, s, amx, amz, bmx, bmz);
}

template <class Scalar>
RigidAlignment AlignOnFloor(const BasicPoseFeatures<Scalar>& a, const BasicPoseFeatures<Scalar>& b) {
  assert(a.centred_xz.size() == b.centred_xz.size());
  const Scalar* pa = a.centred_xz.data();
  const Scalar* pb = b.centred_xz.data();
  const std::size_t n = a.centred_xz.size();
  // Two accumulators each (even/odd vertices) give the compiler independent chains.
  double c0 = 0, c1 = 0, s0 = 0, s1 = 0;
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    const double ax0 = pa[i], az0 = pa[i + 1], bx0 = pb[i], bz0 = pb[i + 1];
    const double ax1 = pa[i + 2], az1 = pa[i + 3], bx1 = pb[i + 2], bz1 = pb[i + 3];
    c0 += ax0 * bx0 + az0 * bz0;
    s0 += ax0 * bz0 - az0 * bx0;
    c1 += ax1 * bx1 + az1 * bz1;
    s1 += ax1 * bz1 - az1 * bx1;
  }
  for (; i < n; i += 2) {
    const double ax = pa[i], az = pa[i + 1], bx = pb[i], bz = pb[i + 1];
    c0 += ax * bx + az * bz;
    s0 += ax * bz - az * bx;
  }
  return AlignmentFromSums(c0 + c1, s0 + s1, a.mean_x, a.mean_z, b.mean_x, b.mean_z);
}

template <class Scalar>
double PoseDistanceAtYaw(const BasicPoseFeatures<Scalar>& a, const BasicPoseFeatures<Scalar>& b, double yaw) {
  assert(a.triangles.size() == b.triangles.size());
  const double cy = std::cos(0.5 * yaw), sy = std::sin(0.5 * yaw);  // q_y = (cy, 0, sy, 0)
  const auto* ta = a.triangles.data();
  const auto* tb = b.triangles.data();
  const std::size_t nf = a.triangles.size();
  double sum_theta = 0, sum_log_s = 0;
  for (std::size_t k = 0; k < nf; ++k) {
    const auto& A = ta[k];
    const auto& B = tb[k];
    const double a11 = A.p11, a12 = A.p12, a22 = A.p22;
    const double b11 = B.p11, b12 = B.p12, b22 = B.p22;
    // In-plane map A = P_b P_a^-1 = [[al, be], [0, ga]] scaled by a11 a22 > 0:
    //   m = (al + ga) a11 a22, kk = (al - ga) a11 a22, n = be a11 a22, det A = b11 b22 / (a11 a22).
    const double m = b11 * a22 + b22 * a11;
    const double kk = b11 * a22 - b22 * a11;
    const double n = b12 * a11 - b11 * a12;
    // Stretch: s1 + s2 = H / (a11 a22), s1 - s2 = K / (a11 a22), so ln(s1 / s2) = 2 atanh(K / H).
    const double h = std::sqrt(m * m + n * n), kh = std::sqrt(kk * kk + n * n);
    const double x = kh / h;  // in [0, 1)
    // Large stretches (s1 / s2 > 3): ln of (s1 / s2) = (H + K)^2 / (H^2 - K^2), H^2 - K^2 = 4 b11 b22 a11 a22.
    const double r = x <= 0.5 ? 2.0 * AtanhHalf(x) : std::log((h + kh) * (h + kh) / (4.0 * (b11 * b22) * (a11 * a22)));
    const double dl = double(B.log_double_area) - double(A.log_double_area);  // ln s1 + ln s2
    sum_log_s += std::sqrt(0.75 * dl * dl + 0.5 * r * r);                     // ln s3 = dl / 2
    // Rotation: 2D polar rotation of A is phi with (cos, sin) ~ (al + ga, -be); its half-angle
    // quaternion about q3 is ~ (H + m, 0, 0, -n) (unnormalised: only the angle is used).
    const double c3 = h + m, s3 = -n;
    const double bw = B.qw, bx = B.qx, by = B.qy, bz = B.qz;
    // t = q_y * q_b
    const double tw = cy * bw - sy * by, tx = cy * bx + sy * bz, ty = cy * by + sy * bw, tz = cy * bz - sy * bx;
    // p = conj(q_a) * t: the rotation between the two triangle frames (exactly 1 for identical frames)
    const double aw = A.qw, ax = A.qx, ay = A.qy, az = A.qz;
    const double pw = aw * tw + ax * tx + ay * ty + az * tz;
    const double px = aw * tx - tw * ax - (ay * tz - az * ty);
    const double py = aw * ty - tw * ay - (az * tx - ax * tz);
    const double pz = aw * tz - tw * az - (ax * ty - ay * tx);
    // rot = p * q_phi, conjugate (by q_a) to q_y q_b q_phi conj(q_a): the same angle
    const double rw = pw * c3 - pz * s3, rx = px * c3 + py * s3, ry = py * c3 - px * s3, rz = pz * c3 + pw * s3;
    sum_theta += cephes::AtanPositive(std::sqrt(rx * rx + ry * ry + rz * rz), std::abs(rw));
  }
  return 2.0 * sum_theta + kInvSqrt2 * sum_log_s;
}

template <class Scalar>
double PoseDistance(const BasicPoseFeatures<Scalar>& a, const BasicPoseFeatures<Scalar>& b) {
  return PoseDistanceAtYaw(a, b, AlignOnFloor(a, b).yaw);
}

template void ComputePoseFeaturesInto<double>(const Topology&, const FrameView&, std::span<const double>,
                                              BasicPoseFeatures<double>&);
template void ComputePoseFeaturesInto<float>(const Topology&, const FrameView&, std::span<const double>,
                                             BasicPoseFeatures<float>&);
template RigidAlignment AlignOnFloor<double>(const BasicPoseFeatures<double>&, const BasicPoseFeatures<double>&);
template RigidAlignment AlignOnFloor<float>(const BasicPoseFeatures<float>&, const BasicPoseFeatures<float>&);
template double PoseDistanceAtYaw<double>(const BasicPoseFeatures<double>&, const BasicPoseFeatures<double>&, double);
template double PoseDistanceAtYaw<float>(const BasicPoseFeatures<float>&, const BasicPoseFeatures<float>&, double);
template double PoseDistance<double>(const BasicPoseFeatures<double>&, const BasicPoseFeatures<double>&);
template double PoseDistance<float>(const BasicPoseFeatures<float>&, const BasicPoseFeatures<float>&);

// ---- The batched kernel ----

namespace {

bool CpuHas(PoseKernel kernel) {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  static const bool avx2 = __builtin_cpu_supports("avx2") && pose_kernel::Avx2Compiled();
  static const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                             __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
                             pose_kernel::Avx512Compiled();
  if (kernel == PoseKernel::kAvx2) return avx2;
  if (kernel == PoseKernel::kAvx512) return avx512;
#endif
  return kernel != PoseKernel::kAvx2 && kernel != PoseKernel::kAvx512;
}

PoseKernel KernelFromEnvironment() {
  static const PoseKernel k = [] {
    const char* v = std::getenv("ESSGRAPH_POSE_KERNEL");
    if (v == nullptr) return PoseKernel::kAuto;
    for (PoseKernel c : {PoseKernel::kScalar, PoseKernel::kPortable, PoseKernel::kAvx2, PoseKernel::kAvx512})
      if (std::strcmp(v, PoseKernelName(c)) == 0) return c;
    return PoseKernel::kAuto;
  }();
  return k;
}

}  // namespace

PoseKernel ResolvePoseKernel(PoseKernel requested) {
  if (requested == PoseKernel::kAuto) requested = KernelFromEnvironment();
  if (requested == PoseKernel::kAuto) requested = PoseKernel::kAvx512;
  if (requested == PoseKernel::kAvx512 && !CpuHas(PoseKernel::kAvx512)) requested = PoseKernel::kAvx2;
  if (requested == PoseKernel::kAvx2 && !CpuHas(PoseKernel::kAvx2)) requested = PoseKernel::kPortable;
  return requested;
}

const char* PoseKernelName(PoseKernel kernel) {
  switch (kernel) {
    case PoseKernel::kScalar:
      return "scalar";
    case PoseKernel::kPortable:
      return "portable";
    case PoseKernel::kAvx2:
      return "avx2";
    case PoseKernel::kAvx512:
      return "avx512";
    case PoseKernel::kAuto:
      break;
  }
  return "auto";
}

bool PoseKernelAvailable(PoseKernel kernel) { return CpuHas(kernel); }

std::vector<double> KernelTriangleScales(const Topology& topology, const FrameView& reference) {
  std::vector<double> scales(topology.triangles.size());
  for (std::size_t k = 0; k < scales.size(); ++k) {
    const Triangle& tri = topology.triangles[k];
    const TriangleFrame tf = MakeTriangleFrame(Row(reference, tri[0]), Row(reference, tri[1]), Row(reference, tri[2]));
    scales[k] = 1.0 / std::sqrt(tf.p11 * tf.p22);
  }
  return scales;
}

void ComputeKernelPoseFeaturesInto(const Topology& topology, const FrameView& frame, std::span<const double> weights,
                                   std::span<const double> scales, KernelPoseFeatures& out) {
  assert(scales.size() == topology.triangles.size());
  thread_local PoseFeatures f;
  ComputePoseFeaturesInto(topology, frame, weights, f);
  const std::uint32_t nf = f.num_triangles(), nv = f.num_vertices();
  out.num_triangles = nf;
  out.num_vertices = nv;
  const std::size_t pt = KernelPoseFeatures::Pad(nf), pv = KernelPoseFeatures::Pad(nv);
  out.padded_triangles = std::uint32_t(pt);
  out.padded_vertices = std::uint32_t(pv);
  out.data.assign(8 * pt + 2 * pv, 0.0f);
  float* d = out.data.data();
  for (std::size_t k = 0; k < pt; ++k) {
    if (k >= nf) {  // padding: an identity triangle (finite arithmetic; never summed)
      d[k] = d[4 * pt + k] = d[6 * pt + k] = 1.0f;
      continue;
    }
    const PoseFeatures::Triangle& t = f.triangles[k];
    d[k] = float(t.qw);
    d[pt + k] = float(t.qx);
    d[2 * pt + k] = float(t.qy);
    d[3 * pt + k] = float(t.qz);
    const float p11 = float(t.p11 * scales[k]), p12 = float(t.p12 * scales[k]), p22 = float(t.p22 * scales[k]);
    d[4 * pt + k] = p11;
    d[5 * pt + k] = p12;
    d[6 * pt + k] = p22;
    // From the stored values, so that identical features give exactly 0.
    d[7 * pt + k] = float(std::log(double(p11) * double(p22)));
  }
  for (std::size_t i = 0; i < nv; ++i) {
    d[8 * pt + i] = float(f.centred_xz[2 * i]);
    d[8 * pt + pv + i] = float(f.centred_xz[2 * i + 1]);
  }
  out.mean_x = f.mean_x;
  out.mean_z = f.mean_z;
}

void KernelPoseDistances(PoseKernel kernel, std::span<const KernelPoseFeatures* const> rows,
                         std::span<const KernelPoseFeatures* const> cols, std::span<double> out, bool upper,
                         std::size_t row0, std::size_t col0) {
  assert(out.size() >= rows.size() * cols.size());
  if (rows.empty() || cols.empty()) return;
  // kScalar is not a kernel of this function: kAuto for it, and the portable path where the environment asks for it.
  kernel = ResolvePoseKernel(kernel == PoseKernel::kScalar ? PoseKernel::kAuto : kernel);
  if (kernel == PoseKernel::kScalar) kernel = PoseKernel::kPortable;
  constexpr std::size_t kTile = 16;
  const KernelPoseFeatures& first = *rows[0];
  pose_kernel::Frame rf[kTile], cf[kTile];
  double tile_out[kTile * kTile];
  for (std::size_t r0 = 0; r0 < rows.size(); r0 += kTile) {
    const std::size_t nr = std::min(kTile, rows.size() - r0);
    for (std::size_t c0 = 0; c0 < cols.size(); c0 += kTile) {
      const std::size_t nc = std::min(kTile, cols.size() - c0);
      if (upper && row0 + r0 >= col0 + c0 + nc - 1) continue;  // no pair of this tile is wanted
      for (std::size_t r = 0; r < nr; ++r) {
        assert(rows[r0 + r]->padded_triangles == first.padded_triangles);
        rf[r] = {rows[r0 + r]->data.data(), rows[r0 + r]->mean_x, rows[r0 + r]->mean_z};
      }
      for (std::size_t c = 0; c < nc; ++c) {
        assert(cols[c0 + c]->padded_vertices == first.padded_vertices);
        cf[c] = {cols[c0 + c]->data.data(), cols[c0 + c]->mean_x, cols[c0 + c]->mean_z};
      }
      pose_kernel::Tile t;
      t.rows = rf;
      t.num_rows = nr;
      t.cols = cf;
      t.num_cols = nc;
      t.num_triangles = first.num_triangles;
      t.padded_triangles = first.padded_triangles;
      t.padded_vertices = first.padded_vertices;
      t.upper = upper;
      t.row0 = row0 + r0;
      t.col0 = col0 + c0;
      t.out = tile_out;
      if (kernel == PoseKernel::kAvx512)
        pose_kernel::RunAvx512(t);
      else if (kernel == PoseKernel::kAvx2)
        pose_kernel::RunAvx2(t);
      else
        pose_kernel::RunPortable(t);
      for (std::size_t r = 0; r < nr; ++r)
        for (std::size_t c = 0; c < nc; ++c)
          if (!upper || row0 + r0 + r < col0 + c0 + c) out[(r0 + r) * cols.size() + c0 + c] = tile_out[r * nc + c];
    }
  }
}

double KernelPoseDistance(PoseKernel kernel, const KernelPoseFeatures& a, const KernelPoseFeatures& b) {
  const KernelPoseFeatures* ra[1] = {&a};
  const KernelPoseFeatures* cb[1] = {&b};
  double d = 0;
  KernelPoseDistances(kernel, ra, cb, std::span<double>(&d, 1));
  return d;
}

// ---- Reference implementation ----

namespace {

Eigen::Matrix3d FrameMatrixReference(const Eigen::Vector3d& v1, const Eigen::Vector3d& v2, const Eigen::Vector3d& v3) {
  const Eigen::Vector3d e1 = v1 - v3, e2 = v2 - v3, c = e1.cross(e2);
  Eigen::Matrix3d f;
  if (e1.norm() >= kDegenerateEdge && c.norm() >= kDegenerateDoubleArea) {
    f.col(0) = e1;
    f.col(1) = e2;
    f.col(2) = c / std::sqrt(c.norm());  // unit normal * sqrt(2 area)
    return f;
  }
  const TriangleFrame t = MakeTriangleFrame(v1, v2, v3);  // the documented regularisation
  Eigen::Matrix3d p;
  p << t.p11, t.p12, 0, 0, t.p22, 0, 0, 0, std::sqrt(t.p11 * t.p22);
  return t.q * p;
}

double YawByKabsch(const FrameView& a, const FrameView& b, std::span<const double> weights) {
  double amx, amz, bmx, bmz, wa, wb;
  WeightedMeanXZ(a, weights, amx, amz, wa);
  WeightedMeanXZ(b, weights, bmx, bmz, wb);
  if (!(wa > 0)) return 0.0;
  Eigen::Matrix2d h = Eigen::Matrix2d::Zero();  // sum w b~ a~^T in (x, z)
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    const Eigen::Vector2d pa(a(i, 0) - amx, a(i, 2) - amz), pb(b(i, 0) - bmx, b(i, 2) - bmz);
    h += Weight(weights, std::size_t(i)) * pb * pa.transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix2d d = Eigen::Matrix2d::Identity();
  d(1, 1) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix2d r2 = svd.matrixV() * d * svd.matrixU().transpose();  // r2 * b~ ~ a~
  // R_y acts on (x, z) as [[cos, sin], [-sin, cos]].
  return std::atan2(r2(0, 1), r2(0, 0));
}

}  // namespace

double PoseDistanceReference(const Topology& topology, const FrameView& a, const FrameView& b,
                             std::span<const double> weights) {
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(YawByKabsch(a, b, weights), Eigen::Vector3d::UnitY()).toRotationMatrix();
  double sum = 0;
  for (const Triangle& tri : topology.triangles) {
    const Eigen::Matrix3d fa = FrameMatrixReference(Row(a, tri[0]), Row(a, tri[1]), Row(a, tri[2]));
    const Eigen::Matrix3d fb = FrameMatrixReference(Row(b, tri[0]), Row(b, tri[1]), Row(b, tri[2]));
    const Eigen::Matrix3d t = ry * fb * fa.inverse();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(t, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d u = svd.matrixU();
    const Eigen::Matrix3d v = svd.matrixV();
    if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);  // det T <= 0: the rotation with det +1
    const Eigen::Matrix3d rot = u * v.transpose();
    const Eigen::Matrix3d s = v * svd.singularValues().asDiagonal() * v.transpose();  // |sigma|
    const double log_r = kSqrt2 * Eigen::AngleAxisd(rot).angle();                     // ||log R||_F
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s);
    const double log_s = es.eigenvalues().cwiseAbs().array().log().matrix().norm();  // ||log S||_F
    sum += kInvSqrt2 * (log_r + log_s);
  }
  return sum;
}

}  // namespace essgraph
