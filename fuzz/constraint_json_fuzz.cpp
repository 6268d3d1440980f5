// libFuzzer harness: the constraint-file parser (essgraph::constraint_json) that core and the thin clients
// share; the first byte picks a path or a poses file.
#include <cstddef>
#include <cstdint>
#include <string>

#include "essgraph/constraint_json/constraint_json.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1)
    (void)essgraph::constraint_json::ParsePoses(text, [](std::size_t, const std::string&) { return std::string(); });
  else
    (void)essgraph::constraint_json::ParsePath(text);
  return 0;
}
