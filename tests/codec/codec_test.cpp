// The Draco frame codec (proto/codec/frame_codec.h): error bound, determinism, vertex order, corrupt
// input, golden bytes.
//
// Golden files: tests/codec/golden/*.drc hold a tiny fixed frame (GoldenFrame below, exact binary
// fractions so it is the same on every platform) encoded once. The test compares freshly encoded
// bytes with them byte for byte, and decodes them. When the encoding legitimately changes (a Draco
// upgrade, a deliberate option change), regenerate them and review the diff:
//   ESSGRAPH_REGENERATE_GOLDEN=1 build/tests/essgraph_codec_tests --gtest_filter='CodecGolden.*'
// (the test then writes the files into the source tree and passes).
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "codec/frame_codec.h"
#include "golden.h"
#include "status_matchers.h"

namespace essgraph::codec {
namespace {

#ifndef ESSGRAPH_CODEC_GOLDEN_DIR
#error "ESSGRAPH_CODEC_GOLDEN_DIR must name tests/codec/golden"
#endif

struct TestMesh {
  std::uint32_t num_vertices = 0;
  std::vector<float> xyz;
  std::vector<std::uint32_t> triangles;
};

// A UV sphere of radius ~0.9 m around (0, 1, 0), bumped so that it is not trivially predictable, with
// consistently oriented triangles. Vertex order: north pole, rings, south pole.
TestMesh DeformedSphere(int rings, int segments, float phase = 0.0f) {
  TestMesh m;
  const double pi = std::acos(-1.0);
  auto push = [&](double theta, double phi) {
    const double r = 0.9 * (1.0 + 0.08 * std::sin(5 * theta + phase) * std::cos(3 * phi) + 0.03 * std::sin(17 * phi));
    m.xyz.push_back(float(r * std::sin(theta) * std::cos(phi)));
    m.xyz.push_back(float(1.0 + r * std::cos(theta)));
    m.xyz.push_back(float(r * std::sin(theta) * std::sin(phi)));
  };
  push(0, 0);
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) push(pi * i / rings, 2 * pi * j / segments);
  push(pi, 0);
  m.num_vertices = std::uint32_t(m.xyz.size() / 3);
  const std::uint32_t south = m.num_vertices - 1;
  auto ring = [&](int i, int j) { return std::uint32_t(1 + (i - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) m.triangles.insert(m.triangles.end(), {0u, ring(1, j + 1), ring(1, j)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.insert(m.triangles.end(), {ring(i, j), ring(i, j + 1), ring(i + 1, j)});
      m.triangles.insert(m.triangles.end(), {ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  for (int j = 0; j < segments; ++j)
    m.triangles.insert(m.triangles.end(), {ring(rings - 1, j), ring(rings - 1, j + 1), south});
  return m;
}

// 20 vertices with coordinates that are exact binary fractions (k / 64 metres): identical on every
// platform and compiler, so its encoding can be a golden file.
std::vector<float> GoldenFrame() {
  std::vector<float> xyz;
  for (int i = 0; i < 20; ++i) {
    xyz.push_back(float((i * 37) % 97 - 48) / 64.0f);
    xyz.push_back(float((i * 11) % 113) / 64.0f);
    xyz.push_back(float((i * i * 5) % 89 - 44) / 64.0f);
  }
  return xyz;
}

double MaxAbsError(const std::vector<float>& a, const std::vector<float>& b) {
  double e = 0;
  for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, std::abs(double(a[i]) - double(b[i])));
  return e;
}

// While alive, caps this process's address space at its current size + 2 GiB, so that a decoder that
// tried to allocate from a corrupt count fails with bad_alloc (turned into DATA_LOSS by the codec) instead
// of driving the machine into the OOM killer. Not under AddressSanitizer (it reserves terabytes).
#if defined(__SANITIZE_ADDRESS__)
#define ESSGRAPH_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ESSGRAPH_ASAN 1
#endif
#endif
class AddressSpaceCap {
 public:
  AddressSpaceCap() {
#ifndef ESSGRAPH_ASAN
    if (getrlimit(RLIMIT_AS, &old_) != 0) return;
    std::ifstream statm("/proc/self/statm");
    unsigned long long pages = 0;
    if (!(statm >> pages)) return;
    rlimit cap = old_;
    cap.rlim_cur = rlim_t(pages * 4096ull + (2ull << 30));
    if (old_.rlim_cur != RLIM_INFINITY && old_.rlim_cur < cap.rlim_cur) return;
    active_ = setrlimit(RLIMIT_AS, &cap) == 0;
#endif
  }
  ~AddressSpaceCap() {
    if (active_) setrlimit(RLIMIT_AS, &old_);
  }
  AddressSpaceCap(const AddressSpaceCap&) = delete;
  AddressSpaceCap& operator=(const AddressSpaceCap&) = delete;

 private:
  rlimit old_{};
  bool active_ = false;
};

EncodeOptions Bits(int bits) {
  EncodeOptions o;
  o.quantization_bits = bits;
  return o;
}

TEST(Codec, RoundTripWithinQuantisationBound) {
  const TestMesh m = DeformedSphere(40, 48);
  const double range = QuantisationRange(m.xyz);
  ASSERT_GT(range, 1.0);
  for (int bits : {4, 8, 11, 14, 16, 20}) {
    SCOPED_TRACE("bits " + std::to_string(bits));
    EncodedFrame enc;
    ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, Bits(bits), &enc).ok());
    std::vector<float> out;
    const Status st = DecodePositions(enc.bytes, m.num_vertices, &out);
    ASSERT_TRUE(st.ok()) << st.ToString();
    ASSERT_EQ(out.size(), m.xyz.size());
    const double bound = MaxQuantisationError(range, bits);
    EXPECT_DOUBLE_EQ(bound, range / std::pow(2.0, bits));
    // Per axis, and for every vertex at its own index (so the order is the input's).
    double err[3] = {0, 0, 0};
    for (std::size_t i = 0; i < out.size(); ++i) err[i % 3] = std::max(err[i % 3], std::abs(double(out[i]) - m.xyz[i]));
    for (int k = 0; k < 3; ++k) EXPECT_LE(err[k], bound) << "axis " << k;
    // Draco rounds to the nearest step: about half the documented bound, plus float rounding.
    EXPECT_LE(MaxAbsError(out, m.xyz), 0.5 * range / (std::pow(2.0, bits) - 1) + 1e-6);
    if (bits <= 11) {
      EXPECT_GT(MaxAbsError(out, m.xyz), 0.0);  // it really quantised
    }
  }
  // Beyond ~20 bits the step is below float32's resolution at these magnitudes (about 1.2e-7 m at 1-2 m):
  // the error is then float rounding, a few ulps.
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, Bits(24), &enc).ok());
  std::vector<float> out;
  ASSERT_TRUE(DecodePositions(enc.bytes, m.num_vertices, &out).ok());
  EXPECT_LE(MaxAbsError(out, m.xyz), MaxQuantisationError(range, 24) + 4 * 2.0 * 1.2e-7);
}

TEST(Codec, DefaultIsFourteenBitsAndMuchSmallerThanFloat32) {
  EXPECT_EQ(EncodeOptions{}.quantization_bits, 14);
  const TestMesh m = DeformedSphere(64, 64);
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &enc).ok());
  const double raw = double(m.num_vertices) * 12;
  EXPECT_LT(double(enc.bytes.size()) * 2.5, raw) << enc.bytes.size() << " bytes for " << m.num_vertices << " vertices";
}

