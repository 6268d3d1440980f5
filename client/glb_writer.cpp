#include "glb_writer.h"

#include <draco/attributes/geometry_attribute.h>
#include <draco/attributes/point_attribute.h>
#include <draco/compression/config/compression_shared.h>
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/core/encoder_buffer.h>
#include <draco/mesh/mesh.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>
#include <utility>

namespace essgraph::glb {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kArrayBuffer = TINYGLTF_TARGET_ARRAY_BUFFER;
constexpr int kElementArrayBuffer = TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER;
constexpr const char* kDracoExtension = "KHR_draco_mesh_compression";

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

/// Per-axis min and max of row-major xyz.
struct Bounds {
  std::array<double, 3> lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::infinity()};
  std::array<double, 3> hi{-lo[0], -lo[1], -lo[2]};
  void Add(const float* p) {
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], double(p[a])), hi[a] = std::max(hi[a], double(p[a]));
  }
  double Extent() const { return std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}); }
};

/// One frame as the container will describe it.
struct FrameRecord {
  std::size_t view_offset = 0, view_bytes = 0;  ///< Draco: its buffer view; kNone: positions then normals
  std::uint32_t points = 0, faces = 0;          ///< decoded counts (kNone: the input's)
  Bounds bounds;                                ///< of the positions as a reader gets them
};

void Align4(std::vector<unsigned char>& bin) { bin.resize((bin.size() + 3) & ~std::size_t{3}, 0); }

void Append(std::vector<unsigned char>& bin, const void* p, std::size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  bin.insert(bin.end(), b, b + n);
}

int IndexComponentType(std::uint32_t points) {
  return points <= 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

/// Bytes of one index of a primitive with `points` points.
std::size_t IndexBytes(std::uint32_t points) { return points <= 65535 ? 2 : 4; }

}  // namespace

const char* CompressionName(Compression c) { return c == Compression::kDraco ? "draco" : "none"; }

StatusOr<Compression> ParseCompression(const std::string& name) {
  if (name == "draco") return Compression::kDraco;
  if (name == "none") return Compression::kNone;
  return InvalidArgumentError("glb compression '" + name + "': expected draco or none");
}

nlohmann::json FiguresJson(const GlbFigures& f, const GlbOptions& opt, const std::string& file) {
  const bool draco = f.compression == Compression::kDraco;
  return {{"file", file},
          {"compression", draco ? kDracoExtension : "none"},
          {"bytes", f.bytes},
          {"geometry_bytes", f.geometry_bytes},
          {"json_bytes", f.json_bytes},
          {"frames", f.frames},
          {"vertices", f.vertices},
          {"triangles", f.triangles},
          {"fps", f.fps},
          {"position_bits", draco ? nlohmann::json(opt.position_bits) : nlohmann::json(nullptr)},
          {"position_error_bound_m", f.position_error_bound_m},
          {"encode_ms", f.encode_ms}};
}

std::vector<float> VertexNormals(std::span<const float> xyz, std::span<const std::uint32_t> triangles) {
  std::vector<double> acc(xyz.size(), 0.0);
  for (std::size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const float* a = &xyz[3 * std::size_t(triangles[t])];
    const float* b = &xyz[3 * std::size_t(triangles[t + 1])];
    const float* c = &xyz[3 * std::size_t(triangles[t + 2])];
    const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    // The cross product's length is twice the area: summing it weights each triangle by its area.
    const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    for (int k = 0; k < 3; ++k)
      for (int ax = 0; ax < 3; ++ax) acc[3 * std::size_t(triangles[t + k]) + ax] += n[ax];
  }
  std::vector<float> out(xyz.size());
  for (std::size_t i = 0; i + 2 < acc.size(); i += 3) {
    const double len = std::sqrt(acc[i] * acc[i] + acc[i + 1] * acc[i + 1] + acc[i + 2] * acc[i + 2]);
    if (len > 0 && std::isfinite(len)) {
      for (int ax = 0; ax < 3; ++ax) out[i + ax] = static_cast<float>(acc[i + ax] / len);
    } else {
      out[i] = 0, out[i + 1] = 1, out[i + 2] = 0;
    }
  }
  return out;
}

