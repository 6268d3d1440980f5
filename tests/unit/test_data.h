// Locating real third-party data for tests: read in place, never copied into the repository.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace essgraph::testing {

/// The ../shared/data folder: $ESSGRAPH_SHARED_DATA, else the path CMake was configured with.
inline std::filesystem::path SharedData() {
  const char* p = std::getenv("ESSGRAPH_SHARED_DATA");
  return p ? std::filesystem::path(p) : std::filesystem::path(ESSGRAPH_SHARED_DATA_DEFAULT);
}
/// Where the ctest fixture extracted the archives: $ESSGRAPH_TEST_DATA, else the build tree's testdata.
inline std::filesystem::path ExtractedData() {
  const char* p = std::getenv("ESSGRAPH_TEST_DATA");
  return p ? std::filesystem::path(p) : std::filesystem::path(ESSGRAPH_TEST_DATA_DEFAULT);
}
/// The essgraph CLI binary built alongside the tests.
inline std::filesystem::path CliBinary() {
  const char* p = std::getenv("ESSGRAPH_CLI");
  return p ? std::filesystem::path(p) : std::filesystem::path(ESSGRAPH_CLI_DEFAULT);
}
/// A scratch directory unique to the running test, emptied first.
inline std::filesystem::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  auto dir = std::filesystem::temp_directory_path() / "essgraph_tests" /
             (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace essgraph::testing

/// Skips the test (with the reason) when a data path does not exist.
#define ESSGRAPH_REQUIRE_PATH(p)                                               \
  do {                                                                         \
    if ((p).empty() || !std::filesystem::exists(p))                            \
      GTEST_SKIP() << "test data not found: " << (p).string()                  \
                   << " (set ESSGRAPH_SHARED_DATA to the shared data folder)"; \
  } while (0)
