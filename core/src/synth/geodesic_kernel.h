// Internal: the batched closed form of interpolation.h (per-triangle geodesic edges), compiled twice from
// geodesic_kernel.inc: once for the portable baseline (geodesic_kernel_portable.cpp, SSE2 on x86-64) and
// once with AVX2 + FMA (geodesic_kernel_avx2.cpp, chosen at run time by interpolation.cpp). The kernel
// is plain C++ over raw arrays (no Eigen, no std:: inline functions) so that nothing compiled with the
// wider instruction set can be merged by the linker into code the portable path calls.
//
// The kernel handles the usual triangle; it hands every triangle it does not (a zero edge or area in a
// or b, an argument outside the range of its own exp / log / sin / cos, a non-finite result) to
// `fallback`, which recomputes it with the scalar form of interpolation.cpp.
#pragma once

#include <cstddef>
#include <cstdint>

namespace essgraph::geodesic_kernel {

struct Args {
  const float* a = nullptr;                  ///< #V x 3 row-major (FrameView data)
  const float* b = nullptr;                  ///< #V x 3 row-major, before the alignment's rotation
  const std::uint32_t* triangles = nullptr;  ///< #F x 3
  std::size_t num_triangles = 0;
  double ry[9] = {};  ///< R_y row-major, applied to b's edges
  double lambda = 0;
  double degenerate_edge = 0, degenerate_double_area = 0;  ///< pose_distance.h's floors
  double* out = nullptr;                                   ///< #F x 6: [e1 | e2] column-major (TriangleEdges layout)
  void (*fallback)(void* context, std::size_t triangle) = nullptr;  ///< called for each triangle left out
  void* fallback_context = nullptr;
};

/// Runs the kernel on every triangle. Returns the number of triangles passed to the fallback.
std::size_t RunPortable(const Args& args);
std::size_t RunAvx2(const Args& args);
/// Whether RunAvx2 was compiled with AVX2 + FMA (x86-64 GCC / Clang); if not it runs the portable code.
bool Avx2Compiled();

/// The kernel's own elementary functions over arrays (for tests): y[i] = f(x[i]). Ranges where they are
/// used (and tested): Log x normal positive; Exp, Expm1 |x| <= 700; Sin, Cos |x| <= 1e6; Atan2(y, x) for
/// y, x >= 0 (x2 holds x). Within ~2 ulp of the correctly rounded value (tests/unit/interpolation_test.cpp).
enum class MathFunction { kLog, kExp, kExpm1, kSin, kCos, kAtan2 };
void MathPortable(MathFunction f, const double* x, const double* x2, double* y, std::size_t n);
void MathAvx2(MathFunction f, const double* x, const double* x2, double* y, std::size_t n);

}  // namespace essgraph::geodesic_kernel
