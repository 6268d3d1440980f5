#include "essgraph/util/file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <random>

namespace essgraph {
namespace {

std::string ErrnoText() { return std::strerror(errno); }

Status WriteAll(int fd, const std::uint8_t* data, std::size_t size, const std::string& what) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return InternalError("cannot write " + what + ": " + ErrnoText());
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return Status::Ok();
}

constexpr std::uint64_t kP1 = 0x9E3779B185EBCA87ULL;
constexpr std::uint64_t kP2 = 0xC2B2AE3D27D4EB4FULL;
constexpr std::uint64_t kP3 = 0x165667B19E3779F9ULL;
constexpr std::uint64_t kP4 = 0x85EBCA77C2B2AE63ULL;
constexpr std::uint64_t kP5 = 0x27D4EB2F165667C5ULL;

inline std::uint64_t Rotl(std::uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
inline std::uint64_t Load64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}
inline std::uint64_t Round(std::uint64_t acc, std::uint64_t in) { return Rotl(acc + in * kP2, 31) * kP1; }

}  // namespace

StatusOr<std::vector<std::uint8_t>> ReadFileBytes(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) return NotFoundError("no such file: " + path.string());
    return InvalidArgumentError("cannot open " + path.string() + ": " + ErrnoText());
  }
  // Read exactly the size fstat reports (no growth-and-copy), then check nothing follows.
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    return InvalidArgumentError("cannot stat " + path.string() + ": " + ErrnoText());
  }
  std::vector<std::uint8_t> out(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  for (;;) {
    std::uint8_t extra[4096];
    std::uint8_t* dst = got < out.size() ? out.data() + got : extra;
    const std::size_t room = got < out.size() ? out.size() - got : sizeof extra;
    const ssize_t n = ::read(fd, dst, room);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      return InvalidArgumentError("cannot read " + path.string() + ": " + ErrnoText());
    }
    if (n == 0) break;
    if (dst == extra) out.insert(out.end(), extra, extra + n);  // the file grew while we read it
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  out.resize(got);
  return out;
}

StatusOr<std::string> ReadFileText(const std::filesystem::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(std::vector<std::uint8_t> bytes, ReadFileBytes(path));
  return std::string(bytes.begin(), bytes.end());
}

Status AtomicWriteFile(const std::filesystem::path& path, std::span<const std::uint8_t> bytes, Sync sync) {
  std::filesystem::path dir = path.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  std::random_device rd;
  const std::filesystem::path tmp =
      dir / ("." + path.filename().string() + ".tmp" + HexU64(rd() ^ (std::uint64_t(::getpid()) << 32)));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return InvalidArgumentError("cannot create " + tmp.string() + ": " + ErrnoText());
  Status st = WriteAll(fd, bytes.data(), bytes.size(), tmp.string());
  if (st.ok() && sync == Sync::kYes && ::fsync(fd) != 0)
    st = InternalError("fsync " + tmp.string() + ": " + ErrnoText());
  if (::close(fd) != 0 && st.ok()) st = InternalError("close " + tmp.string() + ": " + ErrnoText());
  if (st.ok() && std::rename(tmp.c_str(), path.c_str()) != 0)
    st = InternalError("rename to " + path.string() + ": " + ErrnoText());
  if (!st.ok()) {
    ::unlink(tmp.c_str());
    return st;
  }
  if (sync == Sync::kNo) return Status::Ok();
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

Status AtomicWriteFile(const std::filesystem::path& path, const std::string& text, Sync sync) {
  return AtomicWriteFile(
      path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), sync);
}

Status SyncFileSystem(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return InvalidArgumentError("cannot open " + path.string() + ": " + ErrnoText());
  const int rc = ::syncfs(fd);
  const std::string err = rc != 0 ? ErrnoText() : std::string();
  ::close(fd);
  if (rc != 0) return InternalError("syncfs " + path.string() + ": " + err);
  return Status::Ok();
}

std::uint64_t Hash64(std::span<const std::uint8_t> bytes, std::uint64_t seed) {
  Hash64Stream h(seed);
  h.update(bytes.data(), bytes.size());
  return h.finish();
}

Hash64Stream::Hash64Stream(std::uint64_t seed) : seed_(seed) {
  lanes_[0] = seed + kP1 + kP2;
  lanes_[1] = seed + kP2;
  lanes_[2] = seed;
  lanes_[3] = seed - kP1;
}

void Hash64Stream::update(const void* data, std::size_t size) {
  if (size == 0) return;  // data may be null then (an empty vector's), which memcpy must not be given
  const auto* p = static_cast<const std::uint8_t*>(data);
  total_ += size;
  if (buffered_ > 0) {
    const std::size_t take = std::min(size, 32 - buffered_);
    std::memcpy(buffer_ + buffered_, p, take);
    buffered_ += take;
    p += take;
    size -= take;
    if (buffered_ < 32) return;
    for (int k = 0; k < 4; ++k) lanes_[k] = Round(lanes_[k], Load64(buffer_ + 8 * k));
    buffered_ = 0;
  }
  while (size >= 32) {
    for (int k = 0; k < 4; ++k) lanes_[k] = Round(lanes_[k], Load64(p + 8 * k));
    p += 32;
    size -= 32;
  }
  std::memcpy(buffer_, p, size);
  buffered_ = size;
}

std::uint64_t Hash64Stream::finish() const {
  std::uint64_t h;
  if (total_ >= 32) {
    h = Rotl(lanes_[0], 1) + Rotl(lanes_[1], 7) + Rotl(lanes_[2], 12) + Rotl(lanes_[3], 18);
    for (std::uint64_t lane : lanes_) h = (h ^ Round(0, lane)) * kP1 + kP4;
  } else {
    h = seed_ + kP5;
  }
  h += total_;
  const std::uint8_t* p = buffer_;
  std::size_t n = buffered_;
  while (n >= 8) {
    h = Rotl(h ^ Round(0, Load64(p)), 27) * kP1 + kP4;
    p += 8;
    n -= 8;
  }
  while (n > 0) {
    h = Rotl(h ^ (std::uint64_t(*p) * kP5), 11) * kP1;
    ++p;
    --n;
  }
  h ^= h >> 33;
  h *= kP2;
  h ^= h >> 29;
  h *= kP3;
  h ^= h >> 32;
  return h;
}

std::string HexU64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace essgraph
