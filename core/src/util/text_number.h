// Internal: the one scanner of numbers in text, shared by the readers of OBJ/OFF (data/mesh_io.cpp), BVH
// (data/bvh.cpp) and template meshes (data/retarget.cpp). std::from_chars underneath: locale-free,
// exact (correctly rounded), and it never allocates.
//
// One rule for all readers: a floating-point number may start with '+' (which std::from_chars does not
// take; files written by other tools have it), an integer may not; an out-of-range value is rejected.
#pragma once

#include <charconv>
#include <optional>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace essgraph::text_number {

/// Reads a number of type T (floating-point or integer) at the start of [first, last), no leading
/// white space. Returns the end of the number, or nullptr (out left as it was) if there is none.
template <class T>
inline const char* ScanNumber(const char* first, const char* last, T& out) {
  static_assert(std::is_arithmetic_v<T>);
  if constexpr (std::is_floating_point_v<T>) {
    if (first < last && *first == '+') ++first;
  }
  const auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec != std::errc() || ptr == first) return nullptr;
  return ptr;
}

/// The whole of s as a number of type T (nothing before or after it), or nothing.
template <class T>
inline std::optional<T> ParseNumber(std::string_view s) {
  T v{};
  const char* const end = s.data() + s.size();
  const char* const stop = ScanNumber(s.data(), end, v);
  if (stop == nullptr || stop != end) return std::nullopt;  // (an empty view's end may be nullptr)
  return v;
}

}  // namespace essgraph::text_number