TEST(Codec, EncodingIsDeterministicAndDecodingIsBitExact) {
  const TestMesh m = DeformedSphere(30, 30, 0.7f);
  EncodedFrame a, b;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &a).ok());
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &b).ok());
  EXPECT_EQ(a.bytes, b.bytes);
  // Reusing the output buffer gives the same bytes too.
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &b).ok());
  EXPECT_EQ(a.bytes, b.bytes);
  std::vector<float> x, y;
  ASSERT_TRUE(DecodePositions(a.bytes, m.num_vertices, &x).ok());
  ASSERT_TRUE(DecodePositions(a.bytes, m.num_vertices, &y).ok());
  ASSERT_EQ(x.size(), y.size());
  EXPECT_EQ(0, std::memcmp(x.data(), y.data(), x.size() * sizeof(float)));
  // Re-encoding the decoded frame is stable (already on the grid: same error bound, same size class).
  EncodedFrame c;
  ASSERT_TRUE(EncodePositions(x, m.num_vertices, EncodeOptions{}, &c).ok());
  std::vector<float> z;
  ASSERT_TRUE(DecodePositions(c.bytes, m.num_vertices, &z).ok());
  EXPECT_LE(MaxAbsError(z, x), MaxQuantisationError(QuantisationRange(x), 14));
}

TEST(Codec, VertexOrderIsPreservedEvenWhenShuffled) {
  // Neighbouring slots far apart in space: an encoder that reordered points (kd-tree, edgebreaker)
  // would be caught by the per-index comparison.
  const TestMesh m = DeformedSphere(20, 20);
  std::vector<std::uint32_t> perm(m.num_vertices);
  std::iota(perm.begin(), perm.end(), 0u);
  std::mt19937 rng(1234);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<float> shuffled(m.xyz.size());
  for (std::uint32_t i = 0; i < m.num_vertices; ++i)
    for (int k = 0; k < 3; ++k) shuffled[3 * i + k] = m.xyz[3 * perm[i] + k];
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(shuffled, m.num_vertices, EncodeOptions{}, &enc).ok());
  StreamInfo info;
  ASSERT_TRUE(InspectStream(enc.bytes, &info).ok());
  EXPECT_FALSE(info.is_mesh);
  EXPECT_TRUE(info.order_preserving);
  std::vector<float> out;
  ASSERT_TRUE(DecodePositions(enc.bytes, m.num_vertices, &out).ok());
  EXPECT_LE(MaxAbsError(out, shuffled), MaxQuantisationError(QuantisationRange(shuffled), 14));
}

TEST(Codec, SinglePointAndFlatFramesWork) {
  // Zero range: Draco substitutes a range of 1; the values come back exactly.
  const std::vector<float> one = {0.25f, -1.5f, 3.0f};
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(one, 1, EncodeOptions{}, &enc).ok());
  std::vector<float> out;
  ASSERT_TRUE(DecodePositions(enc.bytes, 1, &out).ok());
  EXPECT_EQ(out, one);
  std::vector<float> flat(300);
  for (int i = 0; i < 100; ++i) flat[3 * i] = float(i) / 100.0f;  // y = z = 0
  ASSERT_TRUE(EncodePositions(flat, 100, EncodeOptions{}, &enc).ok());
  ASSERT_TRUE(DecodePositions(enc.bytes, 100, &out).ok());
  EXPECT_LE(MaxAbsError(out, flat), MaxQuantisationError(QuantisationRange(flat), 14));
}