struct ClipWriter::State {
  std::uint32_t vertex_count = 0;
  std::vector<std::uint32_t> triangles;
  double fps = 0;
  GlbOptions opt;
  GlbFigures figures;
  std::vector<FrameRecord> frames;
  std::vector<unsigned char> bin;  ///< the GLB's BIN chunk as it grows: frame data first
  // Draco: the topology once, its attribute buffers rewritten for every frame.
  draco::Mesh mesh;
  int position_att = -1, normal_att = -1;
  bool finished = false;

  Status EncodeDraco(std::span<const float> xyz, const std::vector<float>& normals, FrameRecord& rec);
  void AppendRaw(std::span<const float> xyz, const std::vector<float>& normals, FrameRecord& rec);
  std::string Container();
};

ClipWriter::ClipWriter(std::unique_ptr<State> s) : s_(std::move(s)) {}
ClipWriter::ClipWriter(ClipWriter&&) noexcept = default;
ClipWriter& ClipWriter::operator=(ClipWriter&&) noexcept = default;
ClipWriter::~ClipWriter() = default;

StatusOr<ClipWriter> ClipWriter::Create(std::uint32_t vertex_count, std::span<const std::uint32_t> triangles,
                                        double fps, GlbOptions opt) {
  if (vertex_count < 3) return InvalidArgumentError("glb: a mesh needs at least 3 vertices");
  if (triangles.empty() || triangles.size() % 3 != 0)
    return InvalidArgumentError("glb: " + std::to_string(triangles.size()) +
                                " triangle indices (need a positive multiple of 3)");
  for (std::size_t i = 0; i < triangles.size(); ++i)
    if (triangles[i] >= vertex_count)
      return InvalidArgumentError("glb: triangle index " + std::to_string(i) + " = " + std::to_string(triangles[i]) +
                                  " >= vertex count " + std::to_string(vertex_count));
  if (!(fps > 0) || !std::isfinite(fps)) return InvalidArgumentError("glb: fps must be positive");
  if (opt.position_bits < 1 || opt.position_bits > 30 || opt.normal_bits < 1 || opt.normal_bits > 30)
    return InvalidArgumentError("glb: Draco quantisation bits must be 1..30");
  if (opt.encode_speed < 0 || opt.encode_speed > 10) return InvalidArgumentError("glb: Draco speed must be 0..10");
  auto s = std::make_unique<State>();
  s->vertex_count = vertex_count;
  s->triangles.assign(triangles.begin(), triangles.end());
  s->fps = fps;
  s->opt = opt;
  s->figures.compression = opt.compression;
  s->figures.vertices = vertex_count;
  s->figures.triangles = static_cast<std::uint32_t>(triangles.size() / 3);
  s->figures.fps = fps;
  if (opt.compression == Compression::kDraco) {
    draco::Mesh& m = s->mesh;
    m.set_num_points(vertex_count);
    m.SetNumFaces(triangles.size() / 3);
    for (std::size_t t = 0; t < triangles.size() / 3; ++t)
      m.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(t)),
                {draco::PointIndex(triangles[3 * t]), draco::PointIndex(triangles[3 * t + 1]),
                 draco::PointIndex(triangles[3 * t + 2])});
    draco::GeometryAttribute pos, nrm;
    pos.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 3 * sizeof(float), 0);
    nrm.Init(draco::GeometryAttribute::NORMAL, nullptr, 3, draco::DT_FLOAT32, false, 3 * sizeof(float), 0);
    s->position_att = m.AddAttribute(pos, true, vertex_count);
    s->normal_att = m.AddAttribute(nrm, true, vertex_count);
    if (s->position_att < 0 || s->normal_att < 0) return InternalError("glb: Draco refused the mesh attributes");
  } else {
    // The one index accessor every frame shares: the topology as it came.
    for (std::uint32_t i : triangles) {
      if (IndexBytes(vertex_count) == 2) {
        const auto v = static_cast<std::uint16_t>(i);
        Append(s->bin, &v, sizeof v);
      } else {
        Append(s->bin, &i, sizeof i);
      }
    }
    Align4(s->bin);
  }
  return ClipWriter(std::move(s));
}

std::uint32_t ClipWriter::frames() const { return static_cast<std::uint32_t>(s_->frames.size()); }
const GlbFigures& ClipWriter::figures() const { return s_->figures; }
const GlbOptions& ClipWriter::options() const { return s_->opt; }

