// Hostile files: each test is the reproducer of one defect that a fuzzer or an attacker found in the
// readers (declared counts trusted, text that crashed, binary files whose checksums were made valid, JSON
// numbers out of range, messages with raw bytes). Every one must end in a Status, fast and without
// allocating what the file only declares.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "essgraph/constraint_json/constraint_json.h"
#include "essgraph/data/bvh.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/util/file_util.h"
#include "status_matchers.h"
#include "test_data.h"
#include "tiny_graph.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

fs::path Write(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

const std::string kTetObj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

/// A valid one-clip dataset: a tetrahedron, two frames.
Dataset Tetrahedron() {
  Dataset ds;
  ds.name = "tet";
  ds.topology.num_vertices = 4;
  ds.topology.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  Clip c;
  c.name = "c";
  c.labels = {"c"};
  c.num_vertices = 4;
  c.num_frames = 2;
  c.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0.5f, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  ds.clips.push_back(c);
  return ds;
}

// --- chunk files whose checksums are made valid again after an edit (what a fuzzer with a fixing mode does)

template <class T>
T GetLe(const std::vector<std::uint8_t>& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof v);
  return v;
}
template <class T>
void PutLe(std::vector<std::uint8_t>& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);
}

/// Rewrites payload size and both hashes of a chunk file (layout: core/src/util/chunk_file.h).
void Reseal(std::vector<std::uint8_t>& f) {
  PutLe<std::uint64_t>(f, 16, f.size() - 40);
  PutLe<std::uint64_t>(f, 24, Hash64(f.data() + 40, f.size() - 40));
  PutLe<std::uint64_t>(f, 32, Hash64(f.data(), 32));
}

/// The file with its first chunk's bytes (META in .esd and .esg) replaced by `text`, resealed.
std::vector<std::uint8_t> WithFirstChunk(const std::vector<std::uint8_t>& f, const std::string& text) {
  const std::size_t rest = 56 + ((GetLe<std::uint64_t>(f, 48) + 7) & ~std::uint64_t{7});
  std::vector<std::uint8_t> out(56 + ((text.size() + 7) & ~std::size_t{7}) + (f.size() - rest), 0);
  std::memcpy(out.data(), f.data(), 56);
  PutLe<std::uint64_t>(out, 48, text.size());
  std::memcpy(out.data() + 56, text.data(), text.size());
  std::memcpy(out.data() + out.size() - (f.size() - rest), f.data() + rest, f.size() - rest);
  Reseal(out);
  return out;
}

std::string FirstChunkText(const std::vector<std::uint8_t>& f) {
  return std::string(f.begin() + 56, f.begin() + 56 + GetLe<std::uint64_t>(f, 48));
}

std::string Replaced(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

/// Both readers of .esd (the in-place fast path and the buffered decoder) refuse the bytes with DATA_LOSS.
void ExpectEsdRefused(const std::vector<std::uint8_t>& bytes, const std::string& why) {
  const fs::path p = testing::ScratchDir() / "hostile.esd";
  ASSERT_TRUE(AtomicWriteFile(p, bytes).ok());
  EXPECT_THAT(ReadDatasetFile(p), StatusIs(StatusCode::kDataLoss, HasSubstr(why)));
  EXPECT_THAT(DecodeDataset(bytes, "hostile.esd"), StatusIs(StatusCode::kDataLoss, HasSubstr(why)));
}

TEST(HostileMesh, OffDeclaring1e11VerticesIsRefusedBeforeAllocating) {
  const fs::path p = Write(testing::ScratchDir() / "huge.off", "OFF\n100000000000 1 0\n0 0 0\n3 0 0 0\n");
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("exceed the limit")));
}

TEST(HostileMesh, OffCountsMustFitInTheFile) {
  // 107 bytes declaring 9 million vertices (under the limit): used to allocate 108 MB (1.26 GB at 1e8).
  std::string text = "OFF\n9000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  text += "#" + std::string(107 - text.size() - 2, 'x') + "\n";
  ASSERT_EQ(text.size(), 107u);
  const fs::path p = Write(testing::ScratchDir() / "short.off", text);
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("bytes after the header")));
  // A face line declaring more indices than it has characters.
  const fs::path f = Write(testing::ScratchDir() / "face.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n999999999999 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(f), StatusIs(StatusCode::kInvalidArgument, HasSubstr("face.off:6")));
}