TEST(Codec, EncoderRejectsBadInput) {
  const TestMesh m = DeformedSphere(8, 8);
  EncodedFrame enc;
  EXPECT_THAT(EncodePositions({}, 0, EncodeOptions{}, &enc), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(EncodePositions(m.xyz, m.num_vertices + 1, EncodeOptions{}, &enc),
              StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(EncodePositions(m.xyz, m.num_vertices, Bits(0), &enc), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(EncodePositions(m.xyz, m.num_vertices, Bits(31), &enc), StatusIs(StatusCode::kInvalidArgument));
  std::vector<float> bad = m.xyz;
  bad[7] = std::nanf("");
  Status st = EncodePositions(bad, m.num_vertices, EncodeOptions{}, &enc);
  EXPECT_THAT(st, StatusIs(StatusCode::kInvalidArgument));
  EXPECT_NE(st.message().find("vertex 2"), std::string::npos) << st.message();
  bad[7] = INFINITY;
  EXPECT_THAT(EncodePositions(bad, m.num_vertices, EncodeOptions{}, &enc), StatusIs(StatusCode::kInvalidArgument));
  std::vector<std::uint32_t> tris = m.triangles;
  tris[4] = m.num_vertices;
  EXPECT_EQ(EncodeMeshEdgebreaker(m.xyz, m.num_vertices, tris, EncodeOptions{}, &enc).code(),
            StatusCode::kInvalidArgument);
  tris.pop_back();
  EXPECT_EQ(EncodeMeshEdgebreaker(m.xyz, m.num_vertices, tris, EncodeOptions{}, &enc).code(),
            StatusCode::kInvalidArgument);
}

TEST(Codec, WrongVertexCountIsAClearError) {
  const TestMesh m = DeformedSphere(10, 12);
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &enc).ok());
  std::vector<float> out;
  Status st = DecodePositions(enc.bytes, m.num_vertices + 1, &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find(std::to_string(m.num_vertices) + " vertices"), std::string::npos) << st.message();
  EXPECT_THAT(DecodePositions(enc.bytes, 0, &out), StatusIs(StatusCode::kInvalidArgument));
}

TEST(Codec, EmptyTruncatedAndGarbageInputAreErrors) {
  const TestMesh m = DeformedSphere(12, 16);
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &enc).ok());
  std::vector<float> out;
  const AddressSpaceCap cap;
  Status st = DecodePositions({}, m.num_vertices, &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("empty"), std::string::npos) << st.message();
  // Every proper prefix is refused.
  for (std::size_t len = 0; len < enc.bytes.size(); ++len) {
    st = DecodePositions(std::span(enc.bytes.data(), len), m.num_vertices, &out);
    EXPECT_FALSE(st.ok()) << "prefix of " << len << " of " << enc.bytes.size() << " bytes decoded";
  }
  const std::string text = "this is not a Draco stream at all, just text";
  st =
      DecodePositions(std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), m.num_vertices, &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("not Draco"), std::string::npos) << st.message();
  // Random garbage, with and without a valid-looking header.
  std::mt19937 rng(99);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::uint8_t> junk(rng() % 400);
    for (auto& b : junk) b = std::uint8_t(rng());
    if (trial % 2 == 0 && junk.size() >= 11) std::copy(enc.bytes.begin(), enc.bytes.begin() + 11, junk.begin());
    st = DecodePositions(junk, m.num_vertices, &out);
    if (st.ok()) {
      EXPECT_EQ(out.size(), std::size_t(m.num_vertices) * 3);  // improbable, but not a crash
    }
  }
}

TEST(Codec, FuzzedByteFlipsNeverCrash) {
  // A few hundred streams with 1-4 random bytes replaced: each decodes to an error or to a frame of the
  // right size with finite values (Draco has no checksum; a flip in the entropy-coded payload can give
  // other valid positions, which the transport's own integrity covers). Under ASan/UBSan this also
  // checks for memory errors.
  const TestMesh m = DeformedSphere(16, 20);
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &enc).ok());
  std::mt19937 rng(2024);
  const AddressSpaceCap cap;
  int errors = 0;
  const int trials = 600;
  std::vector<float> out;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<std::uint8_t> bytes = enc.bytes;
    const int flips = 1 + int(rng() % 4);
    for (int f = 0; f < flips; ++f) {
      // Half the trials aim at the first 64 bytes (headers, attribute descriptions, quantisation params).
      const std::size_t pos = (trial % 2 == 0) ? rng() % std::min<std::size_t>(64, bytes.size()) : rng() % bytes.size();
      bytes[pos] = std::uint8_t(rng());
    }
    const Status st = DecodePositions(bytes, m.num_vertices, &out);
    if (!st.ok()) {
      ++errors;
      EXPECT_FALSE(st.message().empty());
    } else {
      ASSERT_EQ(out.size(), m.xyz.size());
      for (float v : out) ASSERT_TRUE(std::isfinite(v));
    }
  }
  EXPECT_GT(errors, 0);
  std::printf("[ fuzz     ] %d of %d corrupted streams refused, the rest decoded to finite frames\n", errors, trials);
}

TEST(Codec, BoolPositionsAreDataLoss) {
  // Found by fuzz/frame_decode_fuzz.cpp: a 20-point sequential point cloud whose POSITION attribute says
  // DT_BOOL; converting its bytes (a 2 among them) to float read them as C++ bools, which is undefined
  // behaviour (UBSan: "load of value 2, which is not a valid value for type 'const bool'").
  const std::vector<std::uint8_t> bytes = {
      0x44, 0x52, 0x41, 0x43, 0x4f, 0x02, 0x03, 0x00, 0x00, 0x00, 0x00, 0x14, 0x00, 0x00, 0x00, 0x01, 0x01, 0x00, 0x0b,
      0x03, 0x00, 0x01, 0x00, 0x00, 0x02, 0x00, 0x01, 0x01, 0x00, 0x0f, 0x03, 0x35, 0x03, 0x2f, 0xcd, 0x3c, 0x03, 0xbd,
      0x00, 0x8e, 0x70, 0x58, 0x99, 0x19, 0xe9, 0x49, 0x61, 0x75, 0x66, 0xe8, 0x22, 0xb4, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x46, 0x17, 0x65, 0x58, 0x9d, 0x99, 0x98, 0x19, 0x46, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f,
      0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x0f, 0x8f, 0x0f, 0x0f, 0x0f};
  std::vector<float> out;
  EXPECT_THAT(DecodePositions(bytes, 20, &out), StatusIs(StatusCode::kDataLoss, ::testing::HasSubstr("not a number")));
  FrameStreamDecoder dec;
  ASSERT_TRUE(dec.Start(FrameEncoding::kSequentialPointCloud, 20, 0).ok());
  EXPECT_THAT(dec.Decode(bytes, true, 0, &out), StatusIs(StatusCode::kDataLoss, ::testing::HasSubstr("not a number")));
}

