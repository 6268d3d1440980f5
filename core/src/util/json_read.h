// Internal: JSON read from files (the META chunks of .esd/.esg, dataset manifests, template rigs).
// (essgraph/base/json_error.h says where a text stops being JSON.) JsonNumber reads numbers into C++ arithmetic types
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

#include "essgraph/base/json_error.h"
#include "util/text_guard.h"

namespace essgraph::json_read {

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
