// essgraph-client's live and steered commands against a real essgraph-server subprocess on loopback:
// `synth --live` writes the clip `synth` writes, `drive` plays a script (a relative path, a behaviour,
// stop) with every command accepted and continuous motion at every takeover, a refused command is
// reported and the stream goes on, and a malformed script is refused before any connection.
// Assertions are on behaviour and report keys, never on times.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "in_process_server.h"
#include "subprocess.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const proc::Binaries kBin{ESSGRAPH_SERVER_BIN, ESSGRAPH_CLIENT_BIN, ESSGRAPH_CLI_BIN};
const fs::path kExamples = ESSGRAPH_EXAMPLES_DIR;

fs::path Work() { return fs::path(ESSGRAPH_E2E_WORK_DIR) / "drive-client"; }

json ReadJson(const fs::path& file) { return json::parse(proc::ReadText(file), nullptr, false); }

std::size_t CountFiles(const fs::path& dir, const std::string& ext) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ext;
  return n;
}

/// A fresh output folder below the suite's work folder.
fs::path Fresh(const std::string& name) {
  const fs::path d = Work() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path WriteScript(const std::string& name, const json& script) {
  const fs::path file = Work() / (name + ".json");
  std::ofstream(file) << script.dump(2);
  return file;
}

class DriveClientTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::error_code ec;
    fs::create_directories(Work(), ec);
    server::inproc::SeedBuiltinCache(Work() / "cache");
    server_ =
        new proc::ServerProcess(kBin, Work() / "cache", Work() / ("server-" + std::to_string(getpid()) + ".log"), {});
    ready_ = server_->WaitReady();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override { ASSERT_TRUE(ready_) << "essgraph-server did not become SERVING; see " << server_->log(); }

  /// essgraph-client ARGS against the suite's server: its exit code.
  static int Client(const std::string& args) { return server_->Client(args + " >/dev/null").exit_code; }

  static proc::ServerProcess* server_;
  static bool ready_;
};
proc::ServerProcess* DriveClientTest::server_ = nullptr;
bool DriveClientTest::ready_ = false;

const std::string kWalkThenRun = (kExamples / "walk_then_run.json").string();

TEST_F(DriveClientTest, LiveSynthWritesTheClipOfTheWholePlan) {
  const fs::path whole = Fresh("synth"), live = Fresh("synth-live");
  // Live first, with a budget of its own: a plan the server has cached is sent whole (header.live false).
  ASSERT_EQ(Client("synth --dataset builtin --path " + kWalkThenRun + " --budget-ms 47 --live --out " + live.string()),
            0);
  ASSERT_EQ(Client("synth --dataset builtin --path " + kWalkThenRun + " --budget-ms 47 --out " + whole.string()), 0);
  const json a = ReadJson(whole / "report.json"), b = ReadJson(live / "report.json");
  ASSERT_TRUE(a.is_object() && b.is_object());
  EXPECT_EQ(a["live"], false);
  EXPECT_EQ(b["live"], true);
  EXPECT_GE(b["plan_updates"].get<int>(), 1);
  // The same plan (a live request is planned as the same request not live), so the same frames, segments,
  // cost and path figures (the whole request is answered from the plan the live one left in the cache).
  for (const char* k : {"frames", "frame_count", "frames_received", "planned_frames", "cost", "segments",
                        "path_error_mean_m", "path_error_max_m", "path_remaining_m", "label_mismatch_frames"})
    EXPECT_EQ(a[k], b[k]) << k;
  EXPECT_EQ(b["frame_count"], b["frames_received"]);
  EXPECT_EQ(b["path_remaining_m"], 0);  // the live plan reaches the end of the path
  // ... and the same frame files, byte for byte.
  const std::size_t n = CountFiles(whole, ".obj");
  EXPECT_EQ(n, a["frames"].get<std::size_t>());
  EXPECT_EQ(CountFiles(live, ".obj"), n);
  for (const auto& e : fs::directory_iterator(whole))
    if (e.path().extension() == ".obj")
      EXPECT_EQ(proc::ReadText(e.path()), proc::ReadText(live / e.path().filename())) << e.path().filename();
}

// After a live Synthesize, the same request not live is served from the plan cache with the whole plan's
// path figures, not its first horizon's.
TEST_F(DriveClientTest, ACachedLivePlanReportsTheWholePlansPathFigures) {
  const fs::path whole = Fresh("cached-whole"), live = Fresh("cached-live");
  ASSERT_EQ(Client("synth --dataset builtin --path " + kWalkThenRun + " --budget-ms 53 --live --out " + live.string()),
            0);
  ASSERT_EQ(Client("synth --dataset builtin --path " + kWalkThenRun + " --budget-ms 53 --out " + whole.string()), 0);
  const json a = ReadJson(whole / "report.json"), b = ReadJson(live / "report.json");
  for (const char* k : {"path_error_mean_m", "path_error_max_m", "path_remaining_m", "label_mismatch_frames"})
    EXPECT_EQ(a[k], b[k]) << k;
}

