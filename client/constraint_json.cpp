#include "constraint_json.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "client_common.h"
#include "essgraph/constraint_json/constraint_json.h"

namespace essgraph::client {
namespace {

namespace fs = std::filesystem;
namespace v1 = essgraph::v1;

// The default to_m the client sends: the path's horizontal length with std::hypot, as essgraph-client
// has always sent it. It can differ in the last bit from the parser's and core's sqrt of the sum of
// squares; kept so that a request, and so its plan, stays what it is.
double HypotLength(const v1::PathConstraint& p) {
  const auto& xyz = p.points_xyz();
  double length = 0;
  for (int i = 3; i + 2 < xyz.size(); i += 3) length += std::hypot(xyz[i] - xyz[i - 3], xyz[i + 2] - xyz[i - 1]);
  return length;
}

grpc::Status ReadMesh(const std::string& name, const std::string& base_dir, v1::MeshFile* out) {
  fs::path file = name;
  if (file.is_relative()) file = fs::path(base_dir) / file;
  if (grpc::Status st = ReadFileBytes(file.string(), out->mutable_content()); !st.ok()) return st;
  out->set_format(MeshFormatFromName(name));
  out->set_name(name);
  return grpc::Status::OK;
}

grpc::Status WithFile(const std::string& file, const grpc::Status& st) {
  return st.ok() ? st : grpc::Status(st.error_code(), file + ": " + st.error_message());
}

}  // namespace

grpc::Status ReadFileBytes(const std::string& path, std::string* out) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return InvalidArgument("cannot read " + path + ": is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidArgument("cannot open " + path + ": " + std::strerror(errno));
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) return InvalidArgument("cannot read " + path);
  return grpc::Status::OK;
}

v1::MeshFormat MeshFormatFromName(const std::string& name) {
  std::string ext = fs::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".obj") return v1::MESH_FORMAT_OBJ;
  if (ext == ".ply") return v1::MESH_FORMAT_PLY;
  if (ext == ".off") return v1::MESH_FORMAT_OFF;
  return v1::MESH_FORMAT_UNSPECIFIED;
}

grpc::Status ParsePathText(const std::string& text, v1::PathConstraint* out) {
  StatusOr<constraint_json::Path> parsed = constraint_json::ParsePath(text);
  if (!parsed.ok()) return InvalidArgument(parsed.status().message());
  out->mutable_points_xyz()->Reserve(static_cast<int>(3 * parsed->points.size()));
  for (const auto& q : parsed->points)
    for (double v : q) out->add_points_xyz(v);
  const double length = HypotLength(*out);
  for (const constraint_json::Behaviour& b : parsed->behaviours) {
    v1::BehaviourInterval* bi = out->add_behaviours();
    bi->set_label(b.label);
    bi->set_from_m(b.from_m);
    bi->set_to_m(b.to_m.value_or(length));
  }
  if (parsed->speed_mps) out->set_speed_mps(*parsed->speed_mps);
  return grpc::Status::OK;
}

grpc::Status ParsePosesText(const std::string& text, const std::string& base_dir, v1::PoseConstraint* out) {
  // Meshes are read as the parser reaches them, so that an unreadable one is the error of its pose.
  std::vector<v1::MeshFile> meshes;
  auto read_mesh = [&](std::size_t, const std::string& name) {
    grpc::Status st = ReadMesh(name, base_dir, &meshes.emplace_back());
    return st.ok() ? std::string() : st.error_message();
  };
  StatusOr<constraint_json::Poses> parsed = constraint_json::ParsePoses(text, read_mesh);
  if (!parsed.ok()) return InvalidArgument(parsed.status().message());
  if (parsed->tolerance_s) out->set_tolerance_s(*parsed->tolerance_s);
  std::size_t next_mesh = 0;
  for (const constraint_json::Pose& p : parsed->poses) {
    v1::PoseTarget* t = out->add_poses();
    if (p.frame)
      t->set_frame(*p.frame);
    else
      *t->mutable_mesh() = std::move(meshes[next_mesh++]);
    t->set_time_s(p.time_s);
  }
  return grpc::Status::OK;
}

grpc::Status LoadPathFile(const std::string& file, v1::PathConstraint* out) {
  std::string text;
  if (grpc::Status st = ReadFileBytes(file, &text); !st.ok()) return st;
  return WithFile(file, ParsePathText(text, out));
}

grpc::Status LoadPosesFile(const std::string& file, v1::PoseConstraint* out) {
  std::string text;
  if (grpc::Status st = ReadFileBytes(file, &text); !st.ok()) return st;
  std::string base = fs::path(file).parent_path().string();
  if (base.empty()) base = ".";
  return WithFile(file, ParsePosesText(text, base, out));
}

}  // namespace essgraph::client