Status ClipWriter::AddFrame(std::span<const float> xyz) {
  if (s_->finished) return FailedPreconditionError("glb: frame added after Finish");
  if (xyz.size() != 3 * std::size_t(s_->vertex_count))
    return InvalidArgumentError("glb: frame " + std::to_string(frames()) + " has " + std::to_string(xyz.size()) +
                                " coordinates, expected " + std::to_string(3 * std::size_t(s_->vertex_count)));
  for (std::size_t i = 0; i < xyz.size(); ++i)
    if (!std::isfinite(xyz[i]))
      return InvalidArgumentError("glb: frame " + std::to_string(frames()) + ": coordinate " + std::to_string(i) +
                                  " is not finite");
  const Clock::time_point t0 = Clock::now();
  const std::vector<float> normals = VertexNormals(xyz, s_->triangles);
  FrameRecord rec;
  if (s_->opt.compression == Compression::kDraco) {
    if (Status st = s_->EncodeDraco(xyz, normals, rec); !st.ok()) return st;
  } else {
    s_->AppendRaw(xyz, normals, rec);
  }
  s_->frames.push_back(rec);
  s_->figures.encode_ms += MsSince(t0);
  return Status::Ok();
}

Status ClipWriter::State::EncodeDraco(std::span<const float> xyz, const std::vector<float>& normals, FrameRecord& rec) {
  mesh.attribute(position_att)->buffer()->Write(0, xyz.data(), xyz.size_bytes());
  mesh.attribute(normal_att)->buffer()->Write(0, normals.data(), normals.size() * sizeof(float));
  draco::Encoder enc;
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  enc.SetSpeedOptions(opt.encode_speed, opt.encode_speed);
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, opt.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, opt.normal_bits);
  draco::EncoderBuffer out;
  if (const draco::Status st = enc.EncodeMeshToBuffer(mesh, &out); !st.ok())
    return InternalError("glb: Draco encoding of frame " + std::to_string(frames.size()) + ": " +
                         st.error_msg_string());
  // Decoded once here: the accessors must state the counts and bounds a reader gets (edgebreaker may
  // split a vertex where the surface is not a manifold, and quantisation moves the extremes).
  draco::DecoderBuffer in;
  in.Init(out.data(), out.size());
  draco::Decoder dec;
  auto decoded = dec.DecodeMeshFromBuffer(&in);
  if (!decoded.ok())
    return InternalError("glb: Draco cannot decode its own frame " + std::to_string(frames.size()) + ": " +
                         decoded.status().error_msg_string());
  const draco::Mesh& d = *decoded.value();
  const draco::PointAttribute* p = d.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (!p || d.num_faces() == 0) return InternalError("glb: a decoded Draco frame has no positions or faces");
  for (draco::PointIndex i(0); i < d.num_points(); ++i) {
    std::array<float, 3> v{};
    p->ConvertValue<float, 3>(p->mapped_index(i), v.data());
    rec.bounds.Add(v.data());
  }
  rec.points = d.num_points();
  rec.faces = d.num_faces();
  Bounds in_bounds;
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) in_bounds.Add(&xyz[i]);
  figures.position_error_bound_m =
      std::max(figures.position_error_bound_m, in_bounds.Extent() / double((1u << opt.position_bits) - 1) / 2);
  rec.view_offset = bin.size();
  rec.view_bytes = out.size();
  Append(bin, out.data(), out.size());
  Align4(bin);
  figures.geometry_bytes += out.size();
  return Status::Ok();
}

void ClipWriter::State::AppendRaw(std::span<const float> xyz, const std::vector<float>& normals, FrameRecord& rec) {
  rec.view_offset = bin.size();
  rec.view_bytes = xyz.size_bytes();
  Append(bin, xyz.data(), xyz.size_bytes());
  Append(bin, normals.data(), normals.size() * sizeof(float));
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) rec.bounds.Add(&xyz[i]);
  rec.points = vertex_count;
  rec.faces = static_cast<std::uint32_t>(triangles.size() / 3);
  figures.geometry_bytes += 2 * xyz.size_bytes();
}

