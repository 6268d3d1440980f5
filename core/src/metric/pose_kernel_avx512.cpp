// The batched pose-distance kernel (pose_kernel.inc) compiled with AVX-512 F/DQ/VL/BW and 512-bit vectors
// (core/CMakeLists.txt sets the flags for this file only). pose_distance.cpp calls it only where the CPU
// has them. Where the compiler does not target them (not x86-64), the entry point forwards to the
// portable build.
#include "metric/pose_kernel.h"

#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512VL__) && defined(__AVX512BW__)

#define ESSGRAPH_POSE_KERNEL_VARIANT Avx512
#define ESSGRAPH_POSE_KERNEL_FMA
#include "metric/pose_kernel.inc"

namespace essgraph::pose_kernel {
bool Avx512Compiled() { return true; }
}  // namespace essgraph::pose_kernel

#else

namespace essgraph::pose_kernel {
void RunAvx512(const Tile& tile) { RunPortable(tile); }
bool Avx512Compiled() { return false; }
}  // namespace essgraph::pose_kernel

#endif