TEST(Codec, EdgebreakerReordersAndIsRefusedByDecodePositions) {
  const TestMesh m = DeformedSphere(24, 32);
  EncodedFrame eb, pc;
  ASSERT_TRUE(EncodeMeshEdgebreaker(m.xyz, m.num_vertices, m.triangles, EncodeOptions{}, &eb).ok());
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, EncodeOptions{}, &pc).ok());
  StreamInfo info;
  ASSERT_TRUE(InspectStream(eb.bytes, &info).ok());
  EXPECT_TRUE(info.is_mesh);
  EXPECT_FALSE(info.order_preserving);
  std::vector<float> out;
  Status st = DecodePositions(eb.bytes, m.num_vertices, &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("edgebreaker"), std::string::npos) << st.message();

  std::vector<std::uint32_t> tris;
  ASSERT_TRUE(DecodeMeshUnordered(eb.bytes, &out, &tris).ok());
  ASSERT_EQ(out.size(), m.xyz.size());  // this sphere is manifold: no split vertices
  EXPECT_EQ(tris.size(), m.triangles.size());
  // Same vertices as a set (within the bound), but not in the same slots.
  const double bound = MaxQuantisationError(QuantisationRange(m.xyz), 14);
  std::size_t moved = 0;
  for (std::uint32_t i = 0; i < m.num_vertices; ++i) {
    double d = 0;
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(double(out[3 * i + k]) - m.xyz[3 * i + k]));
    if (d > bound) ++moved;
  }
  EXPECT_GT(moved, m.num_vertices / 2) << "edgebreaker kept the order?";
  auto sorted = [](const std::vector<float>& v) {
    std::vector<std::array<float, 3>> p(v.size() / 3);
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
    std::sort(p.begin(), p.end());
    return p;
  };
  // Match every decoded vertex to its nearest input vertex: all within the bound.
  const auto in = sorted(m.xyz);
  for (const auto& q : sorted(out)) {
    double best = 1e9;
    for (const auto& p : in)
      best = std::min(best, std::max({std::abs(double(p[0]) - q[0]), std::abs(double(p[1]) - q[1]),
                                      std::abs(double(p[2]) - q[2])}));
    ASSERT_LE(best, bound);
  }
  // The point-cloud stream decodes through DecodeMeshUnordered too (no triangles).
  ASSERT_TRUE(DecodeMeshUnordered(pc.bytes, &out, &tris).ok());
  EXPECT_TRUE(tris.empty());
  EXPECT_EQ(out.size(), m.xyz.size());
}

// Documents an observation the header comment cites (not a property the service relies on): the
// edgebreaker permutation depends on the connectivity (and speed options) only, not on the positions.
TEST(Codec, EdgebreakerOrderDependsOnlyOnConnectivity) {
  auto permutation = [](const TestMesh& m) {
    EncodedFrame eb;
    EXPECT_TRUE(EncodeMeshEdgebreaker(m.xyz, m.num_vertices, m.triangles, EncodeOptions{}, &eb).ok());
    std::vector<float> out;
    std::vector<std::uint32_t> tris;
    EXPECT_TRUE(DecodeMeshUnordered(eb.bytes, &out, &tris).ok());
    const double bound = MaxQuantisationError(QuantisationRange(m.xyz), 14);
    std::vector<long> perm(out.size() / 3, -1);
    for (std::size_t i = 0; i < perm.size(); ++i) {
      double best = 1e9;
      for (std::uint32_t j = 0; j < m.num_vertices; ++j) {
        const double d =
            std::max({std::abs(double(out[3 * i]) - m.xyz[3 * j]), std::abs(double(out[3 * i + 1]) - m.xyz[3 * j + 1]),
                      std::abs(double(out[3 * i + 2]) - m.xyz[3 * j + 2])});
        if (d < best) best = d, perm[i] = j;
      }
      EXPECT_LE(best, bound);
    }
    return perm;
  };
  const auto p0 = permutation(DeformedSphere(14, 18, 0.0f));
  const auto p1 = permutation(DeformedSphere(14, 18, 2.0f));  // same connectivity, other positions
  EXPECT_EQ(p0, p1);
}

TEST(Codec, StatusToString) {
  EXPECT_EQ(Status::Ok().ToString(), "OK");
  EXPECT_EQ(Status(StatusCode::kDataLoss, "x").ToString(), "DATA_LOSS: x");
  EXPECT_EQ(int(StatusCode::kInvalidArgument), 3);  // gRPC's numbers
  EXPECT_EQ(int(StatusCode::kDataLoss), 15);
}

// ----- golden files ---------------------------------------------------------------------------------

std::filesystem::path GoldenPath(const std::string& name) {
  return std::filesystem::path(ESSGRAPH_CODEC_GOLDEN_DIR) / name;
}

// Compares `enc` with the golden file `name` byte for byte (or writes it when regenerating) and returns
// the stored bytes for a decoder-compatibility check; empty when regenerating or missing.
std::vector<std::uint8_t> CompareGolden(const std::string& name, const EncodedFrame& enc) {
  return testing::CompareGoldenBytes(GoldenPath(name), enc.bytes);
}

void CheckGolden(const std::string& name, const EncodedFrame& enc) {
  const std::vector<std::uint8_t> golden = CompareGolden(name, enc);
  if (golden.empty()) return;
  // The stored bytes decode to the golden frame within the bound (decoder compatibility).
  const std::vector<float> frame = GoldenFrame();
  std::vector<float> out;
  const Status st = DecodePositions(golden, std::uint32_t(frame.size() / 3), &out);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const int bits = name.find("q11") != std::string::npos ? 11 : 14;
  EXPECT_LE(MaxAbsError(out, frame), MaxQuantisationError(QuantisationRange(frame), bits));
}

TEST(CodecGolden, SequentialPointCloud14Bits) {
  const std::vector<float> frame = GoldenFrame();
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(frame, std::uint32_t(frame.size() / 3), Bits(14), &enc).ok());
  CheckGolden("frame20_q14.drc", enc);
}

TEST(CodecGolden, SequentialPointCloud11Bits) {
  const std::vector<float> frame = GoldenFrame();
  EncodedFrame enc;
  ASSERT_TRUE(EncodePositions(frame, std::uint32_t(frame.size() / 3), Bits(11), &enc).ok());
  CheckGolden("frame20_q11.drc", enc);
}

