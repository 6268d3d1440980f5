#include "essgraph/data/dataset_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>

#include "essgraph/util/file_util.h"
#include "util/chunk_file.h"
#include "util/json_read.h"
#include "util/text_guard.h"

namespace essgraph {
namespace {

constexpr std::array<char, 8> kMagic = {'E', 'S', 'G', 'D', 'S', 'E', 'T', '1'};
constexpr std::uint32_t kMeta = FourCC("META");
constexpr std::uint32_t kTopo = FourCC("TOPO");
constexpr std::uint32_t kPosn = FourCC("POSN");

template <class T>
T Get(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

nlohmann::json MetaJson(const Dataset& ds) {
  nlohmann::json clips = nlohmann::json::array();
  for (const Clip& c : ds.clips)
    clips.push_back(
        {{"name", c.name}, {"fps", c.fps}, {"labels", c.labels}, {"cyclic", c.cyclic}, {"frames", c.num_frames}});
  return {{"name", ds.name},
          {"source", ds.source},
          {"source_units", ds.source_units},
          {"source_up", ds.source_up},
          {"clips", clips}};
}

/// One clip of the META chunk (MetaJson's "clips" entries), without its positions.
Clip ClipFromMeta(const nlohmann::json& jc, std::uint32_t num_vertices) {
  Clip c;
  c.name = jc.at("name").get<std::string>();
  c.fps = jc.at("fps").get<double>();
  c.labels = jc.at("labels").get<std::vector<std::string>>();
  c.cyclic = jc.at("cyclic").get<bool>();
  c.num_frames = json_read::JsonNumber<std::uint32_t>(jc.at("frames"));
  c.num_vertices = num_vertices;
  return c;
}

/// The number of floats of a clip's positions, if they fit in `available` floats (no overflow).
std::optional<std::uint64_t> ClipFloats(const Clip& c, std::uint64_t available) {
  const std::uint64_t per_frame = std::uint64_t(c.num_vertices) * 3;
  if (per_frame != 0 && c.num_frames > available / per_frame) return std::nullopt;
  return per_frame * c.num_frames;
}

/// What the writer checked (ValidateDataset), checked again on load: a checksum vouches for the bytes,
/// not for the writer. A failure is DATA_LOSS naming the file.
Status ValidateLoaded(const Dataset& ds, const std::string& name) {
  const Status s = ValidateDataset(ds);
  if (s.ok()) return s;
  return DataLossError(name + ": " + s.message());
}

}  // namespace

std::vector<std::uint8_t> EncodeDataset(const Dataset& ds) {
  ChunkWriter w;
  w.add(kMeta, MetaJson(ds).dump());
  {
    const std::size_t tri_bytes = ds.topology.triangles.size() * sizeof(Triangle);
    std::uint8_t* p = w.add_uninitialised(kTopo, 8 + tri_bytes);
    const std::uint32_t counts[2] = {ds.topology.num_vertices, ds.topology.num_triangles()};
    std::memcpy(p, counts, 8);
    if (tri_bytes) std::memcpy(p + 8, ds.topology.triangles.data(), tri_bytes);
  }
  std::size_t pos_floats = 0;
  for (const Clip& c : ds.clips) pos_floats += c.positions.size();
  std::uint8_t* p = w.add_uninitialised(kPosn, pos_floats * 4);
  for (const Clip& c : ds.clips) {
    std::memcpy(p, c.positions.data(), c.positions.size() * 4);
    p += c.positions.size() * 4;
  }
  return w.finish(kMagic, kDatasetFileVersion);
}

StatusOr<Dataset> DecodeDataset(std::span<const std::uint8_t> bytes, const std::string& name) {
  ESSGRAPH_ASSIGN_OR_RETURN(const ChunkReader r, ChunkReader::Open(bytes, kMagic, kDatasetFileVersion, name));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto meta_c, r.get(kMeta));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto topo_c, r.get(kTopo));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto posn_c, r.get(kPosn));
  const std::uint8_t* topo = topo_c.data();
  const std::uint8_t* posn = posn_c.data();
  const std::uint64_t topo_len = topo_c.size(), posn_len = posn_c.size();

  Dataset ds;
  nlohmann::json j = nlohmann::json::parse(meta_c.begin(), meta_c.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object() || !j.contains("clips"))
    return DataLossError(name + ": META chunk is not valid JSON");
  try {
    ds.name = j.at("name").get<std::string>();
    ds.source = j.value("source", "");
    ds.source_units = j.value("source_units", "m");
    ds.source_up = j.value("source_up", "y");
    if (topo_len < 8) return DataLossError(name + ": TOPO chunk too short");
    ds.topology.num_vertices = Get<std::uint32_t>(topo);
    const auto nt = Get<std::uint32_t>(topo + 4);
    if (topo_len != 8 + std::uint64_t(nt) * 12) return DataLossError(name + ": TOPO chunk size mismatch");
    ds.topology.triangles.resize(nt);
    if (nt) std::memcpy(ds.topology.triangles.data(), topo + 8, std::size_t(nt) * 12);
    std::uint64_t pos_off = 0;
    for (const auto& jc : j.at("clips")) {
      Clip c = ClipFromMeta(jc, ds.topology.num_vertices);
      const auto n = ClipFloats(c, posn_len / 4 - pos_off);
      if (!n) return DataLossError(name + ": POSN chunk shorter than the clips need");
      c.positions.resize(*n);
      if (*n) std::memcpy(c.positions.data(), posn + pos_off * 4, *n * 4);
      pos_off += *n;
      ds.clips.push_back(std::move(c));
    }
    if (pos_off * 4 != posn_len) return DataLossError(name + ": POSN chunk longer than the clips need");
  } catch (const std::exception& e) {  // nlohmann's, or JsonNumber's range errors
    return DataLossError(name + ": META chunk malformed: " + text_guard::Printable(e.what(), 200));
  }
  ESSGRAPH_RETURN_IF_ERROR(ValidateLoaded(ds, name));
  return ds;
}

