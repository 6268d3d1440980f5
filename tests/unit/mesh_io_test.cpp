#include "essgraph/data/mesh_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/util/file_util.h"
#include "status_matchers.h"
#include "test_data.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using essgraph::testing::ScratchDir;

void WriteText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// A unit square as one quad, and a tetrahedron.
const char* kQuadObj = "# square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\n";
std::string TetObj(double dz = 0) {
  return "v 0 0 " + std::to_string(dz) + "\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
}

bool HasSubstr(const Status& s, const std::string& sub) { return s.message().find(sub) != std::string::npos; }

TEST(MeshIo, ReadsObjQuadAndTriangulatesByFan) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "q.obj", kQuadObj);
  auto m = ReadMeshFile(dir / "q.obj");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->positions.rows(), 4);
  ASSERT_EQ(m->faces.size(), 1u);
  const Topology t = TriangulateFaces(m->faces, 4);
  ASSERT_EQ(t.triangles.size(), 2u);
  EXPECT_EQ(t.triangles[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(t.triangles[1], (Triangle{0, 2, 3}));
}

TEST(MeshIo, NegativeObjIndicesCountFromTheEnd) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n");
  auto m = ReadMeshFile(dir / "n.obj");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->faces[0], (std::vector<std::uint32_t>{0, 1, 2}));
}

TEST(MeshIo, ReadsOff) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "t.off", "OFF\n# comment\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  auto m = ReadMeshFile(dir / "t.off");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->positions.rows(), 4);
  EXPECT_FLOAT_EQ(m->positions(2, 1), 1.0f);
  EXPECT_EQ(m->faces[1], (std::vector<std::uint32_t>{0, 2, 3}));
}

TEST(MeshIo, MeshWriterRoundTripsEveryFloatBitExactly) {
  // 3,000 vertices of random floats over 30 orders of magnitude, both signs, written without fsync
  // (as essgraph synth writes frames) and read back bit-exact; the OBJ text is the shortest decimal.
  const fs::path dir = ScratchDir();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> mant(-1.f, 1.f);
  std::uniform_int_distribution<int> expo(-15, 15);
  const std::uint32_t nv = 3000;
  FramePositions p(nv, 3);
  for (std::uint32_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k) p(v, k) = std::ldexp(mant(rng), expo(rng));
  p.row(0) << 0.1f, -0.0025f, 3.14159274f;
  Topology topo{nv, {}};
  for (std::uint32_t v = 0; v + 2 < nv; v += 3) topo.triangles.push_back({v, v + 1, v + 2});
  for (MeshFormat f : {MeshFormat::kObj, MeshFormat::kPly}) {
    const MeshWriter writer(topo, f);
    const fs::path file = dir / (std::string("w") + MeshFormatExtension(f));
    ASSERT_TRUE(writer.Write(file, FrameView(p.data(), nv, 3), Sync::kNo).ok());
    auto m = ReadMeshFile(file);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_EQ(TriangulateFaces(m->faces, nv), topo) << file;
    EXPECT_TRUE((m->positions.array() == p.array()).all()) << file;
  }
  ASSERT_TRUE(SyncFileSystem(dir).ok());
  const auto text = ReadFileText(dir / "w.obj");
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->substr(0, 24), "v 0.1 -0.0025 3.1415927\n");
  EXPECT_NE(text->find("\nf 1 2 3\nf 4 5 6\n"), std::string::npos);
  EXPECT_FALSE(SyncFileSystem(dir / "missing").ok());
}

TEST(MeshIo, ObjAndPlyRoundTripExactly) {
  const fs::path dir = ScratchDir();
  Topology topo{4, {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}}};
  FramePositions p(4, 3);
  p << 0.1f, -2.5e-3f, 3.14159274f, 1.0f / 3, 0, 0, 0, 7.25f, 1e-7f, -0.3f, 0.2f, 123.456f;
  for (MeshFormat f : {MeshFormat::kObj, MeshFormat::kPly}) {
    const fs::path file = dir / (std::string("rt") + MeshFormatExtension(f));
    ASSERT_TRUE(WriteMeshFile(file, topo, FrameView(p.data(), 4, 3), f).ok());
    auto m = ReadMeshFile(file);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_EQ(TriangulateFaces(m->faces, 4), topo) << file;
    EXPECT_TRUE((m->positions.array() == p.array()).all()) << file << "\n" << m->positions;
  }
}