// ----- temporal grid -------------------------------------------------------------------------------

// Frame t of a moving, deforming sphere: translated along z by `speed` m per frame (a walk in clip
// coordinates) and breathing with the phase, so deltas are small but not zero.
std::vector<float> MovingSphere(int t, double speed = 0.02) {
  TestMesh m = DeformedSphere(24, 32, 0.05f * float(t));
  for (std::size_t i = 2; i < m.xyz.size(); i += 3) m.xyz[i] += float(speed * t);
  return m.xyz;
}
constexpr std::uint32_t kSphereVertices = 2 + 23 * 32;

std::vector<std::int32_t> Quantised(const std::vector<float>& xyz, double step) {
  std::vector<std::int32_t> q;
  EXPECT_TRUE(QuantiseToGrid(xyz, step, &q).ok());
  return q;
}

TEST(CodecTemporalGrid, QuantisationErrorIsAtMostHalfAStep) {
  const std::vector<float> xyz = MovingSphere(3);
  const double range = QuantisationRange(xyz);
  for (int bits : {8, 11, 12, 14, 16, 20}) {
    SCOPED_TRACE("bits " + std::to_string(bits));
    const double step = GridStep(range, bits);
    EXPECT_DOUBLE_EQ(step, range / std::pow(2.0, bits));
    std::vector<float> back;
    DequantiseGrid(Quantised(xyz, step), step, &back);
    ASSERT_EQ(back.size(), xyz.size());
    double worst = 0, allowed = 0;
    for (std::size_t i = 0; i < xyz.size(); ++i) {
      worst = std::max(worst, std::abs(double(back[i]) - xyz[i]) - 0.5 * step);
      allowed = std::max(allowed, std::abs(double(xyz[i])) * 0x1p-24);  // float32 rounding of q * step
    }
    EXPECT_LE(worst, allowed);
  }
  EXPECT_EQ(GridStep(0, 14), 0.0);
}

TEST(CodecTemporalGrid, KeyframeAndDeltasRoundTripBitExactOnTheGrid) {
  const double step = GridStep(2.0, 14);
  std::vector<std::vector<std::int32_t>> q;
  for (int t = 0; t < 4; ++t) q.push_back(Quantised(MovingSphere(t), step));
  EncodedFrame enc;
  ASSERT_TRUE(EncodeKeyframe(q[0], kSphereVertices, {}, &enc).ok());
  StreamInfo info;
  ASSERT_TRUE(InspectStream(enc.bytes, &info).ok());
  EXPECT_TRUE(info.order_preserving);
  EXPECT_EQ(info.num_points, kSphereVertices);
  std::vector<std::int32_t> key;
  ASSERT_TRUE(DecodeKeyframe(enc.bytes, kSphereVertices, &key).ok());
  EXPECT_EQ(key, q[0]);
  // First order from one predecessor, then either order from two.
  int order = 0;
  ASSERT_TRUE(EncodeDelta(q[1], q[0], {}, kSphereVertices, {}, &enc, &order).ok());
  EXPECT_EQ(order, 1);
  std::vector<std::int32_t> d1;
  ASSERT_TRUE(DecodeDelta(enc.bytes, kSphereVertices, 1, q[0], {}, &d1).ok());
  EXPECT_EQ(d1, q[1]);
  for (int t = 2; t < 4; ++t) {
    ASSERT_TRUE(EncodeDelta(q[t], q[t - 1], q[t - 2], kSphereVertices, {}, &enc, &order).ok());
    ASSERT_TRUE(order == 1 || order == 2);
    std::vector<std::int32_t> d;
    ASSERT_TRUE(DecodeDelta(enc.bytes, kSphereVertices, order, q[t - 1], q[t - 2], &d).ok());
    EXPECT_EQ(d, q[t]) << "frame " << t;
  }
  // Deterministic: the same grids give the same bytes.
  EncodedFrame again;
  int order2 = 0;
  ASSERT_TRUE(EncodeDelta(q[3], q[2], q[1], kSphereVertices, {}, &again, &order2).ok());
  EXPECT_EQ(again.bytes, enc.bytes);
  EXPECT_EQ(order2, order);
}

TEST(CodecTemporalGrid, SecondOrderIsChosenOnlyWhenItIsSmaller) {
  // Rigid motion at constant velocity: the second-order residual is exactly zero.
  std::vector<std::vector<std::int32_t>> q(3, std::vector<std::int32_t>(300));
  for (int t = 0; t < 3; ++t)
    for (int i = 0; i < 300; ++i) q[t][i] = (i * 7919) % 5000 - 2500 + 37 * t * (1 + i % 3);
  EncodedFrame first, chosen;
  int order = 0;
  ASSERT_TRUE(EncodeDelta(q[2], q[1], {}, 100, {}, &first, &order).ok());
  ASSERT_TRUE(EncodeDelta(q[2], q[1], q[0], 100, {}, &chosen, &order).ok());
  EXPECT_EQ(order, 2);
  EXPECT_LT(chosen.bytes.size(), first.bytes.size());
  // A still frame: the first-order residual is zero, the second-order one is not.
  ASSERT_TRUE(EncodeDelta(q[1], q[1], q[0], 100, {}, &chosen, &order).ok());
  EXPECT_EQ(order, 1);
  std::vector<std::int32_t> d;
  ASSERT_TRUE(DecodeDelta(chosen.bytes, 100, 1, q[1], {}, &d).ok());
  EXPECT_EQ(d, q[1]);
}

