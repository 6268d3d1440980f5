// Small file utilities shared by every binary format essgraph writes (dataset files, graph files).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph {

/// The whole file in memory. NOT_FOUND if it does not exist.
StatusOr<std::vector<std::uint8_t>> ReadFileBytes(const std::filesystem::path& path);
StatusOr<std::string> ReadFileText(const std::filesystem::path& path);

/// Whether AtomicWriteFile waits for the data to reach the disk.
enum class Sync : bool {
  kNo,   ///< rename only: atomic for readers, not durable until the file system is synced (SyncFileSystem)
  kYes,  ///< fsync of the file before the rename and of the directory after it
};

/// Writes atomically: a temporary file in the same directory, (fsync,) rename over `path`, (fsync of
/// the directory). Readers see the old file or the new one, never a partial one.
Status AtomicWriteFile(const std::filesystem::path& path, std::span<const std::uint8_t> bytes, Sync sync = Sync::kYes);
Status AtomicWriteFile(const std::filesystem::path& path, const std::string& text, Sync sync = Sync::kYes);

/// Flushes the file system holding `path` (syncfs): one call makes many Sync::kNo writes durable
/// (e.g. the frames of a clip, before its report is written with Sync::kYes).
Status SyncFileSystem(const std::filesystem::path& path);

/// A fast non-cryptographic 64-bit checksum (4 lanes of 64-bit multiply-rotate over 8-byte words, then
/// a tail and an avalanche). Used to detect corrupt or truncated files and as a content hash.
std::uint64_t Hash64(std::span<const std::uint8_t> bytes, std::uint64_t seed = 0);
inline std::uint64_t Hash64(const void* data, std::size_t size, std::uint64_t seed = 0) {
  return Hash64(std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(data), size), seed);
}

/// Hash64 computed over data given in pieces: the same value as Hash64 over their concatenation.
class Hash64Stream {
 public:
  explicit Hash64Stream(std::uint64_t seed = 0);
  void update(const void* data, std::size_t size);
  std::uint64_t finish() const;

 private:
  std::uint64_t seed_, lanes_[4];
  std::uint8_t buffer_[32];
  std::size_t buffered_ = 0;
  std::uint64_t total_ = 0;
};

/// 16 hexadecimal digits.
std::string HexU64(std::uint64_t v);

}  // namespace essgraph