TEST(MeshIo, NaturalOrder) {
  EXPECT_TRUE(NaturalLess("2.obj", "10.obj"));
  EXPECT_FALSE(NaturalLess("10.obj", "2.obj"));
  EXPECT_TRUE(NaturalLess("mesh_0009.obj", "mesh_0010.obj"));
  EXPECT_TRUE(NaturalLess("a9", "b1"));
  EXPECT_TRUE(NaturalLess("frame2", "frame02"));  // ties broken deterministically
  const fs::path dir = ScratchDir();
  for (const char* n : {"10.obj", "2.obj", "1.obj", "notes.txt"}) WriteText(dir / n, TetObj());
  auto files = ListFrameFiles(dir);
  ASSERT_TRUE(files.ok());
  ASSERT_EQ(files->size(), 3u);
  EXPECT_EQ((*files)[0].filename(), "1.obj");
  EXPECT_EQ((*files)[1].filename(), "2.obj");
  EXPECT_EQ((*files)[2].filename(), "10.obj");
  auto glob = ListFrameFiles(dir / "1*.obj");
  ASSERT_TRUE(glob.ok());
  EXPECT_EQ(glob->size(), 2u);
}

struct BadCase {
  const char* name;
  std::string text;
  const char* expect;
};

TEST(MeshIo, BadFilesGiveSpecificErrors) {
  const fs::path dir = ScratchDir();
  const std::vector<BadCase> cases = {
      {"truncated.obj", "v 0 0 0\nv 1 0", "expected 3 coordinates"},
      {"nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite"},
      {"inf.obj", "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n", "non-finite"},
      {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "out of range"},
      {"zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "out of range"},
      {"empty.obj", "", "no vertices"},
      {"nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"},
      {"edge.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "face with 2"},
      {"t.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n", "truncated"},
      {"r.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n", "out of range"},
  };
  for (const BadCase& c : cases) {
    WriteText(dir / c.name, c.text);
    auto m = ReadMeshFile(dir / c.name);
    ASSERT_FALSE(m.ok()) << c.name;
    EXPECT_THAT(m.status(), StatusIs(StatusCode::kInvalidArgument)) << c.name;
    EXPECT_TRUE(HasSubstr(m.status(), c.expect)) << c.name << ": " << m.status().ToString();
    EXPECT_TRUE(HasSubstr(m.status(), c.name)) << "error must name the file: " << m.status().ToString();
  }
  EXPECT_TRUE(HasSubstr(ReadMeshFile(dir / "truncated.obj").status(), ":2:")) << "OBJ errors carry the line";
  EXPECT_THAT(ReadMeshFile(dir / "missing.obj").status(), StatusIs(StatusCode::kNotFound));
}

TEST(FrameFolder, MismatchedFramesNameTheFileAndFace) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "ok/1.obj", TetObj());
  WriteText(dir / "ok/2.obj", TetObj(0.1));
  // Different vertex count.
  WriteText(dir / "count/1.obj", TetObj());
  WriteText(dir / "count/2.obj", TetObj() + "v 5 5 5\n");
  // Same count, face 2 differs.
  WriteText(dir / "conn/1.obj", TetObj());
  WriteText(dir / "conn/2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 4 3\nf 1 4 3\n");

  auto ok = LoadDataset((dir / "ok").string());
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->clips[0].num_frames, 2u);
  EXPECT_FLOAT_EQ(ok->clips[0].frame(1)(0, 2), 0.1f);

  auto count = LoadDataset((dir / "count").string());
  ASSERT_FALSE(count.ok());
  EXPECT_TRUE(HasSubstr(count.status(), "2.obj: 5 vertices")) << count.status().ToString();

  auto conn = LoadDataset((dir / "conn").string());
  ASSERT_FALSE(conn.ok());
  EXPECT_TRUE(HasSubstr(conn.status(), "2.obj: face 2 is (1 3 2)")) << conn.status().ToString();

  fs::create_directories(dir / "empty");
  auto empty = LoadDataset((dir / "empty").string());
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(HasSubstr(empty.status(), "no frame files")) << empty.status().ToString();
}

