#include "frame_output.h"

#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "client_common.h"

namespace essgraph::client {
namespace {

static_assert(std::endian::native == std::endian::little, "PLY output is written as the host's little-endian bytes");

void AppendLe(std::string& out, const void* p, std::size_t n) { out.append(static_cast<const char*>(p), n); }

}  // namespace

OutputFormat ParseOutputFormat(const std::string& name) {
  if (name == "ply") return OutputFormat::kPly;
  if (name == "glb") return OutputFormat::kGlb;
  return OutputFormat::kObj;
}

void ApplyPlacement(const essgraph::v1::Placement& placement, std::vector<float>& xyz) {
  const double c = std::cos(placement.yaw_rad()), s = std::sin(placement.yaw_rad());
  const double tx = placement.x_m(), tz = placement.z_m();
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const double x = xyz[i], z = xyz[i + 2];
    xyz[i] = static_cast<float>(c * x + s * z + tx);
    xyz[i + 2] = static_cast<float>(-s * x + c * z + tz);
  }
}

std::string ObjText(std::span<const float> xyz, std::span<const std::uint32_t> triangles) {
  std::string out;
  out.reserve(xyz.size() / 3 * 40 + triangles.size() / 3 * 24);
  char buf[96];
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const int n = std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g\n", xyz[i], xyz[i + 1], xyz[i + 2]);
    out.append(buf, static_cast<std::size_t>(n));
  }
  for (std::size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const int n =
        std::snprintf(buf, sizeof buf, "f %u %u %u\n", triangles[t] + 1, triangles[t + 1] + 1, triangles[t + 2] + 1);
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

std::string PlyBytes(std::span<const float> xyz, std::span<const std::uint32_t> triangles) {
  const std::size_t faces = triangles.size() / 3;
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment essgraph\nelement vertex " +
                    std::to_string(xyz.size() / 3) +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(faces) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + xyz.size() * 4 + faces * 13);
  AppendLe(out, xyz.data(), xyz.size_bytes() - (xyz.size() % 3) * 4);
  for (std::size_t t = 0; t < faces; ++t) {
    out.push_back(3);
    for (int k = 0; k < 3; ++k) {
      const auto index = static_cast<std::int32_t>(triangles[3 * t + k]);
      AppendLe(out, &index, 4);
    }
  }
  return out;
}

grpc::Status WriteFileAtomically(const std::string& path, const std::string& data) {
  // A hidden name next to the target (as core's AtomicWriteFile), so `frame_*` globs never see it.
  const std::filesystem::path target(path);
  std::string hidden(1, '.');
  hidden += target.filename().string();
  hidden += ".tmp";
  hidden += std::to_string(::getpid());
  const std::string tmp = (target.parent_path() / hidden).string();
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return InvalidArgument("cannot create " + tmp + ": " + std::strerror(errno));
  const bool written = std::fwrite(data.data(), 1, data.size(), f) == data.size();
  const int saved = errno;
  if (std::fclose(f) != 0 || !written) {
    std::remove(tmp.c_str());
    return Error(grpc::StatusCode::INTERNAL, "cannot write " + tmp + ": " + std::strerror(written ? errno : saved));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    return Error(grpc::StatusCode::INTERNAL, "cannot rename " + tmp + " to " + path + ": " + std::strerror(err));
  }
  return grpc::Status::OK;
}

std::string FramePath(const std::string& dir, std::uint32_t index, OutputFormat format) {
  char name[40];
  std::snprintf(name, sizeof name, "frame_%05u%s", index, format == OutputFormat::kObj ? ".obj" : ".ply");
  return (std::filesystem::path(dir) / name).string();
}

grpc::Status WriteFrame(const std::string& dir, std::uint32_t index, OutputFormat format, std::span<const float> xyz,
                        std::span<const std::uint32_t> triangles) {
  const std::string data = format == OutputFormat::kObj ? ObjText(xyz, triangles) : PlyBytes(xyz, triangles);
  return WriteFileAtomically(FramePath(dir, index, format), data);
}

}  // namespace essgraph::client
