// Helpers of the JSON readers (truck files, driver files): nlohmann-json gives no positions for
// the values it parses, so errors about a key are located by a small scan of the text that
// records where each top-level key starts (it tracks strings, escapes and nesting, so a key of
// the same name inside a nested object is not mistaken for it). Parse errors carry a byte
// offset, converted here to line and column.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace longhaul::json_text {

// Case-insensitive equality, or a Levenshtein distance of at most 2: a likely typo.
bool LooksLike(const std::string& typed, const std::string& key);

// 1-based line and character column of byte `offset` in `text` (UTF-8 continuation bytes and
// a leading byte order mark do not count as characters).
struct Position {
  std::size_t line = 1;
  std::size_t column = 1;
};
Position PositionOf(std::string_view text, std::size_t offset);

// Where each key of the top-level object starts (the offset of its opening quote), in order.
struct KeyAt {
  std::string key;
  std::size_t offset;
};
std::vector<KeyAt> TopLevelKeys(std::string_view text);

// The offset of the first '[' or '{' that opens a level deeper than `max_depth`, outside strings;
// npos when the nesting stays within it. The readers call it before json::parse, whose recursion
// a deeply nested file (e.g. 300 000 '[') would otherwise overflow.
std::size_t TooDeepAt(std::string_view text, std::size_t max_depth);

// The readers' depth bound: 64 levels, far more than any of their files needs, and far from the
// stack's end in json::parse's recursion.
inline constexpr std::size_t kMaxJsonDepth = 64;

// Throws InputError at the bracket that opens level kMaxJsonDepth + 1, if there is one; `needs`
// says how deep the file's kind nests (e.g. "a truck file needs at most 5").
void CheckJsonDepth(std::string_view text, const std::string& source, const std::string& needs);

// What a reader says of its kind of file in the errors ParseJsonObject throws.
struct JsonFileKind {
  std::string name;        // e.g. "truck file"
  std::string needs;       // how deep the kind nests, for CheckJsonDepth
  std::string example;     // a small valid file, e.g. {"m": 35737}
  std::string empty_note;  // appended to the empty file's message (may be empty)
};

// The start every JSON reader shares (truck files, driver files, study specs): `text` parsed into
// its top-level object, or InputError at
//   an empty text (or only white space and a byte order mark): 0:0, "the file is empty (...)";
//   a nesting deeper than kMaxJsonDepth: CheckJsonDepth;
//   malformed JSON: the offending character, "malformed JSON: <what> (a NAME is one JSON
//     object such as EXAMPLE)";
//   a number that overflows a double (nlohmann gives no offset): the number's text,
//     "value is not finite (1e999 overflows a double); write a finite number";
//   a value other than an object: its first character, "the NAME must be a JSON object ({...}),
//     not <type>; e.g. EXAMPLE".
nlohmann::json ParseJsonObject(std::string_view text, const std::string& source,
                               const JsonFileKind& kind);

// The JSON type of a value, for messages.
std::string Describe(const nlohmann::json& value);

// nlohmann's message without its "[json.exception.parse_error.101] parse error at line L,
// column C: " prefix, which the InputError's location replaces.
std::string ParseErrorText(const std::string& what);

}  // namespace longhaul::json_text
