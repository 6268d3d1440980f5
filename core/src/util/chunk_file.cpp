#include "util/chunk_file.h"

#include <cstring>

#include "essgraph/util/file_util.h"
#include "util/text_guard.h"

namespace essgraph {
namespace {

template <class T>
void Put(std::vector<std::uint8_t>& out, const T& v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}
template <class T>
T Get(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

std::string TagText(std::uint32_t tag) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>((tag >> (8 * i)) & 0xff);
  return text_guard::Printable(s);
}

}  // namespace

void ChunkWriter::add(std::uint32_t tag, std::span<const std::uint8_t> bytes) {
  std::uint8_t* dst = add_uninitialised(tag, bytes.size());
  if (!bytes.empty()) std::memcpy(dst, bytes.data(), bytes.size());
}

std::uint8_t* ChunkWriter::add_uninitialised(std::uint32_t tag, std::size_t size) {
  Put(payload_, tag);
  Put(payload_, std::uint32_t{0});
  Put(payload_, std::uint64_t{size});
  const std::size_t at = payload_.size();
  payload_.resize((at + size + 7) & ~std::size_t{7}, 0);
  ++chunks_;
  return payload_.data() + at;
}

std::vector<std::uint8_t> ChunkWriter::finish(const std::array<char, 8>& magic, std::uint32_t version) const {
  std::vector<std::uint8_t> out;
  out.reserve(kChunkFileHeaderBytes + payload_.size());
  out.insert(out.end(), magic.begin(), magic.end());
  Put(out, version);
  Put(out, chunks_);
  Put(out, std::uint64_t{payload_.size()});
  Put(out, Hash64(payload_));
  Put(out, Hash64(out.data(), out.size()));
  out.insert(out.end(), payload_.begin(), payload_.end());
  return out;
}

StatusOr<ChunkReader> ChunkReader::Open(std::span<const std::uint8_t> file, const std::array<char, 8>& magic,
                                        std::uint32_t version, const std::string& name) {
  const std::string kind(magic.begin(), magic.end());
  if (file.size() < kChunkFileHeaderBytes) return DataLossError(name + ": not a " + kind + " file (too short)");
  if (std::memcmp(file.data(), magic.data(), 8) != 0)
    return DataLossError(name + ": not a " + kind + " file (bad magic)");
  if (Hash64(file.data(), 32) != Get<std::uint64_t>(file.data() + 32))
    return DataLossError(name + ": corrupt header (checksum mismatch)");
  const auto file_version = Get<std::uint32_t>(file.data() + 8);
  if (file_version != version)
    return DataLossError(name + ": file version " + std::to_string(file_version) + ", this build reads version " +
                         std::to_string(version));
  const auto chunks = Get<std::uint32_t>(file.data() + 12);
  const auto payload_bytes = Get<std::uint64_t>(file.data() + 16);
  if (file.size() - kChunkFileHeaderBytes != payload_bytes)
    return DataLossError(name + ": truncated or padded (payload " +
                         std::to_string(file.size() - kChunkFileHeaderBytes) + " bytes, header says " +
                         std::to_string(payload_bytes) + ")");
  const std::span<const std::uint8_t> payload = file.subspan(kChunkFileHeaderBytes);
  if (Hash64(payload) != Get<std::uint64_t>(file.data() + 24))
    return DataLossError(name + ": corrupt payload (checksum mismatch)");
  ChunkReader r;
  r.name_ = name;
  std::size_t off = 0;
  for (std::uint32_t c = 0; c < chunks; ++c) {
    if (payload.size() - off < 16) return DataLossError(name + ": chunk table runs past the end");
    const auto tag = Get<std::uint32_t>(payload.data() + off);
    const auto len = Get<std::uint64_t>(payload.data() + off + 8);
    off += 16;
    if (len > payload.size() - off) return DataLossError(name + ": chunk '" + TagText(tag) + "' runs past the end");
    r.chunks_[tag] = payload.subspan(off, len);
    const std::uint64_t padded = (len + 7) & ~std::uint64_t{7};
    if (padded > payload.size() - off)
      return DataLossError(name + ": padding of chunk '" + TagText(tag) + "' runs past the end");
    off += padded;
  }
  return r;
}

StatusOr<std::span<const std::uint8_t>> ChunkReader::get(std::uint32_t tag) const {
  auto it = chunks_.find(tag);
  if (it == chunks_.end()) return DataLossError(name_ + ": missing chunk '" + TagText(tag) + "'");
  return it->second;
}

}  // namespace essgraph
