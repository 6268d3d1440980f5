// The batched pose distance (see pose_kernel.h), included by pose_kernel_portable.cpp, pose_kernel_avx2.cpp
// and pose_kernel_avx512.cpp, each defining ESSGRAPH_POSE_KERNEL_VARIANT (Portable / Avx2 / Avx512): the
// names of the entry points. Everything else has internal linkage and uses builtins only, so the three
// compilations share no symbol.
//
// The formulas are those of PoseDistanceAtYaw (pose_distance.cpp, METHOD.md section 2), in float:
// per triangle the in-plane map's stretch (2 atanh(K / H), or the log form beyond s1 / s2 = 3) and the
// rotation angle of conj(q_a) q_y q_b q_phi, per pair the yaw of the floor alignment from the weighted
// centred coordinates. Work is tiled: for a tile of up to 16 x 16 frame pairs, the triangles go in chunks
// of kChunk, and each chunk of every frame of the tile is read once from memory and reused by every pair
// while it is in cache. Within a chunk, 16 triangles per step, lane by lane over the structure-of-arrays
// features (a straight-line loop without calls or branches, which GCC vectorises: 4 lanes with SSE2, 8
// with AVX2, 16 with AVX-512), summed per lane in float over a chunk and then in double, in a fixed order.
#ifndef ESSGRAPH_POSE_KERNEL_VARIANT
#error "define ESSGRAPH_POSE_KERNEL_VARIANT before including pose_kernel.inc"
#endif

#define ESSGRAPH_POSE_KERNEL_CAT2(a, b) a##b
#define ESSGRAPH_POSE_KERNEL_CAT(a, b) ESSGRAPH_POSE_KERNEL_CAT2(a, b)
#define ESSGRAPH_POSE_KERNEL_NAME(name) ESSGRAPH_POSE_KERNEL_CAT(name, ESSGRAPH_POSE_KERNEL_VARIANT)

#include "util/cephes_math.h"

