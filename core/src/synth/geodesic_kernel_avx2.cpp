// The batched geodesic kernel (geodesic_kernel.inc) compiled with AVX2 + FMA (core/CMakeLists.txt sets the
// flags for this file only). interpolation.cpp calls it only where the CPU has both. Where the compiler
// does not target them (not x86-64), the entry points forward to the portable build.
#include "synth/geodesic_kernel.h"

#if defined(__AVX2__) && defined(__FMA__)

#define ESSGRAPH_KERNEL_VARIANT Avx2
#include "synth/geodesic_kernel.inc"

namespace essgraph::geodesic_kernel {
bool Avx2Compiled() { return true; }
}  // namespace essgraph::geodesic_kernel

#else

namespace essgraph::geodesic_kernel {
std::size_t RunAvx2(const Args& args) { return RunPortable(args); }
void MathAvx2(MathFunction f, const double* x, const double* x2, double* y, std::size_t n) {
  MathPortable(f, x, x2, y, n);
}
bool Avx2Compiled() { return false; }
}  // namespace essgraph::geodesic_kernel

#endif
