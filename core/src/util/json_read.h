// Internal: JSON read from files (the META chunks of .esd/.esg, dataset manifests, template rigs).
// ParseJson says where a text stops being JSON. JsonNumber reads numbers into C++ arithmetic types
// with a range check. nlohmann's own conversion is a static_cast: a value such as
// 1e39 or -1 read into an integer is undefined behaviour or wraps. JsonNumber throws
// std::out_of_range / std::invalid_argument instead, which the readers turn into a Status.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "util/text_guard.h"

namespace essgraph::json_read {

/// "not valid JSON at line L, column C (byte B)": where nlohmann's parser stopped.
inline std::string JsonErrorPosition(std::string_view text, std::size_t byte) {
  byte = std::min(byte, text.size());
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + byte, '\n'));
  const std::size_t line_start = text.rfind('\n', byte == 0 ? 0 : byte - 1);
  const std::size_t column = line_start == std::string_view::npos || byte == 0 ? byte : byte - line_start - 1;
  return "not valid JSON at line " + std::to_string(line) + ", column " + std::to_string(column) + " (byte " +
         std::to_string(byte) + ")";
}

/// The text as JSON; on a syntax error, nothing, and *error says where (JsonErrorPosition).
inline std::optional<nlohmann::json> ParseJson(std::string_view text, std::string* error) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    *error = JsonErrorPosition(text, e.byte);
  } catch (const nlohmann::json::exception& e) {  // a number out of range (1e400)
    *error = "not valid JSON: " + text_guard::Printable(e.what(), 120);
  }
  return std::nullopt;
}

/// The value as T: an integer type takes only JSON integers within its range; a floating-point type
/// takes any JSON number.
template <class T>
T JsonNumber(const nlohmann::json& v) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>);
  if (!v.is_number()) throw std::invalid_argument(std::string("expected a number, got ") + v.type_name());
  if constexpr (std::is_integral_v<T>) {
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (std::in_range<T>(u)) return static_cast<T>(u);
    } else if (v.is_number_integer()) {
      const auto i = v.get<std::int64_t>();
      if (std::in_range<T>(i)) return static_cast<T>(i);
    }
    throw std::out_of_range("number " + v.dump() + " is not an integer in " +
                            std::to_string(std::numeric_limits<T>::min()) + ".." +
                            std::to_string(std::numeric_limits<T>::max()));
  } else {
    return static_cast<T>(v.get<double>());
  }
}

/// out = JsonNumber<type of out>(v).
template <class T>
void ReadNumber(const nlohmann::json& v, T& out) {
  out = JsonNumber<T>(v);
}

/// An array of numbers, each checked as JsonNumber does.
template <class T>
std::vector<T> JsonNumbers(const nlohmann::json& v) {
  if (!v.is_array()) throw std::invalid_argument(std::string("expected an array, got ") + v.type_name());
  std::vector<T> out;
  out.reserve(v.size());
  for (const auto& x : v) out.push_back(JsonNumber<T>(x));
  return out;
}

}  // namespace essgraph::json_read