namespace essgraph::pose_kernel {
namespace {

constexpr std::size_t kChunk = 512;         ///< triangles per chunk: 32 frames x 8 arrays x 2 KB = 512 KB, in L2
constexpr std::size_t kVertexChunk = 1024;  ///< vertices summed in float before the double sum
constexpr std::size_t kMaxTile = 16;        ///< rows and columns of a tile
constexpr double kInvSqrt2 = 0.7071067811865476;

/// The 8 triangle arrays of one frame.
struct Arrays {
  const float* __restrict qw;
  const float* __restrict qx;
  const float* __restrict qy;
  const float* __restrict qz;
  const float* __restrict p11;
  const float* __restrict p12;
  const float* __restrict p22;
  const float* __restrict lda;
};

inline Arrays ArraysOf(const float* data, std::size_t padded) {
  return {data,
          data + padded,
          data + 2 * padded,
          data + 3 * padded,
          data + 4 * padded,
          data + 5 * padded,
          data + 6 * padded,
          data + 7 * padded};
}

inline float Sqrtf(float x) { return __builtin_sqrtf(x); }
inline float Absf(float x) { return __builtin_fabsf(x); }

/// a * b + c: fused (one rounding) in the variants that define ESSGRAPH_POSE_KERNEL_FMA, else two roundings.
inline float Fma(float a, float b, float c) {
#ifdef ESSGRAPH_POSE_KERNEL_FMA
  return __builtin_fmaf(a, b, c);
#else
  return a * b + c;
#endif
}

/// (atanh(x) / x - 1) / x^2 as a polynomial in z = x^2, for 0 <= x <= 0.5 (Cephes atanhf): atanh(x) =
/// x (1 + z P(z)), within ~1 ulp.
inline float AtanhPoly(float z) {
  return Fma(Fma(Fma(Fma(1.81740078349E-1f, z, 8.24370301058E-2f), z, 1.46691431730E-1f), z, 1.99782164500E-1f), z,
             3.33337300303E-1f);
}

/// atan2(y, x) for y, x >= 0 in [0, pi/2] (Cephes atanf after reduction to |t| <= tan(pi/8)), with
/// selects rather than branches; 0 when both are 0.
inline float AtanPositive(float y, float x) {
  const bool swap = y > x;
  const float num = swap ? x : y, den0 = swap ? y : x;
  const float den = den0 > 1e-30f ? den0 : 1e-30f;
  // mid: t = (num - den) / (num + den), written with a 0-or-1 factor (exact) rather than selects, which the
  // compiler would turn into two divisions and a select.
  const float mid_factor = num > 0.414213562373095f * den ? 1.0f : 0.0f;
  const bool mid = mid_factor != 0.0f;
  const float t = (num - mid_factor * den) / Fma(mid_factor, num, den);
  const float z = t * t;
  const float p = Fma(Fma(Fma(8.05374449538e-2f, z, -1.38776856032e-1f), z, 1.99777106478e-1f), z, -3.33329491539e-1f);
  const float r = Fma(p * z, t, t) + (mid ? 0.785398163397448f : 0.0f);
  return swap ? 1.57079632679490f - r : r;
}

/// ln x for normal positive finite x (Cephes logf: x = m 2^e, m in [sqrt(1/2), sqrt(2)), a polynomial in
/// m - 1), within ~1 ulp; bit operations and arithmetic only, so that a loop calling it vectorises.
inline float LogPositive(float x) {
  const unsigned bits = __builtin_bit_cast(unsigned, x);
  const float m0 = __builtin_bit_cast(float, (bits & 0x007fffffu) | 0x3f000000u);  // [0.5, 1)
  const float e0 = float(int(bits >> 23) - 126);
  const bool low = m0 < 0.707106781186547524f;
  const float e = low ? e0 - 1.0f : e0;
  const float f = low ? (m0 + m0) - 1.0f : m0 - 1.0f;
  const float z = f * f;
  float y = Fma(Fma(Fma(Fma(Fma(Fma(Fma(Fma(7.0376836292E-2f, f, -1.1514610310E-1f), f, 1.1676998740E-1f), f,
                                    -1.2420140846E-1f),
                                f, 1.4249322787E-1f),
                            f, -1.6668057665E-1f),
                        f, 2.0000714765E-1f),
                    f, -2.4999993993E-1f),
                f, 3.3333331174E-1f) *
            f * z;
  y = Fma(e, -2.12194440e-4f, y);
  y = Fma(z, -0.5f, y);
  return Fma(e, 0.693359375f, f + y);
}

/// The in-plane map A = P_b P_a^-1 of triangle i, scaled by a11 a22 > 0: m = (al + ga) a11 a22, kk = (al -
/// ga) a11 a22, n = be a11 a22. The differences that cancel to 0 for identical frames are never fused
/// (one product exact and the other rounded would leave the rounding error): identical features give 0.
struct InPlane {
  float a11, a22, b11, b22, m, kk, n;
};
inline InPlane InPlaneMap(const Arrays& A, const Arrays& B, std::size_t i) {
  InPlane p;
  p.a11 = A.p11[i];
  p.a22 = A.p22[i];
  p.b11 = B.p11[i];
  p.b22 = B.p22[i];
  p.m = Fma(p.b11, p.a22, p.b22 * p.a11);
  p.kk = p.b11 * p.a22 - p.b22 * p.a11;
  p.n = B.p12[i] * p.a11 - p.b11 * A.p12[i];
  return p;
}

/// Sums of the rotation half-angles and of the stretch norms over triangles [k0, k1) of one pair (k0 a
/// multiple of kLanes, k1 = k0 + a multiple of kLanes or the padded end), lanes past `num_triangles`
/// left out. Adds to theta and logs.
inline void ChunkSums(const Arrays& A, const Arrays& B, std::size_t k0, std::size_t k1, std::size_t num_triangles,
                      float cy, float sy, double& theta, double& logs) {
  float acc_t[kLanes] = {}, acc_s[kLanes] = {};
  for (std::size_t k = k0; k < k1; k += kLanes) {
    float th[kLanes], ls[kLanes], xs[kLanes];  // xs: (K / H)^2, above 0.25 for the large-stretch form
    for (std::size_t l = 0; l < kLanes; ++l) {
      const std::size_t i = k + l;
      const InPlane ip = InPlaneMap(A, B, i);
      const float m = ip.m, kk = ip.kk, n = ip.n;
      const float h2 = Fma(m, m, n * n), h = Sqrtf(h2);
      // z = (K / H)^2, and 0.5 r^2 = 0.5 (2 atanh(K / H))^2 = 2 z (1 + z P(z))^2, without the square root of K.
      const float z = Fma(kk, kk, n * n) / h2;
      const float zc = z <= 0.25f ? z : 0.25f;
      const float g = Fma(zc, AtanhPoly(zc), 1.0f);
      const float half_r2 = 2.0f * zc * (g * g);
      const float dl = B.lda[i] - A.lda[i];
      ls[l] = Sqrtf(Fma(0.75f * dl, dl, half_r2));
      xs[l] = z;
      const float c3 = h + m;
      const float bw = B.qw[i], bx = B.qx[i], by = B.qy[i], bz = B.qz[i];
      const float tw = Fma(cy, bw, -(sy * by)), tx = Fma(cy, bx, sy * bz), ty = Fma(cy, by, sy * bw),
                  tz = Fma(cy, bz, -(sy * bx));
      const float aw = A.qw[i], ax = A.qx[i], ay = A.qy[i], az = A.qz[i];
      const float pw = Fma(aw, tw, Fma(ax, tx, Fma(ay, ty, az * tz)));
      const float px = (aw * tx - tw * ax) - (ay * tz - az * ty);
      const float py = (aw * ty - tw * ay) - (az * tx - ax * tz);
      const float pz = (aw * tz - tw * az) - (ax * ty - ay * tx);
      // rot = p * q_phi with q_phi = (c3, 0, 0, -n)
      const float rw = Fma(pw, c3, pz * n), rx = Fma(px, c3, -(py * n)), ry = Fma(py, c3, px * n),
                  rz = Fma(pz, c3, -(pw * n));
      th[l] = AtanPositive(Sqrtf(Fma(rx, rx, Fma(ry, ry, rz * rz))), Absf(rw));
    }
    int large = 0;
    for (std::size_t l = 0; l < kLanes; ++l) large |= xs[l] > 0.25f ? 1 : 0;
    if (large) {
      // Large stretches (s1 / s2 > 3, K / H > 0.5): ln(s1 / s2) = ln((H + K)^2 / (H^2 - K^2)), with
      // H^2 - K^2 = 4 b11 b22 a11 a22; for the lanes that need it, by the same lane-by-lane loop.
      for (std::size_t l = 0; l < kLanes; ++l) {
        const std::size_t i = k + l;
        const InPlane ip = InPlaneMap(A, B, i);
        const float h = Sqrtf(Fma(ip.m, ip.m, ip.n * ip.n)), kh = Sqrtf(Fma(ip.kk, ip.kk, ip.n * ip.n));
        const float hk = h + kh;
        const float r = LogPositive(hk * hk / (4.0f * (ip.b11 * ip.b22) * (ip.a11 * ip.a22)));
        const float dl = B.lda[i] - A.lda[i];
        const float big = Sqrtf(Fma(0.75f * dl, dl, 0.5f * r * r));
        ls[l] = xs[l] > 0.25f ? big : ls[l];
      }
    }
    if (k + kLanes > num_triangles)
      for (std::size_t l = 0; l < kLanes; ++l)
        if (k + l >= num_triangles) th[l] = ls[l] = 0.0f;
    for (std::size_t l = 0; l < kLanes; ++l) {
      acc_t[l] += th[l];
      acc_s[l] += ls[l];
    }
  }
  double t = 0, s = 0;
  for (std::size_t l = 0; l < kLanes; ++l) {
    t += double(acc_t[l]);
    s += double(acc_s[l]);
  }
  theta += t;
  logs += s;
}

/// The floor alignment's sums c = sum (ax bx + az bz), s = sum (ax bz - az bx) over the weighted-centred
/// coordinates, then the half-angle of yaw = atan2(s, c) without a library call: cos(yaw / 2) and
/// sin(yaw / 2) from cos yaw = c / r, sin yaw = s / r by the half-angle formulas (the form without
/// cancellation on each side of a quarter turn).
inline void HalfYaw(const float* __restrict ax, const float* __restrict az, const float* __restrict bx,
                    const float* __restrict bz, std::size_t padded_vertices, float& cy, float& sy) {
  double c = 0, s = 0;
  for (std::size_t v0 = 0; v0 < padded_vertices; v0 += kVertexChunk) {
    const std::size_t v1 = v0 + kVertexChunk < padded_vertices ? v0 + kVertexChunk : padded_vertices;
    float ac[kLanes] = {}, as[kLanes] = {};
    for (std::size_t v = v0; v < v1; v += kLanes)
      for (std::size_t l = 0; l < kLanes; ++l) {
        const std::size_t i = v + l;
        ac[l] += ax[i] * bx[i] + az[i] * bz[i];
        as[l] += ax[i] * bz[i] - az[i] * bx[i];
      }
    for (std::size_t l = 0; l < kLanes; ++l) {
      c += double(ac[l]);
      s += double(as[l]);
    }
  }
  const double r = cephes::Sqrt(c * c + s * s);
  if (!(r > 0)) {
    cy = 1.0f;
    sy = 0.0f;
    return;
  }
  const double cos_yaw = c / r, sin_yaw = s / r;
  double ch, sh;
  if (cos_yaw >= 0) {
    ch = cephes::Sqrt(0.5 * (1.0 + cos_yaw));
    sh = sin_yaw / (2.0 * ch);
  } else {
    sh = cephes::Sqrt(0.5 * (1.0 - cos_yaw));
    if (sin_yaw < 0) sh = -sh;
    ch = sin_yaw / (2.0 * sh);
  }
  cy = float(ch);
  sy = float(sh);
}

inline bool Wanted(const Tile& t, std::size_t r, std::size_t c) { return !t.upper || t.row0 + r < t.col0 + c; }

}  // namespace

void ESSGRAPH_POSE_KERNEL_NAME(Run)(const Tile& tile) {
  const std::size_t nr = tile.num_rows < kMaxTile ? tile.num_rows : kMaxTile;
  const std::size_t nc = tile.num_cols < kMaxTile ? tile.num_cols : kMaxTile;
  const std::size_t pt = tile.padded_triangles, pv = tile.padded_vertices;
  float cy[kMaxTile][kMaxTile], sy[kMaxTile][kMaxTile];
  double theta[kMaxTile][kMaxTile] = {}, logs[kMaxTile][kMaxTile] = {};
  Arrays ra[kMaxTile], ca[kMaxTile];
  for (std::size_t r = 0; r < nr; ++r) ra[r] = ArraysOf(tile.rows[r].data, pt);
  for (std::size_t c = 0; c < nc; ++c) ca[c] = ArraysOf(tile.cols[c].data, pt);
  for (std::size_t r = 0; r < nr; ++r) {
    const float* a = tile.rows[r].data + 8 * pt;
    for (std::size_t c = 0; c < nc; ++c) {
      if (!Wanted(tile, r, c)) continue;
      const float* b = tile.cols[c].data + 8 * pt;
      HalfYaw(a, a + pv, b, b + pv, pv, cy[r][c], sy[r][c]);
    }
  }
  for (std::size_t k0 = 0; k0 < pt; k0 += kChunk) {
    const std::size_t k1 = k0 + kChunk < pt ? k0 + kChunk : pt;
    for (std::size_t r = 0; r < nr; ++r)
      for (std::size_t c = 0; c < nc; ++c)
        if (Wanted(tile, r, c))
          ChunkSums(ra[r], ca[c], k0, k1, tile.num_triangles, cy[r][c], sy[r][c], theta[r][c], logs[r][c]);
  }
  for (std::size_t r = 0; r < nr; ++r)
    for (std::size_t c = 0; c < nc; ++c)
      if (Wanted(tile, r, c)) tile.out[r * tile.num_cols + c] = 2.0 * theta[r][c] + kInvSqrt2 * logs[r][c];
}

}  // namespace essgraph::pose_kernel

#undef ESSGRAPH_POSE_KERNEL_NAME
#undef ESSGRAPH_POSE_KERNEL_CAT
#undef ESSGRAPH_POSE_KERNEL_CAT2
