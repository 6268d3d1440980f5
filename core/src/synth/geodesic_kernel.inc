// The batched per-triangle closed form of interpolation.h (see geodesic_kernel.h), included by
// geodesic_kernel_portable.cpp and geodesic_kernel_avx2.cpp, each defining ESSGRAPH_KERNEL_VARIANT
// (Portable / Avx2): the names of the entry points. Everything else has internal linkage (anonymous
// namespace, templates included) and uses builtins only, so the two compilations share no symbol.
//
// Triangles go in blocks of kBlock: stage 1 gathers the edge vectors (scalar, indexed loads), stage 2
// does all the arithmetic lane by lane over structure-of-arrays (one straight-line loop without calls or
// branches, which GCC vectorises: 2 lanes with SSE2, 4 with AVX2), stage 3 scatters the edges and hands
// the flagged triangles to the fallback. The elementary functions are those of cephes_math.h.
#ifndef ESSGRAPH_KERNEL_VARIANT
#error "define ESSGRAPH_KERNEL_VARIANT before including geodesic_kernel.inc"
#endif

#define ESSGRAPH_KERNEL_CAT2(a, b) a##b
#define ESSGRAPH_KERNEL_CAT(a, b) ESSGRAPH_KERNEL_CAT2(a, b)
#define ESSGRAPH_KERNEL_NAME(name) ESSGRAPH_KERNEL_CAT(name, ESSGRAPH_KERNEL_VARIANT)

#include "util/cephes_math.h"