TEST(HostileMesh, PlyElementCountsAreBoundedByLimitAndFileSize) {
  const std::string props = "property float x\nproperty float y\nproperty float z\n";
  const fs::path dir = testing::ScratchDir();
  const fs::path huge = Write(
      dir / "huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n" + props + "end_header\n");
  EXPECT_THAT(ReadMeshFile(huge), StatusIs(StatusCode::kInvalidArgument, HasSubstr("exceed the limit")));
  const fs::path big = Write(dir / "big.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + props +
                                                  "element face 9000000\nproperty list uchar int vertex_indices\n"
                                                  "end_header\n" +
                                                  std::string(36 + 13, '\0'));
  EXPECT_THAT(ReadMeshFile(big), StatusIs(StatusCode::kInvalidArgument, HasSubstr("do not fit")));
}

TEST(HostileMesh, PlyFormatWithoutVersionIsRefusedNotLoopedOn) {
  const fs::path p = Write(testing::ScratchDir() / "nover.ply",
                           "ply\nformat ascii\nelement vertex 3\nproperty float x\nproperty float y\nproperty float "
                           "z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 "
                           "0\n3 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("nover.ply:2")));
  // The same file with its version is a valid mesh.
  const fs::path ok =
      Write(testing::ScratchDir() / "ver.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float "
            "z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 "
            "0\n3 0 1 2\n");
  const auto m = ReadMeshFile(ok);
  ASSERT_THAT(m, IsOk());
  EXPECT_EQ(m->positions.rows(), 3);
}

TEST(HostileMesh, PlyHeaderWithControlBytesIsRefusedNotLoopedOn) {
  // Found by fuzz/mesh_reader_fuzz.cpp: NUL bytes and a form feed inside the element line made OpenMesh's
  // PLY reader loop forever (writing errors into the captured stream until memory ran out).
  const std::string nul(
      "ply\nformat ascii 1.0\nelement ve\0\0\0\0\x01\0`\xd0\0\x0cX\x16\0\0\0\0\0\0rtex 3\n"
      "property float xWUUUUU\nend_header\n0 0 0\n1 2\n",
      100);
  const fs::path p = Write(testing::ScratchDir() / "nul.ply", nul);
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("nul.ply:3")));
  const fs::path ff = Write(testing::ScratchDir() / "ff.ply",
                            "ply\nformat ascii 1.0\nelement vertex\f3\nproperty float x\nend_header\n0\n1\n2\n");
  EXPECT_THAT(ReadMeshFile(ff), StatusIs(StatusCode::kInvalidArgument, HasSubstr("control byte")));
}

