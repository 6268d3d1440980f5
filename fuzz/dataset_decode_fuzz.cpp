// libFuzzer harness: the .esd decoder (DecodeDataset). Inputs whose first byte is odd get their header
// and payload checksums fixed before decoding (the layout of core/src/util/chunk_file.h), so that
// mutations reach the chunk table, the META JSON and the content checks instead of stopping at the hash.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "essgraph/data/dataset_file.h"
#include "essgraph/util/file_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::vector<std::uint8_t> file(data + 1, data + size);
  if ((data[0] & 1) && file.size() >= 40) {
    const std::uint64_t payload_bytes = file.size() - 40;
    const std::uint64_t payload_hash = essgraph::Hash64(file.data() + 40, file.size() - 40);
    std::memcpy(file.data() + 16, &payload_bytes, 8);
    std::memcpy(file.data() + 24, &payload_hash, 8);
    const std::uint64_t header_hash = essgraph::Hash64(file.data(), 32);
    std::memcpy(file.data() + 32, &header_hash, 8);
  }
  (void)essgraph::DecodeDataset(file, "fuzz.esd");
  return 0;
}
