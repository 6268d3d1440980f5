// The server's graph cache: a restart reuses it; a truncated file is detected and rebuilt, never served.
#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/util/file_util.h"
#include "registry.h"
#include "status_matchers.h"

namespace essgraph::server {
namespace {

namespace fs = std::filesystem;

bool WaitReady(DatasetRegistry& r) {
  for (int i = 0; i < 1800 && !r.AllReady(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  return r.AllReady();
}

TEST(GraphCache, TruncatedCacheIsRebuiltAndARestartReusesIt) {
  const fs::path dir = fs::path(ESSGRAPH_E2E_CACHE_DIR).parent_path() / "cache-test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto ds = LoadDataset("builtin");
  ASSERT_TRUE(ds.ok());
  const fs::path file = dir / ("builtin-" + HexU64(DatasetContentHash(*ds)) + ".esg");
  // A truncated cache file (what a crash during a non-atomic write would leave).
  const fs::path seed = fs::path(ESSGRAPH_E2E_CACHE_DIR).parent_path() / "builtin_default.esg";
  if (fs::exists(seed)) {
    auto bytes = ReadFileBytes(seed);
    ASSERT_TRUE(bytes.ok());
    ASSERT_TRUE(AtomicWriteFile(file, std::span(bytes->data(), bytes->size() / 2)).ok());
  } else {
    ASSERT_TRUE(AtomicWriteFile(file, std::string("not a graph")).ok());
  }
  {
    DatasetRegistry r(dir);
    ASSERT_TRUE(r.Add("builtin", "builtin").ok());
    r.StartBuilding();
    ASSERT_TRUE(WaitReady(r));
    auto ready = r.Ready("builtin");
    ASSERT_TRUE(ready.ok());
    EXPECT_FALSE((*ready)->from_cache) << "a truncated cache is never served";
  }
  auto rewritten = ReadGraphFile(file);
  ASSERT_TRUE(rewritten.ok()) << "the rebuilt graph replaced the broken file: " << rewritten.status().ToString();
  {
    DatasetRegistry r(dir);
    ASSERT_TRUE(r.Add("builtin", "builtin").ok());
    r.StartBuilding();
    ASSERT_TRUE(WaitReady(r));
    auto ready = r.Ready("builtin");
    ASSERT_TRUE(ready.ok());
    EXPECT_TRUE((*ready)->from_cache) << "a restart reuses the cache";
    EXPECT_EQ((*ready)->graph.graph.edges, rewritten->graph.edges);
  }
  // Unknown datasets and a dataset whose graph is still building get NOT_FOUND and UNAVAILABLE.
  DatasetRegistry building(dir / "empty");
  ASSERT_TRUE(building.Add("builtin", "builtin").ok());
  EXPECT_THAT(building.Ready("builtin").status(), StatusIs(StatusCode::kUnavailable)) << "not started: still building";
  EXPECT_THAT(building.Ready("nope").status(), StatusIs(StatusCode::kNotFound));
}

}  // namespace
}  // namespace essgraph::server
