// Where a text stops being JSON, for error messages: "not valid JSON at line L, column C (byte B)".
// Header-only (essgraph::base; nlohmann's header-only parser): every reader of JSON text (core's file
// readers, the constraint files, the server's configs, the clients' scripts and mixes) says the same.
#pragma once

#include <algorithm>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

namespace essgraph {

inline std::string JsonErrorPosition(std::string_view text, std::size_t byte) {
  byte = std::min(byte, text.size());
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + byte, '\n'));
  const std::size_t line_start = text.rfind('\n', byte == 0 ? 0 : byte - 1);
  const std::size_t column = line_start == std::string_view::npos || byte == 0 ? byte : byte - line_start - 1;
  return "not valid JSON at line " + std::to_string(line) + ", column " + std::to_string(column) + " (byte " +
         std::to_string(byte) + ")";
}

/// The text as JSON; otherwise nothing, and *error says where the text stops being JSON (or that a
/// number is out of range, 1e400).
inline std::optional<nlohmann::json> ParseJsonText(std::string_view text, std::string* error) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    *error = JsonErrorPosition(text, e.byte);
  } catch (const nlohmann::json::exception&) {
    *error = "not valid JSON (a number out of range)";
  }
  return std::nullopt;
}

}  // namespace essgraph