TEST_F(DriveClientTest, AScriptOfPathBehaviourAndStopIsAcceptedWithContinuousTakeovers) {
  const fs::path out = Fresh("drive");
  const json path = {{"points", {{0, 0, 0}, {0, 0, 3}, {2, 0, 6}}},
                     {"behaviours", {{{"label", "walk"}, {"from_m", 0}}}},
                     {"relative", true}};
  const fs::path script = WriteScript(
      "drive-script",
      {{"commands",
        {{{"at_s", 1.0}, {"path", path}}, {{"at_s", 2.0}, {"behaviour", "run"}}, {{"at_s", 3.0}, {"stop", true}}}}});
  ASSERT_EQ(Client("drive --dataset builtin --path " + kWalkThenRun + " --script " + script.string() + " --out " +
                   out.string()),
            0)
      << "see " << server_->log();
  const json r = ReadJson(out / "report.json");
  ASSERT_TRUE(r.is_object());
  EXPECT_EQ(r["live"], true);
  EXPECT_EQ(r["frame_count"], r["frames_received"]);
  EXPECT_EQ(r["frames"], r["frame_count"]);  // the plan as finally streamed: every planned frame arrived
  EXPECT_EQ(CountFiles(out, ".obj"), r["frame_count"].get<std::size_t>());
  ASSERT_EQ(r["steers"].size(), 3u);
  std::uint32_t previous = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    const json& s = r["steers"][i];
    EXPECT_EQ(s["command_id"], i);
    EXPECT_EQ(s["sent"], true) << s.dump();
    EXPECT_EQ(s["accepted"], true) << s.dump();
    EXPECT_EQ(s["code"], 0);
    // Each takes over after the frames already received when it was sent, and its frame came.
    const std::uint32_t at = s["takes_over_at"];
    EXPECT_GE(at, static_cast<std::uint32_t>(s["sent_at_s"].get<double>() * 30)) << s.dump();
    EXPECT_GT(at, previous);
    previous = at;
    // A stop that finds the character standing already (the plan went through the idle clip) ends the
    // stream where it is: no frame of its own.
    const bool ends_here =
        i == 2 && at == r["frame_count"].get<std::uint32_t>() && r["segments"].back()["label"] == "idle";
    if (ends_here) continue;
    EXPECT_TRUE(s["steer_ms"].is_number()) << s.dump();
    for (const char* k : {"at_s", "takes_over_at", "code", "message", "steer_ms", "search_ms"})
      EXPECT_TRUE(s.contains(k)) << k;
  }
  EXPECT_LE(previous, r["frame_count"].get<std::uint32_t>());
  EXPECT_EQ(r["segments"].back()["label"], "idle") << "stop ends standing";
  const json& c = r["continuity"];
  EXPECT_EQ(c["ok"], true) << c.dump();
  EXPECT_EQ(c["failures"], 0);
  EXPECT_EQ(c["at_takeover"].size(), 3u);
  for (const json& t : c["at_takeover"])
    if (t["index"] != r["frame_count"]) EXPECT_EQ(t["measured"], true) << t.dump();
  for (const char* k : {"max_root_step_m", "max_vertex_step_m", "max_root_step_at_takeover_m",
                        "max_vertex_step_at_takeover_m", "root_bound_m", "vertex_bound_m"})
    EXPECT_TRUE(c[k].is_number()) << k;
}

TEST_F(DriveClientTest, ARefusedCommandIsReportedAndTheStreamGoesOn) {
  const fs::path out = Fresh("drive-refused");
  const fs::path script = WriteScript("drive-refused", {{"commands", {{{"at_s", 0.5}, {"behaviour", "fly"}}}}});
  ASSERT_EQ(Client("drive --dataset builtin --path " + kWalkThenRun + " --script " + script.string() + " --out " +
                   out.string()),
            0);
  const json r = ReadJson(out / "report.json");
  ASSERT_TRUE(r.is_object());
  ASSERT_EQ(r["steers"].size(), 1u);
  EXPECT_EQ(r["steers"][0]["answered"], true);
  EXPECT_EQ(r["steers"][0]["accepted"], false);
  EXPECT_EQ(r["steers"][0]["code_name"], "INVALID_ARGUMENT") << r["steers"][0].dump();
  EXPECT_FALSE(r["steers"][0]["message"].get<std::string>().empty());
  EXPECT_TRUE(r["steers"][0]["steer_ms"].is_null());
  EXPECT_EQ(r["continuity"]["at_takeover"].size(), 0u);
  EXPECT_EQ(r["frame_count"], r["frames_received"]);
  EXPECT_GT(r["frame_count"].get<int>(), 30);  // the opening plan played out
}

TEST_F(DriveClientTest, AMalformedScriptIsRefusedBeforeConnecting) {
  const fs::path script =
      WriteScript("drive-bad", {{"commands", {{{"at_s", 1}, {"stop", true}, {"behaviour", "run"}}}}});
  const proc::Run r =
      proc::Shell("(" + kBin.client + " --server 127.0.0.1:1 drive --dataset builtin --path " + kWalkThenRun +
                      " --script " + script.string() + " --out " + Fresh("drive-bad").string() + " 2>&1)",
                  Work() / "bad.log");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("INVALID_ARGUMENT"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("commands[0]"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace essgraph
