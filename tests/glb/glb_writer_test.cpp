// The glTF writer (client/glb_writer.h) on a tiny known mesh: a tetrahedron moving over 4 frames, written
// both ways, read back with tinygltf (whose reader decodes the Draco primitives): nodes, meshes, accessors
// (counts, types, min/max against the data), the topology (shared, or decoded with its orientation), the
// positions within the quantisation bound, the animation's times and steps, and the refusals.
#include "glb_writer.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace essgraph::glb {
namespace {

namespace tg = tinygltf;

constexpr std::uint32_t kVertices = 4;
// Counter-clockwise seen from outside.
const std::vector<std::uint32_t> kTriangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
constexpr int kFrames = 4;
constexpr double kFps = 30;

/// Frame k: the unit tetrahedron, translated by (0.1 k, 0, 0.2 k) and stretched in y by 1 + 0.05 k.
std::vector<float> Frame(int k) {
  const float base[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<float> xyz;
  for (const auto& v : base) xyz.insert(xyz.end(), {v[0] + 0.1f * k, v[1] * (1 + 0.05f * k), v[2] + 0.2f * k});
  return xyz;
}

std::string Write(Compression c, int frames = kFrames, GlbFigures* figures = nullptr) {
  GlbOptions opt;
  opt.compression = c;
  auto w = ClipWriter::Create(kVertices, kTriangles, kFps, opt);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  for (int k = 0; k < frames; ++k) {
    const Status st = w->AddFrame(Frame(k));
    EXPECT_TRUE(st.ok()) << st.ToString();
  }
  auto bytes = w->Finish();
  EXPECT_TRUE(bytes.ok()) << bytes.status().ToString();
  if (figures) *figures = w->figures();
  return bytes.ok() ? *bytes : std::string();
}

tg::Model Read(const std::string& glb) {
  tg::Model m;
  tg::TinyGLTF loader;
  std::string err, warn;
  const bool ok = loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                              static_cast<unsigned>(glb.size()));
  EXPECT_TRUE(ok) << err;
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_TRUE(warn.empty()) << warn;
  return m;
}

/// The floats of a tightly packed float accessor.
std::vector<float> Floats(const tg::Model& m, int accessor) {
  const tg::Accessor& a = m.accessors.at(accessor);
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const tg::BufferView& v = m.bufferViews.at(a.bufferView);
  const int comps = tg::GetNumComponentsInType(static_cast<std::uint32_t>(a.type));
  std::vector<float> out(a.count * comps);
  std::memcpy(out.data(), m.buffers.at(v.buffer).data.data() + v.byteOffset + a.byteOffset, out.size() * 4);
  return out;
}

void ExpectBounds(const tg::Accessor& a, const std::vector<float>& xyz) {
  ASSERT_EQ(a.minValues.size(), 3u);
  ASSERT_EQ(a.maxValues.size(), 3u);
  for (int ax = 0; ax < 3; ++ax) {
    float lo = xyz[ax], hi = xyz[ax];
    for (std::size_t i = ax; i < xyz.size(); i += 3) lo = std::min(lo, xyz[i]), hi = std::max(hi, xyz[i]);
    EXPECT_EQ(a.minValues[ax], double(lo)) << "axis " << ax;
    EXPECT_EQ(a.maxValues[ax], double(hi)) << "axis " << ax;
  }
}

/// The structure both compressions share: the root, a node and a mesh per frame, frame 0 alone at
/// rest, one STEP scale channel per frame over windows of the shared times, on/off steps.
void ExpectClipStructure(const tg::Model& m) {
  EXPECT_EQ(m.asset.version, "2.0");
  ASSERT_EQ(m.scenes.size(), 1u);
  ASSERT_EQ(m.scenes[0].nodes, std::vector<int>{0});
  ASSERT_EQ(m.nodes.size(), std::size_t(kFrames + 1));
  EXPECT_EQ(m.nodes[0].name, "clip");
  ASSERT_EQ(m.nodes[0].children, (std::vector<int>{1, 2, 3, 4}));
  ASSERT_EQ(m.meshes.size(), std::size_t(kFrames));
  ASSERT_EQ(m.materials.size(), 1u);
  for (int k = 0; k < kFrames; ++k) {
    const tg::Node& n = m.nodes[k + 1];
    EXPECT_EQ(n.mesh, k);
    EXPECT_EQ(n.name, "frame_0000" + std::to_string(k));
    if (k == 0)
      EXPECT_TRUE(n.scale.empty());
    else
      EXPECT_EQ(n.scale, (std::vector<double>{0, 0, 0})) << "frame " << k << " is hidden at rest";
    ASSERT_EQ(m.meshes[k].primitives.size(), 1u);
    EXPECT_EQ(m.meshes[k].primitives[0].mode, TINYGLTF_MODE_TRIANGLES);
    EXPECT_EQ(m.meshes[k].primitives[0].material, 0);
  }
  ASSERT_EQ(m.animations.size(), 1u);
  const tg::Animation& anim = m.animations[0];
  ASSERT_EQ(anim.channels.size(), std::size_t(kFrames));
  ASSERT_EQ(anim.samplers.size(), std::size_t(kFrames));
  const std::vector<float> on{1, 1, 1}, off{0, 0, 0};
  for (int k = 0; k < kFrames; ++k) {
    const tg::AnimationChannel& c = anim.channels[k];
    EXPECT_EQ(c.target_node, k + 1);
    EXPECT_EQ(c.target_path, "scale");
    const tg::AnimationSampler& s = anim.samplers.at(c.sampler);
    EXPECT_EQ(s.interpolation, "STEP");
    const std::vector<float> t = Floats(m, s.input), v = Floats(m, s.output);
    // Frame k shows from k / fps to (k + 1) / fps, the last one to the end of the clip (frames / fps).
    std::vector<float> want_t, want_v;
    if (k == 0) {
      want_t = {0.0f, float(1 / kFps)};
      want_v = {1, 1, 1, 0, 0, 0};
    } else {
      want_t = {float((k - 1) / kFps), float(k / kFps), float((k + 1) / kFps)};
      want_v = k + 1 < kFrames ? std::vector<float>{0, 0, 0, 1, 1, 1, 0, 0, 0}
                               : std::vector<float>{0, 0, 0, 1, 1, 1, 1, 1, 1};
    }
    EXPECT_EQ(t, want_t) << "frame " << k;
    EXPECT_EQ(v, want_v) << "frame " << k;
    const tg::Accessor& in = m.accessors[s.input];
    EXPECT_EQ(in.minValues, std::vector<double>{double(want_t.front())});
    EXPECT_EQ(in.maxValues, std::vector<double>{double(want_t.back())});
  }
}

TEST(GlbWriter, UncompressedClipHoldsEveryFrameExactlyOverOneSharedTopology) {
  GlbFigures fig;
  const std::string glb = Write(Compression::kNone, kFrames, &fig);
  ASSERT_GE(glb.size(), 20u);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_EQ(fig.bytes, glb.size());
  EXPECT_EQ(fig.frames, std::uint32_t(kFrames));
  EXPECT_EQ(fig.position_error_bound_m, 0.0);
  const tg::Model m = Read(glb);
  EXPECT_TRUE(m.extensionsUsed.empty());
  EXPECT_TRUE(m.extensionsRequired.empty());
  ExpectClipStructure(m);
  const int indices = m.meshes[0].primitives[0].indices;
  for (int k = 0; k < kFrames; ++k) {
    const tg::Primitive& p = m.meshes[k].primitives[0];
    EXPECT_EQ(p.indices, indices) << "the topology is stored once";
    const tg::Accessor& pos = m.accessors.at(p.attributes.at("POSITION"));
    EXPECT_EQ(pos.count, kVertices);
    EXPECT_EQ(pos.type, TINYGLTF_TYPE_VEC3);
    EXPECT_EQ(m.bufferViews.at(pos.bufferView).target, TINYGLTF_TARGET_ARRAY_BUFFER);
    const std::vector<float> xyz = Floats(m, p.attributes.at("POSITION"));
    EXPECT_EQ(xyz, Frame(k)) << "frame " << k;
    ExpectBounds(pos, xyz);
    const std::vector<float> n = Floats(m, p.attributes.at("NORMAL"));
    ASSERT_EQ(n.size(), 3u * kVertices);
    EXPECT_EQ(n, VertexNormals(Frame(k), kTriangles));
    for (std::size_t i = 0; i < n.size(); i += 3)
      EXPECT_NEAR(n[i] * n[i] + n[i + 1] * n[i + 1] + n[i + 2] * n[i + 2], 1.0, 1e-6);
  }
  const tg::Accessor& ia = m.accessors.at(indices);
  EXPECT_EQ(ia.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
  EXPECT_EQ(ia.count, kTriangles.size());
  const tg::BufferView& iv = m.bufferViews.at(ia.bufferView);
  EXPECT_EQ(iv.target, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  std::vector<std::uint16_t> idx(ia.count);
  std::memcpy(idx.data(), m.buffers[0].data.data() + iv.byteOffset, idx.size() * 2);
  EXPECT_EQ(std::vector<std::uint32_t>(idx.begin(), idx.end()), kTriangles);
}

TEST(GlbWriter, DracoClipDecodesToEveryFrameWithinTheQuantisationBound) {
  GlbFigures fig;
  const std::string glb = Write(Compression::kDraco, kFrames, &fig);
  // tinygltf's reader (built with TINYGLTF_ENABLE_DRACO) decodes every Draco primitive into new buffer
  // views of the accessors: an independent reading of what a viewer gets.
  const tg::Model m = Read(glb);
  EXPECT_EQ(m.extensionsUsed, std::vector<std::string>{"KHR_draco_mesh_compression"});
  EXPECT_EQ(m.extensionsRequired, std::vector<std::string>{"KHR_draco_mesh_compression"});
  ExpectClipStructure(m);
  // The bound of the largest frame: extent (1 + 0.05 * 3 in y) / (2^14 - 1) / 2.
  EXPECT_NEAR(fig.position_error_bound_m, 1.15 / 16383 / 2, 1e-9);
  std::uint64_t draco_bytes = 0;
  for (int k = 0; k < kFrames; ++k) {
    const tg::Primitive& p = m.meshes[k].primitives[0];
    ASSERT_EQ(p.extensions.count("KHR_draco_mesh_compression"), 1u);
    const tg::Value& ext = p.extensions.at("KHR_draco_mesh_compression");
    const tg::BufferView& v = m.bufferViews.at(ext.Get("bufferView").GetNumberAsInt());
    EXPECT_EQ(v.target, 0) << "a Draco buffer view is no vertex buffer";
    EXPECT_TRUE(v.dracoDecoded) << "frame " << k;
    draco_bytes += v.byteLength;
    EXPECT_TRUE(ext.Get("attributes").Get("POSITION").IsInt());
    EXPECT_TRUE(ext.Get("attributes").Get("NORMAL").IsInt());
    const tg::Accessor& pa = m.accessors.at(p.attributes.at("POSITION"));
    const tg::Accessor& na = m.accessors.at(p.attributes.at("NORMAL"));
    const tg::Accessor& ia = m.accessors.at(p.indices);
    EXPECT_EQ(ia.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
    EXPECT_EQ(ia.count, kTriangles.size());
    ASSERT_GE(pa.count, kVertices);
    EXPECT_EQ(na.count, pa.count);
    const std::vector<float> decoded = Floats(m, p.attributes.at("POSITION"));
    const std::vector<float> normals = Floats(m, p.attributes.at("NORMAL"));
    ExpectBounds(pa, decoded);
    // Every decoded point is one of the frame's vertices, within the bound per axis (the vertices are
    // far apart, so the nearest one is the one it encodes), and every vertex is decoded.
    const std::vector<float> want = Frame(k);
    const std::vector<float> want_n = VertexNormals(want, kTriangles);
    std::vector<std::uint32_t> vertex_of(pa.count);
    std::vector<bool> seen(kVertices, false);
    for (std::size_t i = 0; i < pa.count; ++i) {
      double best_d = 1e300;
      for (std::uint32_t j = 0; j < kVertices; ++j) {
        double dist = 0;
        for (int ax = 0; ax < 3; ++ax) dist += std::pow(decoded[3 * i + ax] - want[3 * j + ax], 2);
        if (dist < best_d) best_d = dist, vertex_of[i] = j;
      }
      const std::uint32_t j = vertex_of[i];
      seen[j] = true;
      for (int ax = 0; ax < 3; ++ax) {
        EXPECT_LE(std::abs(decoded[3 * i + ax] - want[3 * j + ax]), fig.position_error_bound_m * (1 + 1e-6) + 1e-7)
            << "frame " << k << " point " << i << " axis " << ax;
        EXPECT_NEAR(normals[3 * i + ax], want_n[3 * j + ax], 0.01) << "10-bit normals, frame " << k;
      }
    }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), true), int(kVertices)) << "frame " << k;
    // The decoded triangles are the topology's, same orientation (any order, any rotation).
    const tg::BufferView& iv = m.bufferViews.at(ia.bufferView);
    std::vector<std::uint16_t> idx(ia.count);
    std::memcpy(idx.data(), m.buffers.at(iv.buffer).data.data() + iv.byteOffset + ia.byteOffset, idx.size() * 2);
    std::vector<std::array<std::uint32_t, 3>> got, expected;
    auto canonical = [](std::array<std::uint32_t, 3> t) {
      std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
      return t;
    };
    for (std::size_t t = 0; t < idx.size(); t += 3) {
      ASSERT_LT(std::max({idx[t], idx[t + 1], idx[t + 2]}), pa.count);
      got.push_back(canonical({vertex_of[idx[t]], vertex_of[idx[t + 1]], vertex_of[idx[t + 2]]}));
      expected.push_back(canonical({kTriangles[t], kTriangles[t + 1], kTriangles[t + 2]}));
    }
    std::sort(got.begin(), got.end());
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(got, expected) << "frame " << k;
  }
  EXPECT_EQ(fig.geometry_bytes, draco_bytes);
  EXPECT_LT(fig.json_bytes, fig.bytes);
}

TEST(GlbWriter, OneFrameIsAStillMeshWithoutAnimation) {
  const tg::Model m = Read(Write(Compression::kNone, 1));
  EXPECT_EQ(m.nodes.size(), 2u);
  EXPECT_TRUE(m.animations.empty());
  EXPECT_TRUE(m.nodes[1].scale.empty());
}

TEST(GlbWriter, RefusesMalformedInput) {
  EXPECT_EQ(ClipWriter::Create(kVertices, std::vector<std::uint32_t>{0, 1}, kFps).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ClipWriter::Create(kVertices, std::vector<std::uint32_t>{0, 1, 4}, kFps).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ClipWriter::Create(kVertices, kTriangles, 0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseCompression("zip").status().code(), StatusCode::kInvalidArgument);
  auto w = ClipWriter::Create(kVertices, kTriangles, kFps);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(w->Finish().status().code(), StatusCode::kFailedPrecondition) << "no frames";
  auto w2 = ClipWriter::Create(kVertices, kTriangles, kFps);
  ASSERT_TRUE(w2.ok());
  std::vector<float> bad = Frame(0);
  bad.pop_back();
  EXPECT_EQ(w2->AddFrame(bad).code(), StatusCode::kInvalidArgument);
  bad = Frame(0);
  bad[4] = std::nanf("");
  EXPECT_EQ(w2->AddFrame(bad).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w2->frames(), 0u);
}

TEST(GlbWriter, NormalsAreAreaWeightedAndUnit) {
  // Two triangles sharing the edge 0-1: one of area 2 facing +z, one of area 0.05 facing -x. Vertex 0's
  // normal is (-0.1, 0, 4) normalised when weighted by area (an unweighted mean would be 1 : 1).
  const std::vector<float> xyz = {0, 0, 0, 0, 1, 0, 4, 0, 0, 0, 0, -0.1f};
  const std::vector<std::uint32_t> tris = {0, 2, 1, 0, 1, 3};
  const std::vector<float> n = VertexNormals(xyz, tris);
  ASSERT_EQ(n.size(), 12u);
  EXPECT_NEAR(n[2] / -n[0], 40.0, 1e-3);
  EXPECT_EQ(n[1], 0.0f);
  for (std::size_t i = 0; i < n.size(); i += 3)
    EXPECT_NEAR(n[i] * n[i] + n[i + 1] * n[i + 1] + n[i + 2] * n[i + 2], 1.0, 1e-6);
  // A vertex no triangle uses gets (0, 1, 0).
  const std::vector<float> lone =
      VertexNormals(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5}, std::vector<std::uint32_t>{0, 1, 2});
  EXPECT_EQ((std::vector<float>(lone.begin() + 9, lone.end())), (std::vector<float>{0, 1, 0}));
}

}  // namespace
}  // namespace essgraph::glb
