// An essgraph server in the test process on a free loopback port, its graph cache seeded from the ctest
// fixture's graph of the built-in character (so a test does not build it again; the server still
// verifies it before use), waited for until every graph is ready.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/util/file_util.h"
#include "essgraph/v1/essgraph.pb.h"
#include "server.h"

namespace essgraph::server::inproc {

/// The fixture's graph of the built-in character (tests/CMakeLists.txt: build_builtin_graph).
inline std::filesystem::path SeedGraph() {
  return std::filesystem::path(ESSGRAPH_E2E_CACHE_DIR).parent_path() / "builtin_default.esg";
}

/// Copies the seed into `cache_dir` under the name the registry looks for, unless it is there already.
inline void SeedBuiltinCache(const std::filesystem::path& cache_dir) {
  std::error_code ec;
  std::filesystem::create_directories(cache_dir, ec);
  auto ds = LoadDataset("builtin");
  if (!ds.ok()) return;
  const auto target = cache_dir / ("builtin-" + HexU64(DatasetContentHash(*ds)) + ".esg");
  if (std::filesystem::exists(SeedGraph()) && !std::filesystem::exists(target)) {
    // Copy then rename: test processes run in parallel (ctest -j) never read a half-copied file.
    const auto tmp = cache_dir / (target.filename().string() + ".seed" + std::to_string(::getpid()));
    std::filesystem::copy_file(SeedGraph(), tmp, std::filesystem::copy_options::overwrite_existing, ec);
    if (!ec) std::filesystem::rename(tmp, target, ec);
  }
}

/// Starts a server on 127.0.0.1:0 with the e2e cache (seeded) and waits (bounded, 2 minutes) until
/// every graph is ready and health says so. `o.listen` and `o.cache_dir` are filled in here.
inline StatusOr<std::unique_ptr<EssGraphServer>> StartSeededServer(ServerOptions o) {
  o.listen = "127.0.0.1:0";
  o.cache_dir = std::string(ESSGRAPH_E2E_CACHE_DIR);
  SeedBuiltinCache(o.cache_dir);
  auto s = EssGraphServer::Start(o);
  if (!s.ok()) return s.status();
  for (int i = 0; i < 1200 && !(*s)->registry().AllReady(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  if (!(*s)->registry().AllReady())
    return UnavailableError("the server's graphs did not become ready within 2 minutes");
  (*s)->UpdateHealth();
  return s;
}

/// A request for the built-in character to walk `length` metres straight along +z.
inline v1::SynthesizeRequest WalkRequest(double length) {
  v1::SynthesizeRequest r;
  r.set_dataset("builtin");
  auto* p = r.mutable_path();
  for (double z : {0.0, length}) {
    auto* pt = p->add_points();
    pt->set_x(0);
    pt->set_y(0);
    pt->set_z(z);
  }
  auto* b = p->add_behaviours();
  b->set_label("walk");
  b->set_from_m(0);
  b->set_to_m(length);
  return r;
}

inline std::shared_ptr<grpc::Channel> ChannelTo(const EssGraphServer& s, const grpc::ChannelArguments& args = {}) {
  return grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(s.port()), grpc::InsecureChannelCredentials(), args);
}

/// Base of a test suite that shares one seeded server (StartSeededServer with `Suite::Options()`, by
/// default ServerOptions()) and a channel to it, from before the suite's first test to after its last.
template <class Suite>
class SharedServerTest : public ::testing::Test {
 public:
  static ServerOptions Options() { return {}; }
  static void SetUpTestSuite() {
    auto s = StartSeededServer(Suite::Options());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(*s);
    channel_ = ChannelTo(*server_);
  }
  static void TearDownTestSuite() {
    channel_.reset();
    server_.reset();
  }

 protected:
  inline static std::unique_ptr<EssGraphServer> server_;
  inline static std::shared_ptr<grpc::Channel> channel_;
};

}  // namespace essgraph::server::inproc
