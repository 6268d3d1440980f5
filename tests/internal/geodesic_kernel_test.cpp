// White-box tests of core's private pieces: the only test program that sees core/src. The batched
// geodesic kernel's elementary functions (log, exp, expm1, sin, cos, atan2 over raw arrays) on every
// dispatch path this machine runs, against the standard library.
#include "synth/geodesic_kernel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "essgraph/synth/interpolation.h"

namespace essgraph {
namespace {

/// The batched implementations this machine can run (kPortable always, kAvx2 where the CPU has it).
std::vector<GeodesicKernel> BatchedKernels() {
  std::vector<GeodesicKernel> k = {GeodesicKernel::kPortable};
  if (ResolveGeodesicKernel(GeodesicKernel::kAvx2) == GeodesicKernel::kAvx2) k.push_back(GeodesicKernel::kAvx2);
  return k;
}

TEST(GeodesicKernelTest, ElementaryFunctionsMatchTheStandardLibrary) {
  using geodesic_kernel::MathFunction;
  std::mt19937_64 rng(7);
  struct Range {
    MathFunction f;
    double lo, hi;
    bool log_uniform;
    const char* name;
  };
  // The ranges the kernel uses them on (it hands anything outside to the scalar form), and the
  // sub-ranges where cancellation would show (near 1 for log, near 0 for expm1, around multiples of pi).
  const Range ranges[] = {
      {MathFunction::kLog, 2.3e-308, 1.7e308, true, "log"},
      {MathFunction::kLog, 0.5, 2.0, false, "log"},
      {MathFunction::kLog, 1 - 1e-9, 1 + 1e-9, false, "log"},
      {MathFunction::kExp, -700, 700, false, "exp"},
      {MathFunction::kExp, -1, 1, false, "exp"},
      {MathFunction::kExpm1, -700, 700, false, "expm1"},
      {MathFunction::kExpm1, -1, 1, false, "expm1"},
      {MathFunction::kExpm1, 1e-300, 1e-3, true, "expm1"},
      {MathFunction::kSin, -4, 4, false, "sin"},
      {MathFunction::kSin, -1e6, 1e6, false, "sin"},
      {MathFunction::kCos, -4, 4, false, "cos"},
      {MathFunction::kCos, -1e6, 1e6, false, "cos"},
      {MathFunction::kAtan2, 0, 10, false, "atan2"},
  };
  constexpr std::size_t n = 200000;
  std::vector<double> x(n), x2(n), y(n);
  for (const GeodesicKernel kernel : BatchedKernels()) {
    for (const Range& r : ranges) {
      std::uniform_real_distribution<double> u(r.log_uniform ? std::log(r.lo) : r.lo,
                                               r.log_uniform ? std::log(r.hi) : r.hi);
      for (std::size_t i = 0; i < n; ++i) {
        x[i] = r.log_uniform ? std::exp(u(rng)) : u(rng);
        x2[i] = u(rng);
      }
      if (r.f == MathFunction::kExpm1 && r.log_uniform)
        for (std::size_t i = 0; i < n; i += 2) x[i] = -x[i];
      x[0] = r.f == MathFunction::kLog ? 1.0 : 0.0;
      if (kernel == GeodesicKernel::kAvx2)
        geodesic_kernel::MathAvx2(r.f, x.data(), x2.data(), y.data(), n);
      else
        geodesic_kernel::MathPortable(r.f, x.data(), x2.data(), y.data(), n);
      double worst = 0;  // relative (sin / cos: absolute where the value is below 1, as the reduction is)
      for (std::size_t i = 0; i < n; ++i) {
        double ref = 0;
        switch (r.f) {
          case MathFunction::kLog:
            ref = std::log(x[i]);
            break;
          case MathFunction::kExp:
            ref = std::exp(x[i]);
            break;
          case MathFunction::kExpm1:
            ref = std::expm1(x[i]);
            break;
          case MathFunction::kSin:
            ref = std::sin(x[i]);
            break;
          case MathFunction::kCos:
            ref = std::cos(x[i]);
            break;
          case MathFunction::kAtan2:
            ref = std::atan2(x[i], x2[i]);
            break;
        }
        const bool trig = r.f == MathFunction::kSin || r.f == MathFunction::kCos;
        const double scale = trig ? std::max(std::abs(ref), 1.0) : std::abs(ref);
        const double err = y[i] == ref ? 0.0 : std::abs(y[i] - ref) / scale;
        worst = std::max(worst, err);
      }
      std::printf("[%s] %s on [%g, %g]: max relative error %.2e (%.2f ulp)\n", GeodesicKernelName(kernel), r.name, r.lo,
                  r.hi, worst, worst / std::numeric_limits<double>::epsilon());
      EXPECT_LT(worst, 1e-15) << GeodesicKernelName(kernel) << " " << r.name << " on [" << r.lo << ", " << r.hi << "]";
    }
    // Exact values at 0 (lambda = 0 gives a's edges back exactly).
    double zero = 0, one = 1, out = -1;
    geodesic_kernel::MathPortable(MathFunction::kSin, &zero, &zero, &out, 1);
    EXPECT_EQ(out, 0.0);
    geodesic_kernel::MathPortable(MathFunction::kCos, &zero, &zero, &out, 1);
    EXPECT_EQ(out, 1.0);
    geodesic_kernel::MathPortable(MathFunction::kExp, &zero, &zero, &out, 1);
    EXPECT_EQ(out, 1.0);
    geodesic_kernel::MathPortable(MathFunction::kLog, &one, &zero, &out, 1);
    EXPECT_EQ(out, 0.0);
  }
}

}  // namespace
}  // namespace essgraph
