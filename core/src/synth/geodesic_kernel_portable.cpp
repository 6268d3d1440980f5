// The batched geodesic kernel (geodesic_kernel.inc) for the portable baseline instruction set.
#include "synth/geodesic_kernel.h"

#define ESSGRAPH_KERNEL_VARIANT Portable
#include "synth/geodesic_kernel.inc"
