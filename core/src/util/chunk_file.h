// The container every essgraph binary file uses (dataset files, graph files): a checksummed header and
// tagged chunks, so that no format is defined by field order alone and readers can skip what they do
// not know.
//
//   header  : magic (8 bytes) | u32 version | u32 chunk_count | u64 payload_bytes |
//             u64 payload_hash (Hash64 of the payload) | u64 header_hash (Hash64 of the 32 bytes before)
//   payload : chunk_count chunks, each u32 tag (fourcc) | u32 flags (0) | u64 length | bytes, padded to 8
// All integers little-endian. A bad magic, an unknown version, a short file or a hash mismatch is
// refused with DATA_LOSS before anything is parsed.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph {

constexpr std::uint32_t FourCC(const char (&s)[5]) {
  return std::uint32_t(std::uint8_t(s[0])) | std::uint32_t(std::uint8_t(s[1])) << 8 |
         std::uint32_t(std::uint8_t(s[2])) << 16 | std::uint32_t(std::uint8_t(s[3])) << 24;
}

inline constexpr std::size_t kChunkFileHeaderBytes = 40;

class ChunkWriter {
 public:
  /// Appends a chunk; `bytes` are copied. Chunks keep the order they were added in.
  void add(std::uint32_t tag, std::span<const std::uint8_t> bytes);
  void add(std::uint32_t tag, const std::string& text) {
    add(tag, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  }
  template <class T>
  void add_array(std::uint32_t tag, const std::vector<T>& v) {
    add(tag, std::span(reinterpret_cast<const std::uint8_t*>(v.data()), v.size() * sizeof(T)));
  }
  /// Reserves a chunk of `size` bytes and returns where to write them (valid until the next add).
  std::uint8_t* add_uninitialised(std::uint32_t tag, std::size_t size);
  /// The whole file: header + payload.
  std::vector<std::uint8_t> finish(const std::array<char, 8>& magic, std::uint32_t version) const;

 private:
  std::vector<std::uint8_t> payload_;
  std::uint32_t chunks_ = 0;
};

class ChunkReader {
 public:
  /// Verifies magic, version, sizes and both checksums. `name` prefixes every error.
  static StatusOr<ChunkReader> Open(std::span<const std::uint8_t> file, const std::array<char, 8>& magic,
                                    std::uint32_t version, const std::string& name);
  /// The chunk with this tag, or DATA_LOSS naming it.
  StatusOr<std::span<const std::uint8_t>> get(std::uint32_t tag) const;
  bool has(std::uint32_t tag) const { return chunks_.count(tag) != 0; }
  const std::string& name() const { return name_; }

 private:
  std::map<std::uint32_t, std::span<const std::uint8_t>> chunks_;
  std::string name_;
};

}  // namespace essgraph