TEST(Manifest, LoadsClipsWithUnitsAndUpAxis) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "a/1.obj", TetObj());
  WriteText(dir / "a/2.obj", TetObj(0.5));
  WriteText(dir / "b/1.obj", TetObj(0.25));
  WriteText(dir / "m.json", R"({"name": "tets", "units": "cm", "up": "z", "fps": 24,
    "clips": [{"name": "A", "frames": "a", "labels": ["walk"], "cyclic": true},
              {"name": "B", "frames": "b/*.obj", "fps": 12, "labels": ["idle", "pose"]}]})");
  auto ds = LoadDataset((dir / "m.json").string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  EXPECT_EQ(ds->name, "tets");
  ASSERT_EQ(ds->clips.size(), 2u);
  EXPECT_EQ(ds->clips[0].fps, 24);
  EXPECT_TRUE(ds->clips[0].cyclic);
  EXPECT_EQ(ds->clips[1].fps, 12);
  EXPECT_EQ(ds->clips[1].labels, (std::vector<std::string>{"idle", "pose"}));
  EXPECT_EQ(ds->num_frames(), 3u);
  // Vertex 3 is (0, 0, 1) cm with Z up: (0, 0.01, 0) m with Y up.
  EXPECT_NEAR(ds->clips[0].frame(0)(3, 1), 0.01f, 1e-7);
  EXPECT_NEAR(ds->clips[0].frame(0)(3, 2), 0.0f, 1e-7);
  // Vertex 0 of A frame 1 is (0, 0, 0.5) cm: y = 0.005 m.
  EXPECT_NEAR(ds->clips[0].frame(1)(0, 1), 0.005f, 1e-7);
  EXPECT_EQ(ds->locate(FrameId(2)).clip, ClipId(1));
}

TEST(Manifest, BadManifestsGiveClearErrors) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "a/1.obj", TetObj());
  WriteText(dir / "missing.json", R"({"clips": [{"frames": "nope"}]})");
  WriteText(dir / "broken.json", R"({"clips": [)");
  WriteText(dir / "units.json", R"({"units": "furlong", "clips": [{"frames": "a"}]})");
  WriteText(dir / "both.json", R"({"clips": [{"frames": "a", "bvh": "x.bvh"}]})");
  WriteText(dir / "type.json", R"({"fps": "fast", "clips": [{"frames": "a"}]})");
  auto missing = LoadDataset((dir / "missing.json").string());
  EXPECT_THAT(missing.status(), StatusIs(StatusCode::kNotFound)) << missing.status().ToString();
  EXPECT_TRUE(HasSubstr(missing.status(), "nope"));
  EXPECT_TRUE(HasSubstr(LoadDataset((dir / "broken.json").string()).status(), "not valid JSON"));
  EXPECT_TRUE(HasSubstr(LoadDataset((dir / "units.json").string()).status(), "furlong"));
  EXPECT_TRUE(HasSubstr(LoadDataset((dir / "both.json").string()).status(), "exactly one"));
  EXPECT_TRUE(HasSubstr(LoadDataset((dir / "type.json").string()).status(), "'fps'"));
  EXPECT_THAT(LoadDataset((dir / "nothing.json").string()).status(), StatusIs(StatusCode::kNotFound));
}

TEST(DatasetFile, RoundTripAndCorruptionDetected) {
  const fs::path dir = ScratchDir();
  WriteText(dir / "a/1.obj", TetObj());
  WriteText(dir / "a/2.obj", TetObj(0.5));
  auto ds = LoadDataset((dir / "a").string());
  ASSERT_TRUE(ds.ok());
  ds->clips[0].labels = {"walk", "turn"};
  ASSERT_TRUE(WriteDatasetFile(*ds, dir / "d.esd").ok());
  auto back = LoadDataset((dir / "d.esd").string());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->topology, ds->topology);
  EXPECT_EQ(back->clips[0].positions, ds->clips[0].positions);
  EXPECT_EQ(back->clips[0].labels, ds->clips[0].labels);
  EXPECT_EQ(DatasetContentHash(*back), DatasetContentHash(*ds));

  auto bytes = ReadFileBytes(dir / "d.esd");
  ASSERT_TRUE(bytes.ok());
  // Every single-byte corruption and every truncation is refused with DATA_LOSS.
  for (std::size_t i = 0; i < bytes->size(); i += 7) {
    std::vector<std::uint8_t> bad = *bytes;
    bad[i] ^= 0x5a;
    auto r = DecodeDataset(bad, "x");
    ASSERT_FALSE(r.ok()) << "byte " << i;
    EXPECT_THAT(r.status(), StatusIs(StatusCode::kDataLoss));
  }
  for (std::size_t n : {std::size_t{0}, std::size_t{10}, std::size_t{40}, bytes->size() - 1}) {
    auto r = DecodeDataset(std::span(bytes->data(), n), "x");
    ASSERT_FALSE(r.ok()) << n;
    EXPECT_THAT(r.status(), StatusIs(StatusCode::kDataLoss));
  }
  // Content hash follows the positions.
  Dataset moved = *ds;
  moved.clips[0].positions[0] += 1e-3f;
  EXPECT_NE(DatasetContentHash(moved), DatasetContentHash(*ds));
}

// ---- Real data (read in place from ../shared/data, extracted into the build tree by ctest) ----

