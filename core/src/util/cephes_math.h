// Internal: double-precision elementary functions written without branches or library calls (Cephes'
// rational approximations after a branch-free range reduction, ~1-2 ulp; tested against the standard
// library in tests/unit/interpolation_test.cpp), so that a loop calling them vectorises.
//
// Everything here is in an unnamed namespace and uses builtins only: each translation unit gets its own
// copy, compiled with its own flags, so the AVX2 build of geodesic_kernel.inc cannot be merged by the
// linker into the portable code (the trap of inline functions shared between differently compiled units).
#pragma once

#include <cstdint>

namespace essgraph::cephes {
namespace {

using u64 = std::uint64_t;
using i64 = std::int64_t;

// 1.5 * 2^52: x + kShift rounds x (|x| < 2^51) to an integer held in the low mantissa bits.
constexpr double kShift = 6755399441055744.0;

inline double AsDouble(u64 b) { return __builtin_bit_cast(double, b); }
inline u64 AsBits(double x) { return __builtin_bit_cast(u64, x); }
inline double Max(double a, double b) { return a > b ? a : b; }
inline double Abs(double x) { return __builtin_fabs(x); }
inline double Sqrt(double x) { return __builtin_sqrt(x); }

/// ln x for normal positive finite x: x = m 2^e, m in [sqrt(1/2), sqrt(2)), and with f = m - 1,
/// ln(1 + f) = f - f^2 / 2 + f^3 P(f) / Q(f) (Cephes log.c), ln 2 split in two for the e ln 2 term.
inline double Log(double x) {
  const u64 bits = AsBits(x);
  const double m = AsDouble((bits & 0x000fffffffffffffull) | 0x3fe0000000000000ull);  // [0.5, 1)
  const double e0 = AsDouble((bits >> 52) | 0x4330000000000000ull) - (4503599627370496.0 + 1022.0);
  const bool low = m < 0.70710678118654752440;
  const double e = low ? e0 - 1.0 : e0;
  const double f = low ? (m + m) - 1.0 : m - 1.0;
  const double z = f * f;
  const double p = ((((1.01875663804580931796E-4 * f + 4.97494994976747001425E-1) * f + 4.70579119878881725854E0) * f +
                     1.44989225341610930846E1) *
                        f +
                    1.79368678507819816313E1) *
                       f +
                   7.70838733755885391666E0;
  const double q =
      ((((f + 1.12873587189167450590E1) * f + 4.52279145837532221105E1) * f + 8.29875266912776603211E1) * f +
       7.11544750618563894466E1) *
          f +
      2.31251620126765340583E1;
  double y = f * (z * p / q);
  y = y - e * 2.121944400546905827679e-4;
  y = y - 0.5 * z;
  return (f + y) + e * 0.693359375;
}

/// expm1(r) for |r| <= 0.5: 2 r P(r^2) / (Q(r^2) - r P(r^2)) (Cephes expm1.c / exp.c).
inline double Expm1Reduced(double r) {
  const double rr = r * r;
  const double p =
      r * ((1.2617719307481059087798E-4 * rr + 3.0299440770744196129956E-2) * rr + 9.9999999999999999991025E-1);
  const double q =
      ((3.0019850513866445504159E-6 * rr + 2.5244834034968410419224E-3) * rr + 2.2726554820815502876593E-1) * rr +
      2.0000000000000000000897E0;
  const double t = p / (q - p);
  return t + t;
}

/// exp(x) (minus 1 if kMinusOne) for |x| <= 700: x = n ln 2 + r, |r| <= ln 2 / 2 (ln 2 split in two),
/// exp(x) = 2^n (1 + expm1(r)); for expm1 and |x| <= 0.5, n = 0 (no cancellation near 0).
template <bool kMinusOne>
inline double ExpImpl(double x) {
  const double s = x * 1.44269504088896340736 + kShift;
  const bool direct = kMinusOne & (Abs(x) <= 0.5);
  const double n = direct ? 0.0 : s - kShift;
  const i64 ni = direct ? 0 : i64(AsBits(s) - AsBits(kShift));
  const double r = (x - n * 6.93145751953125E-1) - n * 1.42860682030941723212E-6;
  const double em = Expm1Reduced(r);
  const double scale = AsDouble(u64(ni + 1023) << 52);
  if constexpr (kMinusOne) return direct ? em : (scale - 1.0) + scale * em;
  return scale + scale * em;
}
inline double Exp(double x) { return ExpImpl<false>(x); }
inline double Expm1(double x) { return ExpImpl<true>(x); }

/// sin x and cos x for |x| <= 1e6: x = q pi / 2 + z, |z| <= pi / 4 (pi / 2 in three parts), Cephes
/// sin.c polynomials on z, and the quadrant q mod 4 from the rounding bits.
inline void SinCos(double x, double& sn, double& cs) {
  const double s = x * 0.63661977236758134308 + kShift;
  const double q = s - kShift;
  const u64 k = AsBits(s);  // low two bits: q mod 4
  const double z =
      ((x - q * 1.57079625129699707031E0) - q * 7.54978941586159635336E-8) - q * 5.39030285815811905290E-15;
  const double zz = z * z;
  const double ps =
      z + z * zz *
              (((((1.58962301576546568060E-10 * zz - 2.50507477628578072866E-8) * zz + 2.75573136213857245213E-6) * zz -
                 1.98412698295895385996E-4) *
                    zz +
                8.33333333332211858878E-3) *
                   zz -
               1.66666666666666307295E-1);
  const double pc =
      1.0 - 0.5 * zz +
      zz * zz *
          (((((-1.13585365213876817300E-11 * zz + 2.08757008419747316778E-9) * zz - 2.75573141792967388112E-7) * zz +
             2.48015872888517045348E-5) *
                zz -
            1.38888888888730564116E-3) *
               zz +
           4.16666666666665929218E-2);
  // Quadrant by bit operations only (SSE2 has no 64-bit integer compare): odd swaps sin and cos, bit 1
  // of q (of q + 1) flips the sign of the sine (cosine).
  const u64 odd = 0 - (k & 1);
  const u64 bs = AsBits(ps), bc = AsBits(pc);
  sn = AsDouble(((bc & odd) | (bs & ~odd)) ^ ((k & 2) << 62));
  cs = AsDouble(((bs & odd) | (bc & ~odd)) ^ (((k + 1) & 2) << 62));
}

/// atan2(y, x) for x, y >= 0, not both 0, in [0, pi/2]: 3x faster than std::atan2 and within 5e-16
/// relative. Reduction to |t| <= tan(pi/8), then the Cephes rational approximation of atan; written with
/// selects rather than branches (which case applies is data-dependent and unpredictable).
inline double AtanPositive(double y, double x) {
  const bool swap = y > x;
  const double num = swap ? x : y, den = swap ? y : x;
  const bool mid = num > 0.41421356237309503 * den;
  const double t = (mid ? num - den : num) / (mid ? num + den : den);
  const double z = t * t;
  const double p =
      (((-8.750608600031904122785E-1 * z - 1.615753718733365076637E1) * z - 7.500855792314704667340E1) * z -
       1.228866684490136173410E2) *
          z -
      6.485021904942025371773E1;
  const double q =
      ((((z + 2.485846490142306297962E1) * z + 1.650270098316988542046E2) * z + 4.328810604912902668951E2) * z +
       4.853903996359136964868E2) *
          z +
      1.945506571482613964425E2;
  const double r = t + t * z * (p / q) + (mid ? 0.78539816339744830962 : 0.0);
  return swap ? 1.57079632679489661923 - r : r;
}

}  // namespace
}  // namespace essgraph::cephes
