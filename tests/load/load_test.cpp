// essgraph-load against a real essgraph-server subprocess, at small scale (issue 6): loopback only,
// bounded request counts, a few seconds each. Assertions are on counts and states read from
// essgraph-load's --json report and `essgraph-client stats --json`, never on times.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "subprocess.h"

namespace {

namespace fs = std::filesystem;
using essgraph::proc::Run;
using nlohmann::json;

const essgraph::proc::Binaries kBin{ESSGRAPH_SERVER_BIN, ESSGRAPH_CLIENT_BIN, ESSGRAPH_CLI_BIN};
const std::string kLoad = ESSGRAPH_LOAD_BIN;
const fs::path kWork = ESSGRAPH_LOAD_TEST_DIR;    // cache and logs, in the build tree
const fs::path kSeed = ESSGRAPH_LOAD_SEED_GRAPH;  // the ctest fixture's graph of the built-in character
const fs::path kExamples = ESSGRAPH_EXAMPLES_DIR;

std::string PathJson() { return (kExamples / "walk_then_run.json").string(); }
std::string PosesJson() { return (kExamples / "poses.json").string(); }

/// Where the commands' stderr goes (one file per test process).
fs::path CommandsLog() { return kWork / ("commands-" + std::to_string(getpid()) + ".log"); }

/// Runs a shell command; stdout is captured, stderr appended to the test log.
Run Shell(const std::string& cmd) { return essgraph::proc::Shell(cmd, CommandsLog()); }

/// An essgraph-server subprocess on a free loopback port, its cache (kWork/cache) seeded from the
/// fixture's graph; one log per test process (ctest -j runs several servers at once).
class ServerProcess : public essgraph::proc::ServerProcess {
 public:
  ServerProcess(std::vector<std::string> extra, const std::string& name)
      : essgraph::proc::ServerProcess(kBin, Seeded(kWork / "cache"),
                                      kWork / (name + "-" + std::to_string(getpid()) + ".log"), std::move(extra)) {}

 private:
  static fs::path Seeded(const fs::path& cache) {
    essgraph::proc::SeedCache(kBin, cache, kSeed, CommandsLog());
    return cache;
  }
};

/// Runs essgraph-load with --json against `server`; the parsed report (or a json null and a failure).
json Load(const ServerProcess& server, const std::string& args) {
  const Run r = Shell(kLoad + " --server " + server.address() + " --json --server-pid " + std::to_string(server.pid()) +
                      " " + args);
  EXPECT_EQ(r.exit_code, 0) << "essgraph-load " << args << " (see " << CommandsLog().string() << ")";
  json j = json::parse(r.out, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << r.out;
  return j.is_discarded() ? json() : j;
}

class LoadTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::error_code ec;
    fs::create_directories(kWork, ec);
    server_ = new ServerProcess({}, "server");
    ready_ = server_->WaitReady();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override { ASSERT_TRUE(ready_) << "essgraph-server did not become SERVING; see " << server_->log(); }
  static ServerProcess* server_;
  static bool ready_;
};
ServerProcess* LoadTest::server_ = nullptr;
bool LoadTest::ready_ = false;

TEST_F(LoadTest, BoundedRequestsOverTwoConnectionsAllSucceed) {
  const auto before = server_->Stats();
  ASSERT_TRUE(before);
  const json j = Load(
      *server_, "--path " + PathJson() + " --poses " + PosesJson() + " --concurrency 8 --connections 2 --requests 32");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 32);
  EXPECT_TRUE(j["failed"].empty()) << j["failed"].dump() << " " << j["failed_examples"].dump();
  EXPECT_EQ(j["cancelled"], 0);
  EXPECT_EQ(j["interrupted"], 0);
  EXPECT_EQ(j["concurrency"], 8);
  EXPECT_GT(j["frames"].get<std::uint64_t>(), 32u);
  EXPECT_GT(j["frames_per_s"].get<double>(), 0);
  EXPECT_GT(j["mb_per_s"].get<double>(), 0);
  for (const char* k : {"ttff_ms", "gap_ms"})
    for (const char* q : {"p50", "p90", "p99", "max"}) EXPECT_TRUE(j[k].contains(q)) << k << "." << q;
  EXPECT_EQ(j["ttff_ms"]["count"], 32);  // one first frame per stream
  EXPECT_GT(j["rss_start_bytes"].get<std::int64_t>(), 0);
  EXPECT_GT(j["rss_end_bytes"].get<std::int64_t>(), 0);
  EXPECT_EQ(server_->OpenStreamsSettled(), 0);
  // Every stream named its dataset in the routing header (x-essgraph-dataset, for Envoy's ring hash).
  const auto after = server_->Stats();
  ASSERT_TRUE(after);
  EXPECT_EQ(
      (*after)["dataset_header_streams"].get<std::int64_t>() - (*before)["dataset_header_streams"].get<std::int64_t>(),
      32);
}

