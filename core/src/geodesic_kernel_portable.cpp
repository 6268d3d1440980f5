// The batched geodesic kernel (geodesic_kernel.inc) for the portable baseline instruction set.
#include "geodesic_kernel.h"

#define ESSGRAPH_KERNEL_VARIANT Portable
#include "geodesic_kernel.inc"