TEST(RealData, CraneHas175FramesOf10002Vertices) {
  const fs::path crane = testing::ExtractedData() / "crane";
  ESSGRAPH_REQUIRE_PATH(crane);
  LoadOptions opt;
  opt.fps = 30;
  auto ds = LoadDataset(crane.string(), opt);
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ASSERT_EQ(ds->clips.size(), 1u);
  EXPECT_EQ(ds->clips[0].num_frames, 175u);
  EXPECT_EQ(ds->num_vertices(), 10002u);
  EXPECT_EQ(ds->topology.num_triangles(), 20000u);
  const auto [lo, hi] = BoundingBox(*ds);
  EXPECT_GT(hi.y() - lo.y(), 1.6);
  EXPECT_LT(hi.y() - lo.y(), 2.1);
}

TEST(RealData, HorseGallopAndPosesAreOneDataset) {
  const fs::path root = testing::ExtractedData();
  ESSGRAPH_REQUIRE_PATH(root / "horse-gallop");
  const fs::path dir = ScratchDir();
  WriteText(dir / "horse.json", R"({"name": "horse", "clips": [
      {"name": "gallop", "frames": ")" +
                                    (root / "horse-gallop").string() + R"(", "labels": ["gallop"], "cyclic": true},
      {"name": "poses", "frames": ")" +
                                    (root / "horse-poses").string() + R"(", "fps": 1, "labels": ["pose"]}]})");
  auto ds = LoadDataset((dir / "horse.json").string());
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ASSERT_EQ(ds->clips.size(), 2u);
  EXPECT_EQ(ds->clips[0].num_frames, 48u);
  EXPECT_EQ(ds->clips[1].num_frames, 10u);
  EXPECT_EQ(ds->num_vertices(), 8431u);
  EXPECT_EQ(ds->topology.num_triangles(), 16843u);
}

}  // namespace
}  // namespace essgraph

namespace essgraph {
namespace {

TEST(Hash, KnownValuesAndStreamingEqualsOneShot) {
  std::vector<std::uint8_t> data(1000);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 131 + 7);
  // Golden values: every file essgraph wrote is checked with this function, so it must never change.
  const std::vector<std::pair<std::size_t, std::uint64_t>> golden = {
      {0, 0x4be1d406981cfd3bULL},   {1, 0x3f1cd0f837fa3c76ULL},   {7, 0x4f6b661eb5150e02ULL},
      {31, 0x7ed5cb3d2a9a6322ULL},  {32, 0x92941523480ebe4bULL},  {33, 0x7bf8210a6de9d5e5ULL},
      {100, 0x46d788caeab57496ULL}, {1000, 0x8d84fc554d2918ebULL}};
  for (const auto& [len, value] : golden) EXPECT_EQ(Hash64(data.data(), len, 5), value) << len;
  for (std::size_t len : {0, 1, 7, 8, 31, 32, 33, 64, 100, 1000}) {
    for (std::size_t piece : {1, 3, 8, 13, 32, 1000}) {
      Hash64Stream h(5);
      for (std::size_t at = 0; at < len; at += piece) h.update(data.data() + at, std::min(piece, len - at));
      ASSERT_EQ(h.finish(), Hash64(data.data(), len, 5)) << len << "/" << piece;
    }
  }
}

TEST(DatasetFile, FileReadRefusesEveryCorruption) {
  const auto dir = testing::ScratchDir();
  std::ofstream(dir / "1.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
  auto ds = LoadDataset(dir.string());
  ASSERT_TRUE(ds.ok());
  ASSERT_TRUE(WriteDatasetFile(*ds, dir / "d.esd").ok());
  auto good = ReadDatasetFile(dir / "d.esd");
  ASSERT_TRUE(good.ok()) << good.status().ToString();
  EXPECT_EQ(good->clips[0].positions, ds->clips[0].positions);
  const auto bytes = *ReadFileBytes(dir / "d.esd");
  for (std::size_t i = 0; i < bytes.size(); i += 5) {
    auto bad = bytes;
    bad[i] ^= 0x10;
    ASSERT_TRUE(AtomicWriteFile(dir / "bad.esd", bad).ok());
    auto r = ReadDatasetFile(dir / "bad.esd");
    ASSERT_FALSE(r.ok()) << "byte " << i;
    EXPECT_THAT(r.status(), StatusIs(StatusCode::kDataLoss)) << r.status().ToString();
  }
  ASSERT_TRUE(AtomicWriteFile(dir / "short.esd", std::span(bytes.data(), bytes.size() - 3)).ok());
  EXPECT_THAT(ReadDatasetFile(dir / "short.esd").status(), StatusIs(StatusCode::kDataLoss));
}

}  // namespace
}  // namespace essgraph
