// Golden files: bytes a test produces, compared byte for byte with a file committed in the source tree,
// so that a format change nobody meant fails. Regenerate on purpose with ESSGRAPH_REGENERATE_GOLDEN=1
// (the test then writes the file and passes); review the diff before committing it.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace essgraph::testing {

inline bool RegenerateGolden() {
  const char* v = std::getenv("ESSGRAPH_REGENERATE_GOLDEN");
  return v != nullptr && std::string(v) == "1";
}

/// Regenerating: writes `bytes` to `path` and returns nothing. Otherwise: the stored bytes, or nothing
/// (and a test failure) when the file is missing.
inline std::optional<std::string> StoredGoldenOrRegenerate(const std::filesystem::path& path, std::string_view bytes) {
  if (RegenerateGolden()) {
    std::filesystem::create_directories(path.parent_path());
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    EXPECT_TRUE(f.good()) << "cannot write " << path;
    std::printf("[ golden   ] wrote %s (%zu bytes)\n", path.c_str(), bytes.size());
    return std::nullopt;
  }
  std::ifstream f(path, std::ios::binary);
  if (!f.good()) {
    ADD_FAILURE() << "missing golden file " << path << " (regenerate with ESSGRAPH_REGENERATE_GOLDEN=1)";
    return std::nullopt;
  }
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

/// Compares `bytes` with the file at `path` (or writes it when regenerating). Returns the stored bytes,
/// for a check that they still decode; empty when regenerating or when the file is missing.
inline std::vector<std::uint8_t> CompareGoldenBytes(const std::filesystem::path& path,
                                                    const std::vector<std::uint8_t>& bytes) {
  const auto stored =
      StoredGoldenOrRegenerate(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  if (!stored) return {};
  const std::vector<std::uint8_t> golden(stored->begin(), stored->end());
  EXPECT_EQ(bytes, golden) << path.filename().string() << ": encoding changed (" << bytes.size() << " bytes vs "
                           << golden.size() << " golden); if intended, regenerate with ESSGRAPH_REGENERATE_GOLDEN=1 "
                           << "and review";
  return golden;
}

}  // namespace essgraph::testing
