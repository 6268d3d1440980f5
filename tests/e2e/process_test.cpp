// Across processes on loopback: real essgraph-server subprocesses (tests/common/subprocess.h), the thin
// essgraph-client and the offline essgraph tool.
// - A clip streamed by the server and written by essgraph-client equals the same clip written offline by
//   `essgraph synth`, vertex by vertex, within the quantisation bound.
// - Two servers started together on one cache directory both build the same graph and leave exactly one
//   valid graph file per dataset (no temporary files); a third server reuses the cache without building.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/util/file_util.h"
#include "in_process_server.h"
#include "subprocess.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const proc::Binaries kBin{ESSGRAPH_SERVER_BIN, ESSGRAPH_CLIENT_BIN, ESSGRAPH_CLI_BIN};
const fs::path kExamples = ESSGRAPH_EXAMPLES_DIR;
/// The ctest fixture's graph of the built-in character (build_builtin_graph).
const fs::path kSeed = server::inproc::SeedGraph();

/// A fresh folder for one test (the build tree's testdata/e2e-process/NAME; emptied first: ctest runs each
/// test in a process of its own, never one test twice at once).
fs::path FreshDir(const std::string& name) {
  const fs::path d = fs::path(ESSGRAPH_E2E_WORK_DIR) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string Quote(const fs::path& p) { return "'" + p.string() + "'"; }

/// The "v x y z" lines of an OBJ file.
std::vector<float> ObjVertices(const fs::path& file) {
  std::vector<float> xyz;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 2 || line[0] != 'v' || line[1] != ' ') continue;
    float x, y, z;
    if (std::sscanf(line.c_str() + 2, "%f %f %f", &x, &y, &z) == 3) xyz.insert(xyz.end(), {x, y, z});
  }
  return xyz;
}

json ReadJson(const fs::path& file) { return json::parse(proc::ReadText(file), nullptr, false); }

std::size_t CountFiles(const fs::path& dir, const std::string& ext) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ext;
  return n;
}

