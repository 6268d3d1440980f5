// libFuzzer harness: the .esd decoder (DecodeDataset). Inputs whose first byte is odd get their header
// and payload checksums fixed before decoding (reseal.h), so that mutations reach the chunk table, the
// META JSON and the content checks instead of stopping at the hash.
#include <cstddef>
#include <cstdint>

#include "essgraph/data/dataset_file.h"
#include "reseal.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  (void)essgraph::DecodeDataset(essgraph::fuzz::ChunkFileFromInput(data, size), "fuzz.esd");
  return 0;
}