TEST(CodecTemporalGrid, DeltaChainEqualsIndependentlyQuantisedFrames) {
  // 90 frames as a stream would send them (keyframe every 30): what the receiver holds after each frame is
  // exactly the grid of that frame quantised on its own, so nothing drifts, and deltas are much smaller
  // than keyframes.
  const int frames = 90;
  const double step = GridStep(QuantisationRange(MovingSphere(0)), 14);
  FrameStreamDecoder dec;
  ASSERT_TRUE(dec.Start(FrameEncoding::kTemporalGrid, kSphereVertices, step).ok());
  std::vector<std::int32_t> prev1, prev2;
  std::size_t key_bytes = 0, delta_bytes = 0;
  int keys = 0, second_order = 0;
  bool prev_key = false;
  std::vector<float> out;
  for (int t = 0; t < frames; ++t) {
    const std::vector<float> xyz = MovingSphere(t);
    const std::vector<std::int32_t> q = Quantised(xyz, step);
    const bool key = t % 30 == 0;
    EncodedFrame enc;
    int order = 0;
    if (key) {
      ASSERT_TRUE(EncodeKeyframe(q, kSphereVertices, {}, &enc).ok());
      key_bytes += enc.bytes.size();
      ++keys;
    } else {
      const bool second = t >= 2 && !prev_key;
      ASSERT_TRUE(EncodeDelta(q, prev1, second ? std::span<const std::int32_t>(prev2) : std::span<const std::int32_t>(),
                              kSphereVertices, {}, &enc, &order)
                      .ok());
      delta_bytes += enc.bytes.size();
      second_order += order == 2;
    }
    const Status st = dec.Decode(enc.bytes, key, std::uint32_t(order), &out);
    ASSERT_TRUE(st.ok()) << "frame " << t << ": " << st.ToString();
    ASSERT_TRUE(std::equal(q.begin(), q.end(), dec.grid().begin(), dec.grid().end())) << "frame " << t;
    for (std::size_t i = 0; i < xyz.size(); ++i)
      ASSERT_LE(std::abs(double(out[i]) - xyz[i]), 0.5 * step + 1e-6) << "frame " << t << " value " << i;
    EXPECT_EQ(dec.ErrorBound(14), 0.5 * step);
    prev2 = prev1;
    prev1 = q;
    prev_key = key;
  }
  const double key_mean = double(key_bytes) / keys, delta_mean = double(delta_bytes) / (frames - keys);
  std::printf("[ grid     ] keyframe %.0f bytes, delta %.0f bytes (%d of %d second order), raw %u bytes\n", key_mean,
              delta_mean, second_order, frames - keys, kSphereVertices * 12);
  EXPECT_LT(delta_mean * 1.5, key_mean);
  EXPECT_GT(second_order, 0);
}