Status WriteDatasetFile(const Dataset& ds, const std::filesystem::path& path) {
  ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(ds));
  const std::vector<std::uint8_t> bytes = EncodeDataset(ds);
  return AtomicWriteFile(path, bytes);
}

namespace {

/// Reads exactly n bytes at offset into dst; false on a short read.
bool ReadAt(int fd, void* dst, std::size_t n, std::uint64_t offset) {
  auto* p = static_cast<std::uint8_t*>(dst);
  while (n > 0) {
    const ssize_t r = ::pread(fd, p, n, static_cast<off_t>(offset));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= static_cast<std::size_t>(r);
    offset += static_cast<std::uint64_t>(r);
  }
  return true;
}

/// The fast path for files this build wrote (chunks META, TOPO, POSN in that order): positions are
/// read straight into the clips, the payload hashed as it streams by, and nothing is returned unless
/// every check passes. Returns nullopt when the file has another layout (then the buffered path
/// decides).
std::optional<StatusOr<Dataset>> ReadInPlace(const std::filesystem::path& path) {
  const std::string name = path.string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || st.st_size < static_cast<off_t>(kChunkFileHeaderBytes)) return std::nullopt;
  std::uint8_t header[kChunkFileHeaderBytes];
  if (!ReadAt(fd, header, sizeof header, 0)) return std::nullopt;
  if (std::memcmp(header, kMagic.data(), 8) != 0 || Hash64(header, 32) != Get<std::uint64_t>(header + 32) ||
      Get<std::uint32_t>(header + 8) != kDatasetFileVersion || Get<std::uint32_t>(header + 12) != 3 ||
      Get<std::uint64_t>(header + 16) != std::uint64_t(st.st_size) - kChunkFileHeaderBytes)
    return std::nullopt;
  const std::uint64_t payload_bytes = Get<std::uint64_t>(header + 16);
  Hash64Stream hash;
  std::uint64_t off = kChunkFileHeaderBytes;
  auto read_chunk_header = [&](std::uint32_t want, std::uint64_t* len) {
    std::uint8_t ch[16];
    if (off + 16 > kChunkFileHeaderBytes + payload_bytes || !ReadAt(fd, ch, 16, off)) return false;
    hash.update(ch, 16);
    off += 16;
    *len = Get<std::uint64_t>(ch + 8);
    return Get<std::uint32_t>(ch) == want && *len <= kChunkFileHeaderBytes + payload_bytes - off;
  };
  auto read_padded = [&](std::uint8_t* dst, std::uint64_t len) {
    if (len && !ReadAt(fd, dst, len, off)) return false;
    hash.update(dst, len);
    off += len;
    const std::uint64_t pad = ((len + 7) & ~std::uint64_t{7}) - len;
    std::uint8_t zeros[8];
    if (pad && !ReadAt(fd, zeros, pad, off)) return false;
    hash.update(zeros, pad);
    off += pad;
    return true;
  };
  std::uint64_t meta_len = 0, topo_len = 0, posn_len = 0;
  if (!read_chunk_header(kMeta, &meta_len)) return std::nullopt;
  std::vector<std::uint8_t> meta(meta_len);
  if (!read_padded(meta.data(), meta_len)) return std::nullopt;
  if (!read_chunk_header(kTopo, &topo_len) || topo_len < 8) return std::nullopt;
  std::vector<std::uint8_t> topo(topo_len);
  if (!read_padded(topo.data(), topo_len)) return std::nullopt;
  if (!read_chunk_header(kPosn, &posn_len)) return std::nullopt;
  const nlohmann::json j = nlohmann::json::parse(meta.begin(), meta.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("clips")) return std::nullopt;
  Dataset ds;
  try {
    ds.name = j.at("name").get<std::string>();
    ds.source = j.value("source", "");
    ds.source_units = j.value("source_units", "m");
    ds.source_up = j.value("source_up", "y");
    ds.topology.num_vertices = Get<std::uint32_t>(topo.data());
    const auto nt = Get<std::uint32_t>(topo.data() + 4);
    if (topo_len != 8 + std::uint64_t(nt) * 12) return std::nullopt;
    ds.topology.triangles.resize(nt);
    if (nt) std::memcpy(ds.topology.triangles.data(), topo.data() + 8, std::size_t(nt) * 12);
    std::uint64_t floats = 0;
    for (const auto& jc : j.at("clips")) {
      Clip c = ClipFromMeta(jc, ds.topology.num_vertices);
      const auto n = ClipFloats(c, posn_len / 4 - floats);
      if (!n) return std::nullopt;
      floats += *n;
      ds.clips.push_back(std::move(c));
    }
    if (floats * 4 != posn_len) return std::nullopt;
  } catch (const std::exception&) {
    return std::nullopt;
  }
  for (Clip& c : ds.clips) {
    c.positions.resize(std::size_t(c.num_frames) * c.num_vertices * 3);
    const std::uint64_t n = c.positions.size() * 4;
    if (n && !ReadAt(fd, c.positions.data(), n, off)) return std::nullopt;
    hash.update(c.positions.data(), n);
    off += n;
  }
  const std::uint64_t pad = ((posn_len + 7) & ~std::uint64_t{7}) - posn_len;
  std::uint8_t zeros[8];
  if (pad && !ReadAt(fd, zeros, pad, off)) return std::nullopt;
  hash.update(zeros, pad);
  off += pad;
  if (off != kChunkFileHeaderBytes + payload_bytes) return std::nullopt;
  if (hash.finish() != Get<std::uint64_t>(header + 24))
    return StatusOr<Dataset>(DataLossError(name + ": corrupt payload (checksum mismatch)"));
  if (Status s = ValidateLoaded(ds, name); !s.ok()) return StatusOr<Dataset>(std::move(s));
  return StatusOr<Dataset>(std::move(ds));
}

}  // namespace

StatusOr<Dataset> ReadDatasetFile(const std::filesystem::path& path) {
  if (auto fast = ReadInPlace(path)) return std::move(*fast);
  // Any other layout, or a damaged file: the buffered decoder says precisely what is wrong.
  ESSGRAPH_ASSIGN_OR_RETURN(std::vector<std::uint8_t> bytes, ReadFileBytes(path));
  return DecodeDataset(bytes, path.string());
}

}  // namespace essgraph