StatusOr<std::string> ClipWriter::Finish() {
  if (s_->finished) return FailedPreconditionError("glb: Finish called twice");
  if (s_->frames.empty()) return FailedPreconditionError("glb: a clip without frames has no glTF");
  const Clock::time_point t0 = Clock::now();
  s_->finished = true;
  if (s_->opt.compression == Compression::kNone) {
    s_->figures.geometry_bytes += s_->triangles.size() * IndexBytes(s_->vertex_count);
  }
  std::string glb = s_->Container();
  s_->figures.frames = static_cast<std::uint32_t>(s_->frames.size());
  s_->figures.bytes = glb.size();
  s_->figures.encode_ms += MsSince(t0);
  return glb;
}

std::string ClipWriter::State::Container() {
  namespace tg = tinygltf;
  tg::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "essgraph";
  const std::size_t n = frames.size();
  auto add_view = [&m](std::size_t offset, std::size_t bytes, int target) {
    tg::BufferView v;
    v.buffer = 0;
    v.byteOffset = offset;
    v.byteLength = bytes;
    v.target = target;
    m.bufferViews.push_back(std::move(v));
    return static_cast<int>(m.bufferViews.size() - 1);
  };
  auto add_accessor = [&m](int view, std::size_t offset, int component, std::size_t count, int type,
                           std::vector<double> lo = {}, std::vector<double> hi = {}) {
    tg::Accessor a;
    a.bufferView = view;
    a.byteOffset = offset;
    a.componentType = component;
    a.count = count;
    a.type = type;
    a.minValues = std::move(lo);
    a.maxValues = std::move(hi);
    m.accessors.push_back(std::move(a));
    return static_cast<int>(m.accessors.size() - 1);
  };

  tg::Material mat;
  mat.name = "essgraph";
  mat.pbrMetallicRoughness.baseColorFactor = {0.8, 0.8, 0.8, 1.0};
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.7;
  m.materials.push_back(std::move(mat));

  const bool draco = opt.compression == Compression::kDraco;
  int shared_indices = -1;
  if (!draco) {
    const int view = add_view(0, triangles.size() * IndexBytes(vertex_count), kElementArrayBuffer);
    shared_indices = add_accessor(view, 0, IndexComponentType(vertex_count), triangles.size(), TINYGLTF_TYPE_SCALAR);
  } else {
    m.extensionsUsed.push_back(kDracoExtension);
    m.extensionsRequired.push_back(kDracoExtension);
  }

  tg::Node root;
  root.name = "clip";
  for (std::size_t k = 0; k < n; ++k) {
    const FrameRecord& f = frames[k];
    const std::vector<double> lo(f.bounds.lo.begin(), f.bounds.lo.end()), hi(f.bounds.hi.begin(), f.bounds.hi.end());
    tg::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = 0;
    if (draco) {
      // Accessors without a buffer view: their data is what the Draco buffer decodes to.
      prim.attributes["POSITION"] =
          add_accessor(-1, 0, TINYGLTF_COMPONENT_TYPE_FLOAT, f.points, TINYGLTF_TYPE_VEC3, lo, hi);
      prim.attributes["NORMAL"] = add_accessor(-1, 0, TINYGLTF_COMPONENT_TYPE_FLOAT, f.points, TINYGLTF_TYPE_VEC3);
      prim.indices = add_accessor(-1, 0, IndexComponentType(f.points), std::size_t(3) * f.faces, TINYGLTF_TYPE_SCALAR);
      tg::Value::Object ids;
      ids["POSITION"] = tg::Value(static_cast<int>(mesh.attribute(position_att)->unique_id()));
      ids["NORMAL"] = tg::Value(static_cast<int>(mesh.attribute(normal_att)->unique_id()));
      tg::Value::Object ext;
      ext["bufferView"] = tg::Value(add_view(f.view_offset, f.view_bytes, 0));
      ext["attributes"] = tg::Value(std::move(ids));
      prim.extensions[kDracoExtension] = tg::Value(std::move(ext));
    } else {
      const int pos_view = add_view(f.view_offset, f.view_bytes, kArrayBuffer);
      const int nrm_view = add_view(f.view_offset + f.view_bytes, f.view_bytes, kArrayBuffer);
      prim.attributes["POSITION"] =
          add_accessor(pos_view, 0, TINYGLTF_COMPONENT_TYPE_FLOAT, f.points, TINYGLTF_TYPE_VEC3, lo, hi);
      prim.attributes["NORMAL"] =
          add_accessor(nrm_view, 0, TINYGLTF_COMPONENT_TYPE_FLOAT, f.points, TINYGLTF_TYPE_VEC3);
      prim.indices = shared_indices;
    }
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05zu", k);
    tg::Mesh mesh_k;
    mesh_k.name = name;
    mesh_k.primitives.push_back(std::move(prim));
    m.meshes.push_back(std::move(mesh_k));
    tg::Node node;
    node.name = name;
    node.mesh = static_cast<int>(k);
    if (k > 0) node.scale = {0.0, 0.0, 0.0};  // at rest (no animation playing) frame 0 alone shows
    root.children.push_back(static_cast<int>(k + 1));
    m.nodes.push_back(std::move(node));
  }
  m.nodes.insert(m.nodes.begin(), std::move(root));

  if (n > 1) {
    // Frame times 0, 1/fps, ..., n/fps (the last one ends frame n-1), and the three step patterns.
    const std::size_t times_offset = bin.size();
    std::vector<float> times(n + 1);
    for (std::size_t k = 0; k <= n; ++k) times[k] = static_cast<float>(double(k) / fps);
    Append(bin, times.data(), times.size() * sizeof(float));
    const int times_view = add_view(times_offset, times.size() * sizeof(float), 0);
    const std::size_t steps_offset = bin.size();
    // on-off (frame 0), off-on-off (frames 1 .. n-2), off-on-on (frame n-1, shown to the end).
    const float steps[8][3] = {{1, 1, 1}, {0, 0, 0}, {0, 0, 0}, {1, 1, 1}, {0, 0, 0}, {0, 0, 0}, {1, 1, 1}, {1, 1, 1}};
    Append(bin, steps, sizeof steps);
    const int steps_view = add_view(steps_offset, sizeof steps, 0);
    const int on_off = add_accessor(steps_view, 0, TINYGLTF_COMPONENT_TYPE_FLOAT, 2, TINYGLTF_TYPE_VEC3);
    const int off_on_off = add_accessor(steps_view, 2 * 12, TINYGLTF_COMPONENT_TYPE_FLOAT, 3, TINYGLTF_TYPE_VEC3);
    const int off_on_on = add_accessor(steps_view, 5 * 12, TINYGLTF_COMPONENT_TYPE_FLOAT, 3, TINYGLTF_TYPE_VEC3);
    tg::Animation anim;
    anim.name = "clip";
    for (std::size_t k = 0; k < n; ++k) {
      // Frame 0: keys t0, t1; frame k > 0: keys t(k-1), t(k), t(k+1) (a window of the shared times).
      const std::size_t first = k == 0 ? 0 : k - 1, count = k == 0 ? 2 : 3;
      tg::AnimationSampler s;
      s.input = add_accessor(times_view, first * sizeof(float), TINYGLTF_COMPONENT_TYPE_FLOAT, count,
                             TINYGLTF_TYPE_SCALAR, {times[first]}, {times[first + count - 1]});
      s.output = k == 0 ? on_off : (k + 1 < n ? off_on_off : off_on_on);
      s.interpolation = "STEP";
      anim.samplers.push_back(std::move(s));
      tg::AnimationChannel c;
      c.sampler = static_cast<int>(k);
      c.target_node = static_cast<int>(k + 1);
      c.target_path = "scale";
      anim.channels.push_back(std::move(c));
    }
    m.animations.push_back(std::move(anim));
  }
  Align4(bin);

  tg::Buffer buffer;
  buffer.data = std::move(bin);
  m.buffers.push_back(std::move(buffer));
  tg::Scene scene;
  scene.name = "essgraph clip";
  scene.nodes = {0};
  m.scenes.push_back(std::move(scene));
  m.defaultScene = 0;

  std::ostringstream os;
  tg::TinyGLTF gltf;
  gltf.WriteGltfSceneToStream(&m, os, false, true);
  std::string glb = std::move(os).str();
  // GLB: 12-byte header, then the JSON chunk's length (little endian) and type.
  if (glb.size() >= 16) {
    std::uint32_t json_len = 0;
    std::memcpy(&json_len, glb.data() + 12, 4);
    figures.json_bytes = json_len;
  }
  return glb;
}

}  // namespace essgraph::glb
