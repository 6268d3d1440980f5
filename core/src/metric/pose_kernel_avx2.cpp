// The batched pose-distance kernel (pose_kernel.inc) compiled with AVX2 (core/CMakeLists.txt sets the flags
// for this file only; no FMA: see pose_kernel.h). pose_distance.cpp calls it only where the CPU has AVX2.
// Where the compiler does not target it (not x86-64), the entry point forwards to the portable build.
#include "metric/pose_kernel.h"

#if defined(__AVX2__)

#define ESSGRAPH_POSE_KERNEL_VARIANT Avx2
#define ESSGRAPH_POSE_KERNEL_FMA
#include "metric/pose_kernel.inc"

namespace essgraph::pose_kernel {
bool Avx2Compiled() { return true; }
}  // namespace essgraph::pose_kernel

#else

namespace essgraph::pose_kernel {
void RunAvx2(const Tile& tile) { RunPortable(tile); }
bool Avx2Compiled() { return false; }
}  // namespace essgraph::pose_kernel

#endif