TEST(AcrossProcesses, StreamedClipEqualsTheOfflineClipWithinTheQuantisationBound) {
  ASSERT_TRUE(fs::exists(kSeed)) << "the build_builtin_graph fixture did not run: " << kSeed;
  const fs::path dir = FreshDir("cross");
  const fs::path log = dir / "commands.log";
  server::inproc::SeedBuiltinCache(dir / "cache");
  proc::ServerProcess server(kBin, dir / "cache", dir / "server.log", {});
  ASSERT_TRUE(server.WaitReady()) << "see " << server.log();
  const fs::path path = kExamples / "walk_then_run.json";
  // Budgets are work budgets (SearchOptionsForBudget), so both sides make the same plan for the same
  // budget; a large one also keeps the wall-clock backstop (10x + 1 s) out of reach on a loaded
  // machine. The plans are checked to be equal below.
  const std::string budget = " --budget-ms 10000";
  const fs::path streamed = dir / "streamed", offline = dir / "offline";
  const proc::Run c =
      server.Client("synth --dataset builtin --path " + Quote(path) + " --out " + Quote(streamed) + budget);
  ASSERT_EQ(c.exit_code, 0) << c.out << " (see " << server.log() << ".client-stderr)";
  const proc::Run o = proc::Shell(kBin.cli + " synth " + Quote(kSeed) + " --dataset builtin --path " + Quote(path) +
                                      " --out " + Quote(offline) + budget,
                                  log);
  ASSERT_EQ(o.exit_code, 0) << o.out << " (see " << log << ")";

  const json rs = ReadJson(streamed / "report.json"), ro = ReadJson(offline / "report.json");
  ASSERT_TRUE(rs.is_object() && ro.is_object());
  ASSERT_EQ(rs["segments"], ro["segments"])
      << "the server and `essgraph synth` planned different clips for the same request (budget-limited search?); "
         "frames cannot be compared. streamed: "
      << rs["segments"].dump() << "\noffline: " << ro["segments"].dump();
  ASSERT_EQ(rs["frames"], ro["frames"]);
  EXPECT_EQ(rs["cost"], ro["cost"]);
  EXPECT_EQ(rs["quantization_bits"], 14);
  const std::uint32_t frames = ro["frames"];
  ASSERT_GT(frames, 100u);
  EXPECT_EQ(CountFiles(streamed, ".obj"), frames);
  EXPECT_EQ(CountFiles(offline, ".obj"), frames);

  // The client asks for the server's default encoding, the temporal grid (README, EncodingOptions):
  // every local coordinate is within step / 2 of the offline frame's, step = (largest single-frame
  // bounding-box extent over the dataset) / 2^14, and the placement's yaw mixes x and z, so the world
  // error is <= sqrt(2) step / 2 per axis (plus float32 rounding). Held to b = step, as the sequential
  // encoding's frames were held to their own range / 2^14.
  auto ds = LoadDataset("builtin");
  ASSERT_TRUE(ds.ok());
  double extent = 0;
  for (std::uint32_t f = 0; f < ds->num_frames(); ++f) {
    const FrameView v = ds->frame(FrameId(f));
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (Eigen::Index i = 0; i < v.rows(); ++i)
      for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], double(v(i, a))), hi[a] = std::max(hi[a], double(v(i, a)));
    for (int a = 0; a < 3; ++a) extent = std::max(extent, hi[a] - lo[a]);
  }
  const double step = extent / 16384.0;
  double worst = 0, worst_ratio = 0, min_bound = 1e300, max_bound = 0;
  std::uint32_t worst_frame = 0;
  for (std::uint32_t k = 0; k < frames; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05u.obj", k);
    const std::vector<float> a = ObjVertices(streamed / name), b = ObjVertices(offline / name);
    ASSERT_EQ(a.size(), 3u * 3814u) << name;
    ASSERT_EQ(a.size(), b.size()) << name;
    const double bound = step;
    min_bound = std::min(min_bound, bound);
    max_bound = std::max(max_bound, bound);
    double err = 0;
    for (std::size_t i = 0; i < a.size(); ++i) err = std::max(err, double(std::abs(a[i] - b[i])));
    ASSERT_LE(err, bound) << name << ": streamed vs offline, max per-axis error " << err * 1e6 << " um over the bound "
                          << bound * 1e6 << " um";
    if (err > worst) worst = err, worst_frame = k;
    worst_ratio = std::max(worst_ratio, err / bound);
  }
  // The client's own figure (from the decoded local frames) is within the bound computed here.
  EXPECT_LE(rs["stream"]["max_quantisation_error_m"].get<double>(), max_bound * (1 + 1e-9));
  EXPECT_NEAR(rs["stream"]["max_quantisation_error_m"].get<double>(), step / 2, 1e-12) << "the grid's own bound";
  std::printf(
      "[ measured ] %u frames: max per-axis error %.1f um (frame %u); bound %.1f-%.1f um (client's: %.1f um); "
      "worst error/bound %.2f\n",
      frames, worst * 1e6, worst_frame, min_bound * 1e6, max_bound * 1e6,
      rs["stream"]["max_quantisation_error_m"].get<double>() * 1e6, worst_ratio);
  EXPECT_GT(worst, 0.0) << "frames are quantised: some error is expected (are the two runs reading the same files?)";
  EXPECT_EQ(server.Stop(), 0);
  // The two clips are ~110 MB of OBJ: kept only when something failed.
  if (!::testing::Test::HasFailure()) {
    fs::remove_all(streamed);
    fs::remove_all(offline);
  }
}

// ---------------------------------------------------------------------------------------------------

/// A small dataset (the built-in walk and run clips, 106 frames, written as binary PLY, exact) whose graph
/// builds in a few seconds, and the servers' datasets config naming it "tiny".
/// "tiny": the built-in walk and run as PLY frames (with `all_clips`, every built-in clip: a graph that
/// takes long enough to build that two servers started together are both still building it).
fs::path MakeTinyDataset(const fs::path& dir, bool all_clips = false) {
  auto builtin = LoadDataset("builtin");
  EXPECT_TRUE(builtin.ok()) << builtin.status().ToString();
  json clips = json::array();
  for (const Clip& clip : builtin->clips) {
    if (!all_clips && clip.name != "walk" && clip.name != "run") continue;
    const fs::path out = dir / "tiny" / clip.name;
    fs::create_directories(out);
    for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05u.ply", f);
      const Status st = WriteMeshFile(out / name, builtin->topology, clip.frame(f), MeshFormat::kPly);
      EXPECT_TRUE(st.ok()) << st.ToString();
    }
    clips.push_back({{"name", clip.name}, {"frames", clip.name}, {"labels", clip.labels}, {"cyclic", clip.cyclic}});
  }
  std::ofstream(dir / "tiny" / "manifest.json")
      << json({{"name", "tiny"}, {"units", "m"}, {"up", "y"}, {"fps", 30}, {"clips", clips}}).dump(2);
  const fs::path config = dir / "datasets.json";
  std::ofstream(config) << json({{"datasets", {{{"name", "tiny"}, {"spec", "tiny/manifest.json"}}}}}).dump(2);
  return config;
}

