// Checking a gnuplot script for text gnuplot would expand or run (issue 25).
#pragma once

#include <cstddef>
#include <string>

namespace longhaul::testing {

// True where every double quote, backquote and @ of `script` (comment lines aside) is inside a
// single-quoted string, and no string spans a line break: nothing gnuplot would expand or run
// (it runs `...` inside double quotes and bare words, expands @macros outside strings, and takes a
// single-quoted string literally, '' for a quote).
inline bool OnlyInsideSingleQuotes(const std::string& script) {
  bool quoted = false;
  bool comment = false;
  for (std::size_t i = 0; i < script.size(); ++i) {
    const char c = script[i];
    if (c == '\n') {
      if (quoted) return false;
      comment = false;
      continue;
    }
    if (comment) continue;
    if (!quoted && c == '#' && (i == 0 || script[i - 1] == '\n')) {
      comment = true;
    } else if (c == '\'') {
      if (quoted && i + 1 < script.size() && script[i + 1] == '\'') {
        ++i;  // '' inside a string: a quote
      } else {
        quoted = !quoted;
      }
    } else if (!quoted && (c == '"' || c == '`' || c == '@')) {
      return false;
    }
  }
  return !quoted;
}

}  // namespace longhaul::testing
