// The batched pose-distance kernel (pose_kernel.inc) for the portable baseline: SSE2 on x86-64, whatever
// the compiler targets elsewhere. core/CMakeLists.txt sets this file's flags.
#include "metric/pose_kernel.h"

#define ESSGRAPH_POSE_KERNEL_VARIANT Portable
#include "metric/pose_kernel.inc"
