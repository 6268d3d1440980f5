// Internal: what every reader of untrusted files does with text before it parses it or quotes it.
//  - SkipUtf8Bom: a UTF-8 byte-order mark at the start of a text file is not content (editors on
//    Windows write one); without this, the first line of an OBJ or BVH file would not parse.
//  - Printable: bytes of a file quoted in an error message, with every byte that is not printable
//    ASCII written as \xNN and the text cut at `max_chars`, so that a binary file cannot put control
//    characters or megabytes into a log line.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace essgraph::text_guard {

inline constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

inline std::string_view SkipUtf8Bom(std::string_view text) {
  return text.substr(0, kUtf8Bom.size()) == kUtf8Bom ? text.substr(kUtf8Bom.size()) : text;
}

inline std::string Printable(std::string_view s, std::size_t max_chars = 64) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (out.size() >= max_chars) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out.push_back(static_cast<char>(c));
    } else {
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 15]);
    }
  }
  return out;
}

}  // namespace essgraph::text_guard
