// libFuzzer harness: the BVH text parser (ParseBvhText) and, for what parses, resampling to 30 fps:
// every input ends in a skeleton with its motion or a Status.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "essgraph/data/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto bvh = essgraph::ParseBvhText(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.bvh");
  if (bvh.ok()) (void)essgraph::ResampleBvh(*bvh, 30.0);
  return 0;
}
