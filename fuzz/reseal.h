// For the binary-file harnesses: rewrites a chunk file's header and payload checksums (the layout of
// core/src/util/chunk_file.h: payload size at 16, payload hash at 24, header hash at 32, payload from 40)
// so that mutations reach the chunk table and the decoders instead of stopping at the hash check.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "essgraph/util/file_util.h"

namespace essgraph::fuzz {

/// The input without its first byte; resealed when that byte is odd (half the inputs keep their hashes,
/// so the checks themselves are fuzzed too).
inline std::vector<std::uint8_t> ChunkFileFromInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> file(data + 1, data + size);
  if ((data[0] & 1) && file.size() >= 40) {
    const std::uint64_t payload_bytes = file.size() - 40;
    const std::uint64_t payload_hash = Hash64(file.data() + 40, file.size() - 40);
    std::memcpy(file.data() + 16, &payload_bytes, 8);
    std::memcpy(file.data() + 24, &payload_hash, 8);
    const std::uint64_t header_hash = Hash64(file.data(), 32);
    std::memcpy(file.data() + 32, &header_hash, 8);
  }
  return file;
}

}  // namespace essgraph::fuzz
