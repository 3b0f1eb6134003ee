// Internal helpers shared by the text readers (measurement log, road, truck file): splitting a
// file into lines and fields robustly, and parsing one field as a finite number with an error
// that says where and why. Not a public API: only the readers in formats/ include it.
//
// Robustness rules applied everywhere: a UTF-8 byte order mark at the start is dropped, "\r\n"
// and "\n" both end a line, a missing final newline is fine, and spaces and tabs around a field
// are ignored. Line numbers are 1-based physical lines of the file.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "formats/errors.h"

namespace longhaul::text {

// One physical line of a file, without its line ending.
struct Line {
  std::size_t number = 0;  // 1-based
  std::string_view text;
};

inline constexpr std::string_view kUtf8ByteOrderMark = "\xEF\xBB\xBF";

// Drops a UTF-8 byte order mark at the start of `text`.
inline std::string_view StripByteOrderMark(std::string_view text) {
  if (text.substr(0, kUtf8ByteOrderMark.size()) == kUtf8ByteOrderMark) {
    text.remove_prefix(kUtf8ByteOrderMark.size());
  }
  return text;
}

// Splits text into lines ("\n" or "\r\n" endings; no final newline needed). The views point into
// `text`, which must outlive them.
inline std::vector<Line> SplitLines(std::string_view text) {
  text = StripByteOrderMark(text);
  std::vector<Line> lines;
  std::size_t number = 1;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back({number++, line});
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

inline bool IsBlankChar(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v'; }

// `text` without the spaces and tabs around it.
inline std::string_view Trim(std::string_view text) {
  while (!text.empty() && IsBlankChar(text.front())) text.remove_prefix(1);
  while (!text.empty() && IsBlankChar(text.back())) text.remove_suffix(1);
  return text;
}

inline bool IsBlank(std::string_view text) { return Trim(text).empty(); }

// Splits a line at every `separator`; each field is trimmed. An empty line gives one empty field.
inline std::vector<std::string_view> SplitFields(std::string_view line, char separator = ',') {
  std::vector<std::string_view> fields;
  while (true) {
    const std::size_t end = line.find(separator);
    fields.push_back(Trim(line.substr(0, end)));
    if (end == std::string_view::npos) break;
    line.remove_prefix(end + 1);
  }
  return fields;
}

// The shortest text that reads back to `value` (for messages).
inline std::string FormatShortest(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

// Why a field is not a finite number, or "" if it is one; `value` receives the number.
// Accepts what std::from_chars accepts in general format (e.g. "12", "-0.5", "1e-3") plus an
// optional leading '+'. The whole field must be the number.
inline std::string ParseFiniteNumber(std::string_view field, double* value) {
  if (field.empty()) return "the field is empty (write a number)";
  std::string_view digits = field;
  if (digits.size() > 1 && digits.front() == '+' && digits[1] != '-' && digits[1] != '+') {
    digits.remove_prefix(1);
  }
  double parsed = 0.0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), parsed);
  const std::string quoted = "'" + std::string(field) + "'";
  if (error != std::errc() && error != std::errc::result_out_of_range) {
    return quoted + " is not a number";
  }
  if (end != digits.data() + digits.size()) return quoted + " is not a number";
  if (error == std::errc::result_out_of_range) {
    // from_chars reports overflow and underflow alike and leaves `parsed` unset; strtod tells
    // them apart (±HUGE_VAL on overflow, a tiny or zero value on underflow, which is fine).
    parsed = std::strtod(std::string(digits).c_str(), nullptr);
    if (!std::isfinite(parsed)) {
      return "value is not finite (" + std::string(field) +
             " overflows a double); write a finite number";
    }
  }
  if (!std::isfinite(parsed)) {
    return "value is not finite (" + std::string(field) + "); write a finite number";
  }
  *value = parsed;
  return "";
}

// The 1-based character column of `part` inside `line` (both views into the same text); UTF-8
// continuation bytes do not count, so a multi-byte character is one column.
inline std::size_t ColumnOf(std::string_view line, std::string_view part) {
  std::size_t column = 1;
  for (const char* c = line.data(); c < part.data(); ++c) {
    if ((static_cast<unsigned char>(*c) & 0xC0) != 0x80) ++column;
  }
  return column;
}

}  // namespace longhaul::text