std::size_t Count(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

/// The graph file `file` is what the registry accepts for `spec` (readable, same content hash and frame
/// counts, default parameters): the server's own check. Empty string when valid, else why not.
std::string CheckCacheFile(const fs::path& file, const std::string& name, const std::string& spec) {
  auto g = ReadGraphFile(file);
  if (!g.ok()) return g.status().ToString();
  LoadOptions opt;
  opt.name = name;
  auto ds = LoadDataset(spec, opt);
  if (!ds.ok()) return ds.status().ToString();
  if (file.filename() != name + "-" + HexU64(DatasetContentHash(*ds)) + ".esg")
    return "unexpected file name " + file.filename().string();
  const Status st = CheckGraphMatchesDataset(*g, *ds, GraphBuildOptions().params);
  return st.ok() ? "" : st.ToString();
}

TEST(AcrossProcesses, TwoServersOnOneCacheDirectoryLeaveOneValidGraphPerDatasetAndAThirdReusesIt) {
  ASSERT_TRUE(fs::exists(kSeed)) << "the build_builtin_graph fixture did not run: " << kSeed;
  const fs::path dir = FreshDir("shared-cache");
  // Every built-in clip: with walk and run alone the graph is built in a fraction of a second, and the
  // second server, started a little later on a busy machine, could find it already written.
  const fs::path config = MakeTinyDataset(dir, /*all_clips=*/true);
  const fs::path cache = dir / "cache";
  // The built-in character is always served; its graph is seeded. The cache holds no graph of "tiny",
  // which both servers build.
  server::inproc::SeedBuiltinCache(cache);
  ASSERT_EQ(CountFiles(cache, ".esg"), 1u);
  const std::vector<std::string> args{"--datasets", config.string()};
  {
    proc::ServerProcess a(kBin, cache, dir / "server-a.log", args), b(kBin, cache, dir / "server-b.log", args);
    ASSERT_TRUE(a.WaitReady()) << "see " << a.log();
    ASSERT_TRUE(b.WaitReady()) << "see " << b.log();
    EXPECT_EQ(a.Stop(), 0);
    EXPECT_EQ(b.Stop(), 0);
    // Both really built "tiny" at the same time (otherwise this test would not exercise two writers).
    for (const proc::ServerProcess* s : {&a, &b}) {
      const std::string text = s->LogText();
      EXPECT_EQ(Count(text, "dataset tiny: building the essential graph"), 1u) << s->log();
      EXPECT_EQ(Count(text, "dataset tiny: graph built"), 1u) << s->log();
      EXPECT_EQ(Count(text, "dataset builtin: graph loaded from cache"), 1u) << s->log();
    }
  }
  // Exactly one graph file per dataset, nothing else (no temporary files of AtomicWriteFile, no
  // leftovers), each one the registry accepts.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(cache)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  ASSERT_EQ(names.size(), 2u) << "cache holds: " << json(names).dump();
  EXPECT_EQ(names[0].rfind("builtin-", 0), 0u) << names[0];
  EXPECT_EQ(names[1].rfind("tiny-", 0), 0u) << names[1];
  EXPECT_EQ(CheckCacheFile(cache / names[0], "builtin", "builtin"), "");
  EXPECT_EQ(CheckCacheFile(cache / names[1], "tiny", (dir / "tiny" / "manifest.json").string()), "");
  const std::string tiny_bytes = proc::ReadText(cache / names[1]);

  // A third server on the same directory builds nothing: both graphs come from the cache.
  proc::ServerProcess c(kBin, cache, dir / "server-c.log", args);
  ASSERT_TRUE(c.WaitReady()) << "see " << c.log();
  // It serves both, READY, under the content hashes the cache files are named by.
  const proc::Run ds = c.Client("datasets --json");
  ASSERT_EQ(ds.exit_code, 0);
  const json listed = json::parse(ds.out, nullptr, false);
  ASSERT_TRUE(listed.is_object() && listed["datasets"].size() == 2u) << ds.out;
  for (const json& d : listed["datasets"]) {
    EXPECT_EQ(d["graph"]["state"], "ready") << d.dump();
    const std::string file = d["name"].get<std::string>() + "-" + d["content_hash"].get<std::string>() + ".esg";
    EXPECT_TRUE(std::find(names.begin(), names.end(), file) != names.end()) << file;
  }
  EXPECT_EQ(c.Stop(), 0);
  const std::string text = c.LogText();
  EXPECT_EQ(Count(text, "dataset tiny: graph loaded from cache " + (cache / names[1]).string()), 1u) << c.log();
  EXPECT_EQ(Count(text, "dataset builtin: graph loaded from cache " + (cache / names[0]).string()), 1u) << c.log();
  EXPECT_EQ(Count(text, "building the essential graph"), 0u) << c.log();
  EXPECT_EQ(Count(text, "; rebuilding"), 0u)
      << c.log();  // the registry's "cache ... refused / is stale (...); rebuilding"
  EXPECT_EQ(proc::ReadText(cache / names[1]), tiny_bytes) << "the reused cache file was not rewritten";
  std::size_t after = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(cache)) ++after;
  EXPECT_EQ(after, 2u);
}