TEST_F(LoadTest, DecodeAndFrameRangeCountEveryFrame) {
  const json j = Load(*server_, "--poses " + PosesJson() + " --concurrency 2 --requests 4 --frames 12 --decode");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 4);
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  EXPECT_EQ(j["frames"], 48);
  EXPECT_EQ(j["decoded_frames"], 48);
}

TEST_F(LoadTest, CancelledStreamsLeaveNoOpenStream) {
  const json j = Load(*server_, "--path " + PathJson() + " --concurrency 8 --requests 50 --cancel-after 5");
  ASSERT_TRUE(j.is_object());
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  EXPECT_EQ(j["ok"].get<std::uint64_t>() + j["cancelled"].get<std::uint64_t>(), 50u);
  EXPECT_GE(j["cancelled"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(server_->OpenStreamsSettled(), 0);
}

TEST_F(LoadTest, RandomCancelPointsIncludingBeforeTheHeaderLeaveNoOpenStream) {
  const json j =
      Load(*server_, "--path " + PathJson() + " --poses " + PosesJson() +
                         " --concurrency 16 --connections 4 --requests 80 --cancel-after 40 --cancel-random --seed 7");
  ASSERT_TRUE(j.is_object());
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  EXPECT_EQ(j["ok"].get<std::uint64_t>() + j["cancelled"].get<std::uint64_t>(), 80u);
  EXPECT_EQ(server_->OpenStreamsSettled(), 0);
  EXPECT_TRUE(server_->Alive());
}

TEST_F(LoadTest, SlowReadersAndNormalClientsWithDurationAndRamp) {
  // 4 slow readers (30 fps) and 4 normal readers for 2 s: streams still open at the end are cut, which is
  // not a failure; both groups report frames.
  const json j =
      Load(*server_, "--poses " + PosesJson() +
                         " --concurrency 8 --connections 2 --slow-readers 4 --slow-fps 30 --duration 2 --ramp 0.5");
  ASSERT_TRUE(j.is_object());
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  ASSERT_TRUE(j["groups"].contains("slow"));
  ASSERT_TRUE(j["groups"].contains("normal"));
  EXPECT_GT(j["groups"]["slow"]["frames"].get<std::uint64_t>(), 0u);
  EXPECT_GT(j["groups"]["normal"]["frames"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["groups"]["slow"]["started"], 4);  // a slow stream outlasts 2 s: one each, cut at the end
  EXPECT_EQ(server_->OpenStreamsSettled(), 0);
}

TEST_F(LoadTest, TargetRateBoundsTheRequests) {
  const json j = Load(*server_, "--poses " + PosesJson() + " --concurrency 4 --requests 6 --rate 20 --frames 5");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 6);
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
}

TEST_F(LoadTest, MixFileWithBothConstraintKinds) {
  const fs::path mix = kWork / "mix.json";
  std::ofstream(mix) << json::array({{{"dataset", "builtin"}, {"path", PathJson()}, {"weight", 1}, {"frames", 10}},
                                     {{"dataset", "builtin"}, {"poses", PosesJson()}, {"weight", 3}, {"frames", 10}}})
                            .dump();
  const json j = Load(*server_, "--mix " + mix.string() + " --concurrency 4 --requests 12");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 12);
  EXPECT_EQ(j["frames"], 120);
  EXPECT_EQ(j["templates"].size(), 2u);
}

TEST_F(LoadTest, VariedRequestsAreAllPlannedAndServed) {
  // --vary makes every request distinct (turned / scaled path, scaled pose times): all still valid.
  const json j = Load(
      *server_, "--path " + PathJson() + " --poses " + PosesJson() + " --vary --concurrency 4 --requests 12 --seed 3");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 12);
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  EXPECT_EQ(j["options"]["vary"], true);
}

TEST_F(LoadTest, UnknownDatasetIsCountedAsNotFound) {
  const json j = Load(*server_, "--dataset no-such-dataset --poses " + PosesJson() + " --concurrency 2 --requests 4");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 0);
  EXPECT_EQ(j["failed"], json({{"NOT_FOUND", 4}}));
}

TEST_F(LoadTest, ABurstOfLiveStreamsRunsOneStreamPerSlot) {
  const json j = Load(*server_, "--path " + PathJson() + " --burst --live --concurrency 4 --connections 2");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["started"], 4);
  EXPECT_EQ(j["ok"], 4);
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  EXPECT_EQ(j["options"]["burst"], true);
  EXPECT_EQ(j["options"]["live"], true);
  EXPECT_EQ(j["ttff_ms"]["count"], 4);
  EXPECT_GT(j["frames"].get<std::uint64_t>(), 4u * 30);  // counted to the end, header.frame_count is 0
  for (const char* q : {"p50", "p90", "p99", "max"}) EXPECT_TRUE(j["gap_ms"].contains(q)) << q;
  EXPECT_EQ(server_->OpenStreamsSettled(), 0);
}