namespace essgraph::geodesic_kernel {
namespace {

using namespace cephes;

constexpr std::size_t kBlock = 64;
constexpr double kMinNormal = 2.2250738585072014e-308, kMaxFinite = 1.7976931348623157e308;

/// One block in structure-of-arrays form: the inputs (a's and b's edges), the outputs and the flags.
struct Block {
  double a1x[kBlock], a1y[kBlock], a1z[kBlock], a2x[kBlock], a2y[kBlock], a2z[kBlock];
  double b1x[kBlock], b1y[kBlock], b1z[kBlock], b2x[kBlock], b2y[kBlock], b2z[kBlock];
  double o[6][kBlock];
  double bad[kBlock];  ///< 1: left to the fallback
};

/// Orthonormal frame [q1, q2, q3] and in-plane coordinates (p11, p12, p22) of a triangle's edges, as
/// MakeFrame of interpolation.cpp; ok is false for a triangle it regularises (an edge below min_edge or
/// twice the area below min_double_area): there q3 is a matter of round-off (for a zero area, of the
/// order and contraction of the products), so those triangles go to the scalar form, whose result is
/// the documented one.
struct Frame {
  double q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, p11, p12, p22;
  bool ok;
};

inline Frame MakeFrame(double e1x, double e1y, double e1z, double e2x, double e2y, double e2z, double min_edge,
                       double min_double_area) {
  Frame f;
  const double len1 = Sqrt(e1x * e1x + e1y * e1y + e1z * e1z);
  const double inv1 = 1.0 / Max(len1, kMinNormal);
  f.q1x = e1x * inv1;
  f.q1y = e1y * inv1;
  f.q1z = e1z * inv1;
  f.p11 = Max(len1, min_edge);
  const double cx = f.q1y * e2z - f.q1z * e2y, cy = f.q1z * e2x - f.q1x * e2z, cz = f.q1x * e2y - f.q1y * e2x;
  const double h = Sqrt(cx * cx + cy * cy + cz * cz);
  const double invh = 1.0 / Max(h, kMinNormal);
  f.q3x = cx * invh;
  f.q3y = cy * invh;
  f.q3z = cz * invh;
  f.p12 = e2x * f.q1x + e2y * f.q1y + e2z * f.q1z;
  f.p22 = Max(h, min_double_area / f.p11);
  f.q2x = f.q3y * f.q1z - f.q3z * f.q1y;
  f.q2y = f.q3z * f.q1x - f.q3x * f.q1z;
  f.q2z = f.q3x * f.q1y - f.q3y * f.q1x;
  f.ok = (len1 >= min_edge) & (h >= min_double_area / f.p11);
  return f;
}

inline bool InRange(double x, double lo, double hi) { return (x >= lo) & (x <= hi); }

/// Stage 2 on lanes [0, n): GeodesicEdges of interpolation.cpp with R^lambda applied as a quaternion.
template <bool kLambdaOne>
void Compute(Block& blk, std::size_t n, const double* ry, double lambda, double min_edge, double min_double_area) {
  const double r00 = ry[0], r01 = ry[1], r02 = ry[2], r10 = ry[3], r11 = ry[4], r12 = ry[5], r20 = ry[6], r21 = ry[7],
               r22 = ry[8];
  for (std::size_t i = 0; i < n; ++i) {
    const Frame fa =
        MakeFrame(blk.a1x[i], blk.a1y[i], blk.a1z[i], blk.a2x[i], blk.a2y[i], blk.a2z[i], min_edge, min_double_area);
    const double bx1 = blk.b1x[i], by1 = blk.b1y[i], bz1 = blk.b1z[i];
    const double bx2 = blk.b2x[i], by2 = blk.b2y[i], bz2 = blk.b2z[i];
    const Frame fb =
        MakeFrame(r00 * bx1 + r01 * by1 + r02 * bz1, r10 * bx1 + r11 * by1 + r12 * bz1,
                  r20 * bx1 + r21 * by1 + r22 * bz1, r00 * bx2 + r01 * by2 + r02 * bz2,
                  r10 * bx2 + r11 * by2 + r12 * bz2, r20 * bx2 + r21 * by2 + r22 * bz2, min_edge, min_double_area);
    // A = P_b P_a^-1 = [[al, be], [0, ga]]; its 2x2 polar R_phi S_2 (c, s the cosine and sine of phi).
    const double inv11 = 1.0 / fa.p11, inv22 = 1.0 / fa.p22;
    const double al = fb.p11 * inv11, ga = fb.p22 * inv22;
    const double be = (fb.p12 - al * fa.p12) * inv22;         // (pb12 pa11 - pb11 pa12) / (pa11 pa22)
    const double hs = Sqrt((al + ga) * (al + ga) + be * be);  // sigma1 + sigma2
    const double ks = Sqrt((al - ga) * (al - ga) + be * be);  // sigma1 - sigma2
    const double invhs = 1.0 / hs;
    const double c = (al + ga) * invhs, s = -be * invhs;
    // Y = S_2^lambda P_a (see GeodesicEdges); at lambda 1 simply S_2 P_a.
    double y00, y01, y10, y11;
    bool ok = fa.ok & fb.ok;
    if constexpr (kLambdaOne) {
      // S_2 = R_phi^T A exactly (no power).
      const double s00 = c * al, s11 = c * ga - s * be, s01 = 0.5 * ((c * be + s * ga) - s * al);
      y00 = s00 * fa.p11;
      y01 = s00 * fa.p12 + s01 * fa.p22;
      y10 = s01 * fa.p11;
      y11 = s01 * fa.p12 + s11 * fa.p22;
    } else {
      const double s00 = c * al, s11 = c * ga - s * be, s01 = 0.5 * ((c * be + s * ga) - s * al);
      const double m = 0.5 * hs, d = 0.5 * ks;
      const double det = al * ga;
      const double sig1 = 0.5 * (hs + ks);
      ok = ok & InRange(det, kMinNormal, kMaxFinite) & InRange(sig1, kMinNormal, kMaxFinite);
      const double ls1 = Log(sig1), ls2 = Log(det) - ls1;
      const double x2 = lambda * ls2, xm = lambda * (ls1 - ls2);
      ok = ok & (Abs(x2) <= 700.0) & (Abs(xm) <= 700.0);
      const double e2 = Exp(x2);
      const double em = Expm1(xm);
      const double ch = e2 * (1.0 + 0.5 * em);
      const bool split = d > 1e-8 * m;
      const double sd = split ? e2 * 0.5 * em / (split ? d : 1.0) : e2 * lambda / m;
      const double t00 = ch + sd * (s00 - m), t11 = ch + sd * (s11 - m), t01 = sd * s01;
      y00 = t00 * fa.p11;
      y01 = t00 * fa.p12 + t01 * fa.p22;
      y10 = t01 * fa.p11;
      y11 = t01 * fa.p12 + t11 * fa.p22;
    }
    // M_b = Q_b blockdiag(R_phi, 1): R = M_b Q_a^T.
    const double m0x = c * fb.q1x + s * fb.q2x, m0y = c * fb.q1y + s * fb.q2y, m0z = c * fb.q1z + s * fb.q2z;
    const double m1x = c * fb.q2x - s * fb.q1x, m1y = c * fb.q2y - s * fb.q1y, m1z = c * fb.q2z - s * fb.q1z;
    double o0x, o0y, o0z, o1x, o1y, o1z;
    if constexpr (kLambdaOne) {
      // R Q_a[:, 0:2] = M_b[:, 0:2]: the edges are M_b[:, 0:2] Y.
      o0x = y00 * m0x + y10 * m1x;
      o0y = y00 * m0y + y10 * m1y;
      o0z = y00 * m0z + y10 * m1z;
      o1x = y01 * m0x + y11 * m1x;
      o1y = y01 * m0y + y11 * m1y;
      o1z = y01 * m0z + y11 * m1z;
    } else {
      const double m2x = fb.q3x, m2y = fb.q3y, m2z = fb.q3z;
      // R = M_b Q_a^T, entry (row, col).
      const double q00 = m0x * fa.q1x + m1x * fa.q2x + m2x * fa.q3x;
      const double q01 = m0x * fa.q1y + m1x * fa.q2y + m2x * fa.q3y;
      const double q02 = m0x * fa.q1z + m1x * fa.q2z + m2x * fa.q3z;
      const double q10 = m0y * fa.q1x + m1y * fa.q2x + m2y * fa.q3x;
      const double q11 = m0y * fa.q1y + m1y * fa.q2y + m2y * fa.q3y;
      const double q12 = m0y * fa.q1z + m1y * fa.q2z + m2y * fa.q3z;
      const double q20 = m0z * fa.q1x + m1z * fa.q2x + m2z * fa.q3x;
      const double q21 = m0z * fa.q1y + m1z * fa.q2y + m2z * fa.q3y;
      const double q22 = m0z * fa.q1z + m1z * fa.q2z + m2z * fa.q3z;
      // Quaternion of R from the largest of 4 w^2, 4 x^2, 4 y^2, 4 z^2 (= 1 + tr, 1 + q00 - q11 - q22, ...):
      // each row below is 4 q_big (w, x, y, z) for one choice of q_big.
      const double tw = 1.0 + q00 + q11 + q22, tx = 1.0 + q00 - q11 - q22;
      const double ty = 1.0 - q00 + q11 - q22, tz = 1.0 - q00 - q11 + q22;
      const double wx = q21 - q12, wy = q02 - q20, wz = q10 - q01;  // 4 w x, 4 w y, 4 w z
      const double xy = q10 + q01, xz = q02 + q20, yz = q21 + q12;  // 4 x y, 4 x z, 4 y z
      const bool pick_w = (tw >= tx) & (tw >= ty) & (tw >= tz);
      const bool pick_x = !pick_w & (tx >= ty) & (tx >= tz);
      const bool pick_y = !pick_w & !pick_x & (ty >= tz);
      const double t = pick_w ? tw : pick_x ? tx : pick_y ? ty : tz;
      double nw = pick_w ? tw : pick_x ? wx : pick_y ? wy : wz;
      double nx = pick_w ? wx : pick_x ? tx : pick_y ? xy : xz;
      double ny = pick_w ? wy : pick_x ? xy : pick_y ? ty : yz;
      double nz = pick_w ? wz : pick_x ? xz : pick_y ? yz : tz;
      // q = n / (2 sqrt t), with w >= 0 (the shortest geodesic).
      const double sc0 = 0.5 / Sqrt(t);
      const double sc = nw < 0 ? -sc0 : sc0;
      const double w = nw * sc, vx = nx * sc, vy = ny * sc, vz = nz * sc;
      // R^lambda = (cos(lambda half), sin(lambda half) v / |v|), half = atan2(|v|, w) in [0, pi/2].
      const double vn = Sqrt(vx * vx + vy * vy + vz * vz);
      const double half = AtanPositive(vn, w);
      const double ang = lambda * half;
      ok = ok & (Abs(ang) <= 1e6);
      double sn, cs;
      SinCos(ang, sn, cs);
      const double scale = vn > 0 ? sn / (vn > 0 ? vn : 1.0) : lambda;
      const double lx = scale * vx, ly = scale * vy, lz = scale * vz;
      // u = Q_a[:, 0:2] Y, then rotated by the quaternion (cs, l): u + 2 cs (l x u) + 2 l x (l x u).
      const double u0x = y00 * fa.q1x + y10 * fa.q2x, u0y = y00 * fa.q1y + y10 * fa.q2y,
                   u0z = y00 * fa.q1z + y10 * fa.q2z;
      const double u1x = y01 * fa.q1x + y11 * fa.q2x, u1y = y01 * fa.q1y + y11 * fa.q2y,
                   u1z = y01 * fa.q1z + y11 * fa.q2z;
      const double t0x = 2.0 * (ly * u0z - lz * u0y), t0y = 2.0 * (lz * u0x - lx * u0z),
                   t0z = 2.0 * (lx * u0y - ly * u0x);
      const double t1x = 2.0 * (ly * u1z - lz * u1y), t1y = 2.0 * (lz * u1x - lx * u1z),
                   t1z = 2.0 * (lx * u1y - ly * u1x);
      o0x = u0x + cs * t0x + (ly * t0z - lz * t0y);
      o0y = u0y + cs * t0y + (lz * t0x - lx * t0z);
      o0z = u0z + cs * t0z + (lx * t0y - ly * t0x);
      o1x = u1x + cs * t1x + (ly * t1z - lz * t1y);
      o1y = u1y + cs * t1y + (lz * t1x - lx * t1z);
      o1z = u1z + cs * t1z + (lx * t1y - ly * t1x);
    }
    blk.o[0][i] = o0x;
    blk.o[1][i] = o0y;
    blk.o[2][i] = o0z;
    blk.o[3][i] = o1x;
    blk.o[4][i] = o1y;
    blk.o[5][i] = o1z;
    const double sum = o0x + o0y + o0z + o1x + o1y + o1z;
    ok = ok & (sum - sum == 0.0);  // finite
    blk.bad[i] = ok ? 0.0 : 1.0;
  }
}

template <bool kLambdaOne>
std::size_t Run(const Args& args) {
  Block blk;
  std::size_t flagged = 0;
  const float* a = args.a;
  const float* b = args.b;
  for (std::size_t begin = 0; begin < args.num_triangles; begin += kBlock) {
    const std::size_t n = args.num_triangles - begin < kBlock ? args.num_triangles - begin : kBlock;
    const std::uint32_t* tri = args.triangles + 3 * begin;
    for (std::size_t i = 0; i < n; ++i) {  // stage 1: edges v1 - v3, v2 - v3 in double
      const float* a1 = a + 3 * std::size_t(tri[3 * i]);
      const float* a2 = a + 3 * std::size_t(tri[3 * i + 1]);
      const float* a3 = a + 3 * std::size_t(tri[3 * i + 2]);
      const float* b1 = b + 3 * std::size_t(tri[3 * i]);
      const float* b2 = b + 3 * std::size_t(tri[3 * i + 1]);
      const float* b3 = b + 3 * std::size_t(tri[3 * i + 2]);
      blk.a1x[i] = double(a1[0]) - double(a3[0]);
      blk.a1y[i] = double(a1[1]) - double(a3[1]);
      blk.a1z[i] = double(a1[2]) - double(a3[2]);
      blk.a2x[i] = double(a2[0]) - double(a3[0]);
      blk.a2y[i] = double(a2[1]) - double(a3[1]);
      blk.a2z[i] = double(a2[2]) - double(a3[2]);
      blk.b1x[i] = double(b1[0]) - double(b3[0]);
      blk.b1y[i] = double(b1[1]) - double(b3[1]);
      blk.b1z[i] = double(b1[2]) - double(b3[2]);
      blk.b2x[i] = double(b2[0]) - double(b3[0]);
      blk.b2y[i] = double(b2[1]) - double(b3[1]);
      blk.b2z[i] = double(b2[2]) - double(b3[2]);
    }
    Compute<kLambdaOne>(blk, n, args.ry, args.lambda, args.degenerate_edge, args.degenerate_double_area);
    double* out = args.out + 6 * begin;
    for (std::size_t i = 0; i < n; ++i) {  // stage 3
      for (int j = 0; j < 6; ++j) out[6 * i + j] = blk.o[j][i];
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (blk.bad[i] != 0.0) {
        ++flagged;
        args.fallback(args.fallback_context, begin + i);
      }
    }
  }
  return flagged;
}

}  // namespace

std::size_t ESSGRAPH_KERNEL_NAME(Run)(const Args& args) {
  return args.lambda == 1.0 ? Run<true>(args) : Run<false>(args);
}

void ESSGRAPH_KERNEL_NAME(Math)(MathFunction f, const double* x, const double* x2, double* y, std::size_t n) {
  switch (f) {
    case MathFunction::kLog:
      for (std::size_t i = 0; i < n; ++i) y[i] = Log(x[i]);
      break;
    case MathFunction::kExp:
      for (std::size_t i = 0; i < n; ++i) y[i] = Exp(x[i]);
      break;
    case MathFunction::kExpm1:
      for (std::size_t i = 0; i < n; ++i) y[i] = Expm1(x[i]);
      break;
    case MathFunction::kSin:
      for (std::size_t i = 0; i < n; ++i) {
        double s, c;
        SinCos(x[i], s, c);
        y[i] = s;
      }
      break;
    case MathFunction::kCos:
      for (std::size_t i = 0; i < n; ++i) {
        double s, c;
        SinCos(x[i], s, c);
        y[i] = c;
      }
      break;
    case MathFunction::kAtan2:
      for (std::size_t i = 0; i < n; ++i) y[i] = AtanPositive(x[i], x2[i]);
      break;
  }
}

}  // namespace essgraph::geodesic_kernel

#undef ESSGRAPH_KERNEL_NAME
#undef ESSGRAPH_KERNEL_CAT
#undef ESSGRAPH_KERNEL_CAT2