TEST(CodecTemporalGrid, EncoderRejectsBadInput) {
  const std::vector<std::int32_t> q(30, 5);
  EncodedFrame enc;
  int order = 0;
  EXPECT_THAT(EncodeKeyframe({}, 0, {}, &enc), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(EncodeKeyframe(q, 11, {}, &enc), StatusIs(StatusCode::kInvalidArgument));
  std::vector<std::int32_t> big = q;
  big[13] = kMaxGridValue + 1;
  Status st = EncodeKeyframe(big, 10, {}, &enc);
  EXPECT_THAT(st, StatusIs(StatusCode::kInvalidArgument));
  EXPECT_NE(st.message().find("vertex 4"), std::string::npos) << st.message();
  EXPECT_THAT(EncodeDelta(q, big, {}, 10, {}, &enc, &order), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(EncodeDelta(q, std::span(q).first(27), {}, 10, {}, &enc, &order), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(EncodeDelta(q, q, std::span(q).first(3), 10, {}, &enc, &order), StatusIs(StatusCode::kInvalidArgument));
  EncodeOptions fast;
  fast.encoding_speed = 11;
  EXPECT_THAT(EncodeKeyframe(q, 10, fast, &enc), StatusIs(StatusCode::kInvalidArgument));
  // Quantisation: no grid, non-finite coordinates, coordinates beyond the int32 grid.
  std::vector<std::int32_t> out;
  const std::vector<float> xyz = {0.5f, 1.0f, -2.0f};
  EXPECT_THAT(QuantiseToGrid(xyz, 0.0, &out), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(QuantiseToGrid(xyz, std::nan(""), &out), StatusIs(StatusCode::kInvalidArgument));
  EXPECT_THAT(QuantiseToGrid(std::vector<float>{0, std::nanf(""), 0}, 0.001, &out),
              StatusIs(StatusCode::kInvalidArgument));
  st = QuantiseToGrid(xyz, 1e-9, &out);  // 2 m / 1 nm = 2e9 > 2^28
  EXPECT_THAT(st, StatusIs(StatusCode::kInvalidArgument));
  EXPECT_NE(st.message().find("beyond the grid"), std::string::npos) << st.message();
  ASSERT_TRUE(QuantiseToGrid(xyz, 0.25, &out).ok());
  EXPECT_EQ(out, (std::vector<std::int32_t>{2, 4, -8}));
}

TEST(CodecTemporalGrid, CorruptTruncatedAndMismatchedBytesAreDataLoss) {
  const double step = GridStep(2.0, 14);
  const std::vector<std::int32_t> q0 = Quantised(MovingSphere(0), step), q1 = Quantised(MovingSphere(1), step);
  EncodedFrame key, delta;
  int order = 0;
  ASSERT_TRUE(EncodeKeyframe(q0, kSphereVertices, {}, &key).ok());
  ASSERT_TRUE(EncodeDelta(q1, q0, {}, kSphereVertices, {}, &delta, &order).ok());
  std::vector<std::int32_t> out;
  const AddressSpaceCap cap;
  EXPECT_THAT(DecodeKeyframe({}, kSphereVertices, &out), StatusIs(StatusCode::kDataLoss));
  for (std::size_t len = 0; len < key.bytes.size(); ++len)
    EXPECT_FALSE(DecodeKeyframe(std::span(key.bytes.data(), len), kSphereVertices, &out).ok()) << "prefix " << len;
  for (std::size_t len = 0; len < delta.bytes.size(); ++len)
    EXPECT_FALSE(DecodeDelta(std::span(delta.bytes.data(), len), kSphereVertices, 1, q0, {}, &out).ok())
        << "prefix " << len;
  // A count other than the topology's is refused from the header, before Draco allocates.
  Status st = DecodeKeyframe(key.bytes, kSphereVertices + 1, &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find(std::to_string(kSphereVertices) + " vertices"), std::string::npos) << st.message();
  EXPECT_EQ(DecodeDelta(delta.bytes, kSphereVertices - 1, 1, std::span(q0).first(q0.size() - 3), {}, &out).code(),
            StatusCode::kDataLoss);
  // Bad order, missing predecessors.
  EXPECT_THAT(DecodeDelta(delta.bytes, kSphereVertices, 3, q0, q0, &out), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(DecodeDelta(delta.bytes, kSphereVertices, 0, q0, q0, &out), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(DecodeDelta(delta.bytes, kSphereVertices, 2, q0, {}, &out), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(DecodeDelta(delta.bytes, kSphereVertices, 1, {}, {}, &out), StatusIs(StatusCode::kDataLoss));
  // A float point cloud is not a grid frame, a grid frame is not float positions, a mesh is neither.
  const TestMesh m = DeformedSphere(24, 32);
  EncodedFrame floats, mesh;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, {}, &floats).ok());
  ASSERT_TRUE(EncodeMeshEdgebreaker(m.xyz, m.num_vertices, m.triangles, {}, &mesh).ok());
  st = DecodeKeyframe(floats.bytes, m.num_vertices, &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("not a grid frame"), std::string::npos) << st.message();
  EXPECT_THAT(DecodeKeyframe(mesh.bytes, m.num_vertices, &out), StatusIs(StatusCode::kDataLoss));
  std::vector<float> xyz;
  st = DecodePositions(key.bytes, kSphereVertices, &xyz);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("POSITION"), std::string::npos) << st.message();
  // A delta that reconstructs beyond the grid (a corrupt stream or wrong predecessors) is refused, not
  // wrapped around.
  std::vector<std::int32_t> edge(q0.size(), kMaxGridValue);
  EncodedFrame far;
  ASSERT_TRUE(EncodeKeyframe(edge, kSphereVertices, {}, &far).ok());
  st = DecodeDelta(far.bytes, kSphereVertices, 2, edge, std::vector<std::int32_t>(q0.size(), -kMaxGridValue), &out);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("beyond the grid"), std::string::npos) << st.message();
  // Random garbage, with and without a valid-looking header.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::uint8_t> junk(rng() % 400);
    for (auto& b : junk) b = std::uint8_t(rng());
    if (trial % 2 == 0 && junk.size() >= 15) std::copy(key.bytes.begin(), key.bytes.begin() + 15, junk.begin());
    if (DecodeKeyframe(junk, kSphereVertices, &out).ok()) {
      EXPECT_EQ(out.size(), q0.size());  // improbable, but not a crash
    }
  }
}

TEST(CodecTemporalGrid, FuzzedByteFlipsNeverCrash) {
  const double step = GridStep(2.0, 14);
  const std::vector<std::int32_t> q0 = Quantised(MovingSphere(0), step), q1 = Quantised(MovingSphere(1), step),
                                  q2 = Quantised(MovingSphere(2), step);
  EncodedFrame key, delta;
  int order = 0;
  ASSERT_TRUE(EncodeKeyframe(q0, kSphereVertices, {}, &key).ok());
  ASSERT_TRUE(EncodeDelta(q2, q1, q0, kSphereVertices, {}, &delta, &order).ok());
  std::mt19937 rng(4242);
  const AddressSpaceCap cap;
  int errors = 0;
  const int trials = 600;
  std::vector<std::int32_t> out;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<std::uint8_t> bytes = trial % 2 ? key.bytes : delta.bytes;
    const int flips = 1 + int(rng() % 4);
    for (int f = 0; f < flips; ++f) {
      const std::size_t pos = (trial % 4 < 2) ? rng() % std::min<std::size_t>(64, bytes.size()) : rng() % bytes.size();
      bytes[pos] = std::uint8_t(rng());
    }
    const Status st = trial % 2 ? DecodeKeyframe(bytes, kSphereVertices, &out)
                                : DecodeDelta(bytes, kSphereVertices, order, q1, q0, &out);
    if (!st.ok()) {
      ++errors;
      EXPECT_FALSE(st.message().empty());
    } else {
      ASSERT_EQ(out.size(), q0.size());
      for (std::int32_t v : out) ASSERT_LE(std::abs(v), kMaxGridValue);
    }
  }
  EXPECT_GT(errors, 0);
  std::printf("[ fuzz     ] %d of %d corrupted grid frames refused, the rest decoded within the grid\n", errors,
              trials);
}

TEST(CodecTemporalGrid, StreamDecoderNeedsAKeyframeFirst) {
  const double step = GridStep(2.0, 14);
  const std::vector<std::int32_t> q0 = Quantised(MovingSphere(0), step), q1 = Quantised(MovingSphere(1), step),
                                  q2 = Quantised(MovingSphere(2), step);
  EncodedFrame key, d1, d2;
  int order = 0;
  ASSERT_TRUE(EncodeKeyframe(q0, kSphereVertices, {}, &key).ok());
  ASSERT_TRUE(EncodeDelta(q1, q0, {}, kSphereVertices, {}, &d1, &order).ok());
  // A second-order delta, forced, to check the decoder's bookkeeping of two predecessors.
  std::vector<std::int32_t> r(q0.size());
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = q2[i] - 2 * q1[i] + q0[i];
  ASSERT_TRUE(EncodeKeyframe(r, kSphereVertices, {}, &d2).ok());

  FrameStreamDecoder dec;
  std::vector<float> xyz;
  EXPECT_EQ(dec.Decode(key.bytes, true, 0, &xyz).code(), StatusCode::kInvalidArgument);  // not started
  ASSERT_TRUE(dec.Start(FrameEncoding::kTemporalGrid, kSphereVertices, step).ok());
  Status st = dec.Decode(d1.bytes, false, 1, &xyz);
  EXPECT_THAT(st, StatusIs(StatusCode::kDataLoss));
  EXPECT_NE(st.message().find("before any keyframe"), std::string::npos) << st.message();
  ASSERT_TRUE(dec.Decode(key.bytes, true, 0, &xyz).ok());
  EXPECT_EQ(dec.Decode(d2.bytes, false, 2, &xyz).code(), StatusCode::kDataLoss);  // only one frame behind
  // The failed delta broke the chain: deltas are refused until the next keyframe.
  EXPECT_THAT(dec.Decode(d1.bytes, false, 1, &xyz), StatusIs(StatusCode::kDataLoss));
  ASSERT_TRUE(dec.Decode(key.bytes, true, 0, &xyz).ok());
  ASSERT_TRUE(dec.Decode(d1.bytes, false, 0, &xyz).ok());  // 0: first order
  EXPECT_TRUE(std::equal(q1.begin(), q1.end(), dec.grid().begin(), dec.grid().end()));
  EXPECT_THAT(dec.Decode(d1.bytes, false, 7, &xyz), StatusIs(StatusCode::kDataLoss));
  ASSERT_TRUE(dec.Decode(key.bytes, true, 0, &xyz).ok());
  ASSERT_TRUE(dec.Decode(d1.bytes, false, 1, &xyz).ok());
  ASSERT_TRUE(dec.Decode(d2.bytes, false, 2, &xyz).ok());
  EXPECT_TRUE(std::equal(q2.begin(), q2.end(), dec.grid().begin(), dec.grid().end()));
  // A wrong count is DATA_LOSS too, and resets the chain.
  FrameStreamDecoder wrong;
  ASSERT_TRUE(wrong.Start(FrameEncoding::kTemporalGrid, kSphereVertices + 1, step).ok());
  EXPECT_THAT(wrong.Decode(key.bytes, true, 0, &xyz), StatusIs(StatusCode::kDataLoss));
  // What a header can announce: no grid step, edgebreaker, an unknown encoding, no vertices.
  EXPECT_THAT(dec.Start(FrameEncoding::kTemporalGrid, kSphereVertices, 0.0), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(dec.Start(FrameEncoding::kTemporalGrid, kSphereVertices, INFINITY), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(dec.Start(FrameEncoding::kEdgebreaker, kSphereVertices, 0.0), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(dec.Start(FrameEncoding(9), kSphereVertices, 0.0), StatusIs(StatusCode::kDataLoss));
  EXPECT_THAT(dec.Start(FrameEncoding::kTemporalGrid, 0, step), StatusIs(StatusCode::kInvalidArgument));
  // The sequential encoding through the same decoder: flags ignored, every frame stands alone.
  const TestMesh m = DeformedSphere(24, 32);
  EncodedFrame floats;
  ASSERT_TRUE(EncodePositions(m.xyz, m.num_vertices, {}, &floats).ok());
  ASSERT_TRUE(dec.Start(FrameEncoding::kSequentialPointCloud, m.num_vertices, 0.0).ok());
  ASSERT_TRUE(dec.Decode(floats.bytes, false, 5, &xyz).ok());
  EXPECT_TRUE(dec.grid().empty());
  EXPECT_LE(MaxAbsError(xyz, m.xyz), dec.ErrorBound(14));
  EXPECT_EQ(dec.Decode(key.bytes, true, 0, &xyz).code(), StatusCode::kDataLoss);  // a grid frame
}

// Golden: GoldenFrame and two later frames (every vertex moved by whole 1/64 m steps) on a grid of
// 1/1024 m, so quantisation is exact on every platform and the bytes depend on Draco alone.
std::vector<std::int32_t> GoldenGrid(int t) {
  std::vector<float> xyz = GoldenFrame();
  for (std::size_t i = 0; i < xyz.size(); ++i) xyz[i] += float(t * (1 + int(i % 3)) * ((i / 3) % 2 ? 1 : 2)) / 64.0f;
  std::vector<std::int32_t> q;
  EXPECT_TRUE(QuantiseToGrid(xyz, 1.0 / 1024, &q).ok());
  return q;
}

TEST(CodecGolden, TemporalGridKeyframeAndDeltas) {
  const std::vector<std::int32_t> q0 = GoldenGrid(0), q1 = GoldenGrid(1), q2 = GoldenGrid(2);
  const std::uint32_t n = std::uint32_t(q0.size() / 3);
  EncodedFrame key, d1, d2;
  int order1 = 0, order2 = 0;
  ASSERT_TRUE(EncodeKeyframe(q0, n, {}, &key).ok());
  ASSERT_TRUE(EncodeDelta(q1, q0, {}, n, {}, &d1, &order1).ok());
  ASSERT_TRUE(EncodeDelta(q2, q1, q0, n, {}, &d2, &order2).ok());
  EXPECT_EQ(order2, 2);  // constant velocity: the second-order residual is zero
  const std::vector<std::uint8_t> gk = CompareGolden("grid20_key.drc", key),
                                  g1 = CompareGolden("grid20_delta1.drc", d1),
                                  g2 = CompareGolden("grid20_delta2.drc", d2);
  if (gk.empty() || g1.empty() || g2.empty()) return;  // regenerating
  // The stored bytes decode, as a stream, to exactly the three grids.
  FrameStreamDecoder dec;
  ASSERT_TRUE(dec.Start(FrameEncoding::kTemporalGrid, n, 1.0 / 1024).ok());
  std::vector<float> xyz;
  ASSERT_TRUE(dec.Decode(gk, true, 0, &xyz).ok());
  EXPECT_TRUE(std::equal(q0.begin(), q0.end(), dec.grid().begin(), dec.grid().end()));
  ASSERT_TRUE(dec.Decode(g1, false, 1, &xyz).ok());
  EXPECT_TRUE(std::equal(q1.begin(), q1.end(), dec.grid().begin(), dec.grid().end()));
  ASSERT_TRUE(dec.Decode(g2, false, 2, &xyz).ok());
  EXPECT_TRUE(std::equal(q2.begin(), q2.end(), dec.grid().begin(), dec.grid().end()));
}

}  // namespace
}  // namespace essgraph::codec