TEST(HostileMesh, PlyAsciiListCountsMustBeBackedByTheFile) {
  // Found by fuzz/mesh_reader_fuzz.cpp (10-minute run): a vertex line one value short, so that OpenMesh's
  // word stream takes "3" as a coordinate and 0444444444444 as the face's vertex count: a 1 GB allocation.
  const std::string header =
      "ply\nformat ascii 1.0\n\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const fs::path p = Write(testing::ScratchDir() / "count.ply", header + "0 0 0\n1 0 0\n0 10\n3 0444444444444 1 2\n");
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("count.ply:14")));
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("0444444444444")));
  // A count that is not a number, and a body that ends early.
  const fs::path q = Write(testing::ScratchDir() / "word.ply", header + "0 0 0\n1 0 0\n0 1 0\nthree 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(q), StatusIs(StatusCode::kInvalidArgument, HasSubstr("'three'")));
  const fs::path r = Write(testing::ScratchDir() / "short.ply", header + "0 0 0\n1 0 0\n0 1 0\n");
  EXPECT_THAT(ReadMeshFile(r), StatusIs(StatusCode::kInvalidArgument, HasSubstr("ends inside element 'face'")));
  // Found by the same harness: "0-1" in a vertex line, which stream extraction reads as two integers.
  const std::string int_header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty int32 z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const fs::path dash = Write(testing::ScratchDir() / "dash.ply", int_header + "0 0 0-1\n0 1 0\n1 1 0\n3 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(dash), StatusIs(StatusCode::kInvalidArgument, HasSubstr("'0-1'")));
  // A value of the wrong kind, a count beyond its type, and nan where stream extraction stops.
  const fs::path real = Write(testing::ScratchDir() / "real.ply", header + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n");
  EXPECT_THAT(ReadMeshFile(real), StatusIs(StatusCode::kInvalidArgument, HasSubstr("'1.5'")));
  std::string many = header + "0 0 0\n1 0 0\n0 1 0\n256";
  for (int i = 0; i < 256; ++i) many += " 0";
  const fs::path big = Write(testing::ScratchDir() / "uchar.ply", many + "\n");
  EXPECT_THAT(ReadMeshFile(big), StatusIs(StatusCode::kInvalidArgument, HasSubstr("'256'")));
  const fs::path nan = Write(testing::ScratchDir() / "nan.ply", header + "0 nan 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(nan), StatusIs(StatusCode::kInvalidArgument, HasSubstr("'nan'")));
  // The well-formed file reads.
  const fs::path ok = Write(testing::ScratchDir() / "fine.ply", header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ASSERT_THAT(ReadMeshFile(ok), IsOk());
}

TEST(HostileMesh, Utf8BomDoesNotDropTheFirstObjVertex) {
  const fs::path p = Write(testing::ScratchDir() / "bom.obj", "\xEF\xBB\xBF" + kTetObj);
  const auto m = ReadMeshFile(p);
  ASSERT_THAT(m, IsOk());
  EXPECT_EQ(m->positions.rows(), 4);
  const fs::path off =
      Write(testing::ScratchDir() / "bom.off", "\xEF\xBB\xBFOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(off), IsOk());
}

TEST(HostileMesh, CoordinatesMustBeFiniteAsFloats) {
  const fs::path p = Write(testing::ScratchDir() / "big.obj", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_THAT(ReadMeshFile(p), StatusIs(StatusCode::kInvalidArgument, HasSubstr("big.obj:2")));
  const fs::path off = Write(testing::ScratchDir() / "big.off", "OFF\n3 1 0\n0 0 0\n1 0 -1e39\n0 1 0\n3 0 1 2\n");
  EXPECT_THAT(ReadMeshFile(off), StatusIs(StatusCode::kInvalidArgument, HasSubstr("big.off:4")));
}

TEST(HostileMesh, RawBytesAreEscapedInMessages) {
  const fs::path p = Write(testing::ScratchDir() / "bin.ply", std::string("ply\nformat \x01\xff\x1b[2J 1.0\n"));
  const auto r = ReadMeshFile(p);
  EXPECT_THAT(r, StatusIs(StatusCode::kInvalidArgument, HasSubstr("\\x01\\xff\\x1b[2J")));
  EXPECT_THAT(r.status().message(), Not(HasSubstr("\x1b")));
}

// A two-joint BVH with 9 channels (as in bvh_test.cpp), motion part given.
std::string Bvh(const std::string& motion) {
  return "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
         "Yrotation\n JOINT B\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   "
         "OFFSET 0 1 0\n  }\n }\n}\nMOTION\n" +
         motion;
}
const std::string kFrame = "0 0 0 0 0 0 0 0 0\n";

TEST(HostileBvh, DeclaredFrameCountIsBounded) {
  EXPECT_THAT(ParseBvhText(Bvh("Frames: 4294967295\nFrame Time: 0.1\n" + kFrame), "f.bvh"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("exceeds the limit")));
  // Many joints without channels: the declared frames times joints is bounded too.
  std::string joints = "HIERARCHY\nROOT R\n{\n OFFSET 0 0 0\n CHANNELS 1 Xposition\n";
  for (int j = 0; j < 1000; ++j) joints += " JOINT J" + std::to_string(j) + "\n {\n  OFFSET 0 1 0\n }\n";
  EXPECT_THAT(ParseBvhText(joints + "}\nMOTION\nFrames: 100000\nFrame Time: 0.1\n0\n", "j.bvh"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("joint poses")));
  // Under the limit, but the file has one line: truncated, and nothing allocated for the rest.
  EXPECT_THAT(ParseBvhText(Bvh("Frames: " + std::to_string(kMaxBvhFrames) + "\nFrame Time: 0.1\n" + kFrame), "f.bvh"),
              StatusIs(StatusCode::kDataLoss, HasSubstr("after 1 of")));
}

TEST(HostileBvh, FrameTimeIsBounded) {
  for (const char* t : {"100", "10000", "0.00000001"})
    EXPECT_THAT(ParseBvhText(Bvh(std::string("Frames: 1\nFrame Time: ") + t + "\n" + kFrame), "t.bvh"),
                StatusIs(StatusCode::kInvalidArgument, HasSubstr("is outside 0.0001..1 s")))
        << t;
  EXPECT_THAT(ParseBvhText(Bvh("Frames: 1\nFrame Time: 1\n" + kFrame), "t.bvh"), IsOk());
}

TEST(HostileBvh, ResamplingIsBounded) {
  Motion m;
  m.fps = 1;
  m.num_joints = 1;
  m.num_frames = 3;
  m.local.resize(3);
  EXPECT_THAT(Resample(m, 1e6), StatusIs(StatusCode::kInvalidArgument, HasSubstr("limit")));
  EXPECT_THAT(Resample(m, 30), IsOk());
}

TEST(HostileBvh, ZeroFramesIsRefusedByTheParserAndTheLoader) {
  const std::string text = Bvh("Frames: 0\nFrame Time: 0.1\n");
  EXPECT_THAT(ParseBvhText(text, "z.bvh"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("line 17")));
  const fs::path p = Write(testing::ScratchDir() / "z.bvh", text);
  EXPECT_THAT(LoadDataset(p.string()), StatusIs(StatusCode::kInvalidArgument, HasSubstr("Frames: 0")));
}

TEST(HostileBvh, Utf8BomIsSkippedAndRawBytesEscaped) {
  EXPECT_THAT(ParseBvhText("\xEF\xBB\xBF" + Bvh("Frames: 1\nFrame Time: 0.1\n" + kFrame), "bom.bvh"), IsOk());
  const auto r = ParseBvhText(Bvh("Frames: 1\nFrame Time: 0.1\n0 0 0 0 \x01\x02\xfe 0 0 0 0\n"), "bin.bvh");
  EXPECT_THAT(r, StatusIs(StatusCode::kInvalidArgument, HasSubstr("'\\x01\\x02\\xfe' is not a number")));
}

TEST(HostileManifest, NegativeFirstFrameIsRefused) {
  const fs::path dir = testing::ScratchDir();
  Write(dir / "a/1.obj", kTetObj);
  Write(dir / "range.json", R"({"clips": [{"frames": "a", "first_frame": -100000, "last_frame": 0}]})");
  Write(dir / "alone.json", R"({"clips": [{"frames": "a", "first_frame": -1}]})");
  Write(dir / "huge.json", R"({"clips": [{"frames": "a", "last_frame": 1e39}]})");
  for (const char* m : {"range.json", "alone.json"})
    EXPECT_THAT(LoadDataset((dir / m).string()), StatusIs(StatusCode::kInvalidArgument, HasSubstr("first_frame"))) << m;
  EXPECT_THAT(LoadDataset((dir / "huge.json").string()),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("'last_frame'")));
}

TEST(HostileManifest, JsonSyntaxErrorsSayWhere) {
  const fs::path p = Write(testing::ScratchDir() / "broken.json", "{\n  \"clips\": [\n    {\"frames\": \"a\",}\n]}\n");
  EXPECT_THAT(LoadDataset(p.string()), StatusIs(StatusCode::kInvalidArgument, HasSubstr("not valid JSON at line 3")));
  EXPECT_THAT(constraint_json::ParsePath("{\"points\": [[0, 0, 0], }"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("path: not valid JSON at line")));
  EXPECT_THAT(constraint_json::ParsePoses("[1, 2"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("poses: not valid JSON at line")));
}

TEST(HostileEsd, ChunkLengthEditedIsDataLossNotAnAbort) {
  std::vector<std::uint8_t> bytes = EncodeDataset(Tetrahedron());
  PutLe<std::uint64_t>(bytes, 48, ~std::uint64_t{0} - 20);  // the META chunk's length (8 bytes), hashes left
  ExpectEsdRefused(bytes, "");
  PutLe<std::uint64_t>(bytes, 48, ~std::uint64_t{0} - 20);
  Reseal(bytes);  // with valid checksums too
  ExpectEsdRefused(bytes, "runs past the end");
}

TEST(HostileChunkFile, PaddingPastTheEndIsDataLoss) {
  // Two chunks declared; the first has one byte and no padding, so the second would start past the end.
  std::vector<std::uint8_t> esd = EncodeDataset(Tetrahedron());
  esd.resize(40 + 17);
  PutLe<std::uint32_t>(esd, 12, 2);
  PutLe<std::uint64_t>(esd, 48, 1);
  Reseal(esd);
  ExpectEsdRefused(esd, "padding");
  std::vector<std::uint8_t> esg = EncodeGraph(testing::TinyGraph());
  esg.resize(40 + 17);
  PutLe<std::uint32_t>(esg, 12, 2);
  PutLe<std::uint64_t>(esg, 48, 1);
  Reseal(esg);
  EXPECT_THAT(DecodeGraph(esg, "g.esg"), StatusIs(StatusCode::kDataLoss, HasSubstr("padding")));
}

TEST(HostileEsd, LoadedContentIsValidated) {
  Dataset no_vertices = Tetrahedron();
  no_vertices.topology.num_vertices = 0;
  for (Clip& c : no_vertices.clips) {
    c.num_vertices = 0;
    c.positions.clear();
  }
  no_vertices.topology.triangles.clear();
  ExpectEsdRefused(EncodeDataset(no_vertices), "0 vertices");
  Dataset nan = Tetrahedron();
  nan.clips[0].positions[7] = std::numeric_limits<float>::quiet_NaN();
  ExpectEsdRefused(EncodeDataset(nan), "non-finite");
  for (double fps : {0.0, -30.0}) {
    Dataset slow = Tetrahedron();
    slow.clips[0].fps = fps;
    ExpectEsdRefused(EncodeDataset(slow), "frame rate");
  }
  const std::vector<std::uint8_t> good = EncodeDataset(Tetrahedron());
  const std::string meta = FirstChunkText(good);
  ExpectEsdRefused(WithFirstChunk(good, Replaced(meta, "\"frames\":2", "\"frames\":1e39")), "META chunk malformed");
  ExpectEsdRefused(WithFirstChunk(good, Replaced(meta, "\"frames\":2", "\"frames\":4294967296")), "META");
  EXPECT_THAT(DecodeDataset(good, "good.esd"), IsOk());
}

TEST(HostileEsg, MetaNumbersOutOfRangeAreDataLoss) {
  const std::vector<std::uint8_t> good = EncodeGraph(testing::TinyGraph());
  const std::string meta = FirstChunkText(good);
  EXPECT_THAT(DecodeGraph(WithFirstChunk(good, meta), "g.esg"), IsOk());  // the edit itself is harmless
  for (const std::string key : {"\"nodes\":", "\"l_min\":", "\"scc_count\":"}) {
    const auto at = meta.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    const auto end = meta.find_first_of(",}", at);
    const std::string edited = meta.substr(0, at + key.size()) + "1e39" + meta.substr(end);
    EXPECT_THAT(DecodeGraph(WithFirstChunk(good, edited), "g.esg"),
                StatusIs(StatusCode::kDataLoss, HasSubstr("is not an integer in")))
        << key;
  }
}

}  // namespace
}  // namespace essgraph