TEST(AcrossProcesses, GraphVerifyPassesOnTheBuiltinGraphAndFailsOnATamperedCopy) {
  ASSERT_TRUE(fs::exists(kSeed)) << "the build_builtin_graph fixture did not run: " << kSeed;
  const fs::path dir = FreshDir("verify");
  const fs::path log = dir / "commands.log";
  const proc::Run ok = proc::Shell(kBin.cli + " graph verify " + Quote(kSeed) + " --json", log);
  ASSERT_EQ(ok.exit_code, 0) << ok.out << " (see " << log << ")";
  const json r = json::parse(ok.out, nullptr, false);
  ASSERT_TRUE(r.is_object()) << ok.out;
  auto g = ReadGraphFile(kSeed);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  const std::uint64_t n = g->graph.n;
  EXPECT_EQ(r["pairs"], n * (n - 1));
  EXPECT_EQ(r["mismatches"], 0);
  EXPECT_LE(r["max_relative_error"].get<double>(), 1e-5);
  EXPECT_GE(r["seconds"].get<double>(), 0);
  EXPECT_TRUE(r["first_mismatches"].empty());

  // `graph info --json`: the top-level figures agree with the essential stats and with verify.
  const proc::Run info = proc::Shell(kBin.cli + " graph info " + Quote(kSeed) + " --json", log);
  ASSERT_EQ(info.exit_code, 0) << info.out;
  const json i = json::parse(info.out, nullptr, false);
  ASSERT_TRUE(i.is_object()) << info.out;
  EXPECT_EQ(i["unreachable_pairs"], r["unreachable_pairs"]);
  const double reachable = i["essential"]["reachable_fraction"].get<double>() * double(n * (n - 1));
  EXPECT_NEAR(reachable + i["unreachable_pairs"].get<double>(), double(n * (n - 1)), 1e-3);
  EXPECT_EQ(i["mean_path_cost"], i["essential"]["mean_path_cost"]);
  EXPECT_EQ(i["max_path_cost"], i["essential"]["max_path_cost"]);
  EXPECT_TRUE(i.contains("essential_mean_path_cost_same_pairs"));
  // null only in a graph file written before the figure was recorded (the fixture keeps a file it can reuse).
  if (!i["essential_mean_path_cost_same_pairs"].is_null()) {
    const double same = i["essential_mean_path_cost_same_pairs"];
    EXPECT_GT(same, 0);
    EXPECT_LE(same, i["baseline"]["mean_path_cost"].get<double>());
    EXPECT_LE(same, i["mean_path_cost"].get<double>() * 1.5);
  }

  // A copy with one stored distance raised by 1 % and one transition edge removed (the unit tests
  // show each alone is found; here the command's exit code and listing).
  BuiltGraph bad = *g;
  std::uint32_t v0 = 1;
  while (!(bad.graph.dist(0, v0) < kInfCost)) ++v0;
  const float altered = bad.graph.dist(0, v0) * 1.01f;
  bad.graph.dist(0, v0) = altered;
  std::size_t k = 0;
  while (bad.details[k].kind != EdgeKind::kTransition) ++k;
  bad.graph.edges.erase(bad.graph.edges.begin() + static_cast<std::ptrdiff_t>(k));
  bad.details.erase(bad.details.begin() + static_cast<std::ptrdiff_t>(k));
  bad.graph.IndexEdges();
  const fs::path tampered = dir / "tampered.esg";
  ASSERT_TRUE(WriteGraphFile(bad, tampered).ok());
  const proc::Run fail = proc::Shell(kBin.cli + " graph verify " + Quote(tampered) + " --json", log);
  EXPECT_EQ(fail.exit_code, 1) << fail.out;
  const json f = json::parse(fail.out, nullptr, false);
  ASSERT_TRUE(f.is_object()) << fail.out;
  EXPECT_GE(f["mismatches"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(f["pairs"], r["pairs"]);
  // Pairs (0, v < v0) are unreachable in all three, so the altered pair is the first mismatch.
  ASSERT_FALSE(f["first_mismatches"].empty());
  EXPECT_EQ(f["first_mismatches"][0]["u"], 0);
  EXPECT_EQ(f["first_mismatches"][0]["v"], v0);
  EXPECT_EQ(f["first_mismatches"][0]["stored"].get<double>(), double(altered));
}

TEST(AcrossProcesses, ServerRefusesBadNumericFlagsWithAMessage) {
  const fs::path dir = FreshDir("bad-flags");
  const fs::path log = dir / "stderr.log";
  for (const char* flag : {"--encode-cache-mb abc", "--encode-cache-mb -1", "--max-streams -1", "--plan-threads -1",
                           "--build-threads -2", "--shutdown-grace -1"}) {
    const proc::Run r = proc::Shell(kBin.server + " " + flag + " --cache-dir " + Quote(dir / "cache"), log);
    EXPECT_EQ(r.exit_code, 2) << flag << ": " << proc::ReadText(log);
  }
  const std::string said = proc::ReadText(log);
  EXPECT_NE(said.find("--encode-cache-mb"), std::string::npos) << said;
  EXPECT_EQ(said.find("terminate"), std::string::npos) << said;
}

TEST(AcrossProcesses, TlsAndTokensFromTheCommandLineAndTheEnvironment) {
  const fs::path dir = FreshDir("tls-tokens");
  const fs::path certs = ESSGRAPH_TEST_CERT_DIR;
  const fs::path tokens = dir / "tokens.json";
  std::ofstream(tokens)
      << R"({"tokens": [{"name": "ci", "token": "ci-token-0123456789abcdef", "datasets": ["builtin"]}]})";
  server::inproc::SeedBuiltinCache(dir / "cache");
  proc::ServerProcess server(kBin, dir / "cache", dir / "server.log",
                             {"--tls-cert", (certs / "server.pem").string(), "--tls-key",
                              (certs / "server.key").string(), "--auth-tokens", tokens.string()});
  server.set_client_flags("--tls-ca " + Quote(certs / "ca.pem"));
  ASSERT_TRUE(server.WaitReady()) << "see " << server.log();  // health over TLS, without a token
  const fs::path path = kExamples / "walk_then_run.json";
  const std::string synth = "synth --dataset builtin --path " + Quote(path) + " --out ";
  const fs::path errors = server.log().string() + ".client-stderr";

  const proc::Run by_env =
      proc::Shell("ESSGRAPH_TOKEN=ci-token-0123456789abcdef " + kBin.client + " --server " + server.address() +
                      " --tls-ca " + Quote(certs / "ca.pem") + " " + synth + Quote(dir / "by-env"),
                  errors);
  ASSERT_EQ(by_env.exit_code, 0) << proc::ReadText(errors);
  EXPECT_GT(CountFiles(dir / "by-env", ".obj"), 100u);
  EXPECT_EQ(server.Client("--token ci-token-0123456789abcdef " + synth + Quote(dir / "by-flag")).exit_code, 0)
      << proc::ReadText(errors);

  std::ofstream(errors, std::ios::trunc).close();
  EXPECT_EQ(server.Client(synth + Quote(dir / "none")).exit_code, 1);
  EXPECT_NE(proc::ReadText(errors).find("error: UNAUTHENTICATED"), std::string::npos) << proc::ReadText(errors);
  std::ofstream(errors, std::ios::trunc).close();
  EXPECT_EQ(server.Client("--token ci-token-0123456789abcdef stats").exit_code, 0) << proc::ReadText(errors);
  EXPECT_EQ(
      proc::Shell(kBin.client + " --server " + server.address() + " --token ci-token-0123456789abcdef stats", errors)
          .exit_code,
      1);  // plaintext to a TLS server
  EXPECT_NE(proc::ReadText(errors).find("error: UNAVAILABLE"), std::string::npos) << proc::ReadText(errors);
  const std::string log = server.LogText();
  EXPECT_NE(log.find("TLS, 1 tokens"), std::string::npos) << log;
  EXPECT_NE(log.find("client=ci status=OK"), std::string::npos) << log;
  EXPECT_EQ(log.find("ci-token-0123456789abcdef"), std::string::npos) << "a token in the server's log";
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace essgraph
