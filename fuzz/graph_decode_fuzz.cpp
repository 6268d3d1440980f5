// libFuzzer harness: the .esg decoder (DecodeGraph), the file every server reads from its cache. Inputs
// whose first byte is odd are resealed (reseal.h) so that mutations reach the META JSON, the edge, warp,
// distance and first-hop chunks and their cross-checks.
#include <cstddef>
#include <cstdint>

#include "essgraph/graph/graph_file.h"
#include "reseal.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  (void)essgraph::DecodeGraph(essgraph::fuzz::ChunkFileFromInput(data, size), "fuzz.esg");
  return 0;
}