TEST_F(LoadTest, SteeredStreamsReportSteerLatencyAndContinuity) {
  const json j = Load(*server_, "--path " + PathJson() + " --steer-every 2 --concurrency 2 --requests 2 --seed 5");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], 2);
  EXPECT_TRUE(j["failed"].empty()) << j["failed_examples"].dump();
  EXPECT_GE(j["steers"].get<std::uint64_t>(), 2u);  // at least one per stream (a ~13 m path, every 2 s)
  EXPECT_EQ(j["steers_refused"], 0);
  for (const char* q : {"p50", "p99", "max"}) EXPECT_TRUE(j["steer_ms"][q].is_number()) << q;
  EXPECT_EQ(j["steer_ms"]["count"], j["steers"]);  // every accepted steer's takeover frame arrived
  EXPECT_EQ(j["takeovers_checked"], j["steers"]);
  EXPECT_EQ(j["continuity_failures"], 0);
  EXPECT_EQ(j["options"]["steer_every_s"], 2.0);
  EXPECT_EQ(j["decoded_frames"], j["frames"]);  // steering decodes every frame
  for (const char* q : {"p50", "p90", "p99", "max"}) EXPECT_TRUE(j["gap_ms"].contains(q)) << q;
  EXPECT_EQ(server_->OpenStreamsSettled(), 0);
}

TEST_F(LoadTest, BadCommandLinesAreRefusedBeforeConnecting) {
  EXPECT_EQ(
      Shell(kLoad + " --server 127.0.0.1:1 --poses " + PosesJson() + " --concurrency 2 --slow-readers 3 --slow-fps 5")
          .exit_code,
      2);
  EXPECT_EQ(Shell(kLoad + " --server 127.0.0.1:1 --concurrency 2").exit_code, 2);  // no request given
  EXPECT_EQ(Shell(kLoad + " --server 127.0.0.1:1 --path " + (kWork / "missing.json").string()).exit_code, 1);
  // --burst starts everything at once: no warm-up, ramp or rate; --steer-every needs a positive period and paths.
  for (const std::string bad : {"--burst --warmup 1", "--burst --warmup 0", "--burst --ramp 2", "--burst --rate 5",
                                "--steer-every 0", "--steer-every -1"})
    EXPECT_EQ(Shell(kLoad + " --server 127.0.0.1:1 --path " + PathJson() + " " + bad).exit_code, 2) << bad;
  EXPECT_EQ(Shell(kLoad + " --server 127.0.0.1:1 --poses " + PosesJson() + " --steer-every 2").exit_code, 2);
}

// A second server whose admission cap (4) is below the generator's concurrency (8).
TEST(LoadAdmissionTest, OverTheCapTheExcessGetsResourceExhaustedAndNothingElse) {
  std::error_code ec;
  fs::create_directories(kWork, ec);
  ServerProcess server({"--max-streams", "4"}, "server-cap4");
  ASSERT_TRUE(server.WaitReady()) << "see " << server.log();
  // Every admitted stream is read at 10 fps for 20 frames (about 2 s), so all 8 calls meet 4 open streams.
  const json j = Load(
      server, "--poses " + PosesJson() + " --concurrency 8 --requests 8 --slow-readers 8 --slow-fps 10 --frames 20");
  ASSERT_TRUE(j.is_object());
  const std::uint64_t ok = j["ok"], failed = j["failed_total"];
  EXPECT_EQ(ok + failed, 8u);
  EXPECT_GE(ok, 1u);
  EXPECT_GE(failed, 1u);
  for (const auto& [code, n] : j["failed"].items()) EXPECT_EQ(code, "RESOURCE_EXHAUSTED") << n;
  EXPECT_EQ(j["server_max_streams"], 4);
  // Closed loop over the cap: rejected slots retry at once, so rejections pile up; still nothing else.
  const json k =
      Load(server, "--poses " + PosesJson() + " --concurrency 12 --connections 3 --requests 60 --frames 30 --ramp 0.5");
  ASSERT_TRUE(k.is_object());
  EXPECT_EQ(k["ok"].get<std::uint64_t>() + k["failed_total"].get<std::uint64_t>(), 60u);
  EXPECT_GE(k["ok"].get<std::uint64_t>(), 1u);
  for (const auto& [code, n] : k["failed"].items()) EXPECT_EQ(code, "RESOURCE_EXHAUSTED") << n;
  EXPECT_EQ(server.OpenStreamsSettled(), 0);
  EXPECT_TRUE(server.Alive());
  EXPECT_EQ(server.Stop(), 0);  // graceful SIGTERM: nothing crashed
}

}  // namespace
