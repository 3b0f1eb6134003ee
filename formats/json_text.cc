// JSON text helpers shared by the JSON readers; see json_text.h.
#include "formats/json_text.h"

#include <algorithm>
#include <cctype>

#include "formats/errors.h"
#include "formats/text_fields.h"

namespace longhaul::json_text {

// Case-insensitive equality, or a Levenshtein distance of at most 2: a likely typo.
bool LooksLike(const std::string& typed, const std::string& key) {
  std::string a = typed;
  std::string b = key;
  for (char& c : a) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (char& c : b) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (a == b) return true;
  if (a.size() < 3 || b.size() < 3) return false;  // every short key is close to every other
  std::vector<std::size_t> previous(b.size() + 1);
  std::vector<std::size_t> current(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) previous[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    current[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      current[j] = std::min(
          {previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(previous, current);
  }
  return previous[b.size()] <= 2;
}

// 1-based line and character column of byte `offset` in `text` (UTF-8 continuation bytes and
// a leading byte order mark do not count as characters).
Position PositionOf(std::string_view text, std::size_t offset) {
  offset = std::min(offset, text.size());
  const std::string_view before = text.substr(0, offset);
  const std::size_t newline = before.rfind('\n');
  const std::size_t line_start = newline == std::string_view::npos ? 0 : newline + 1;
  std::string_view line = text.substr(line_start);
  if (line_start == 0) line = text::StripByteOrderMark(line);
  Position position;
  position.line = 1 + static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n'));
  position.column =
      text.data() + offset < line.data() ? 1 : text::ColumnOf(line, text.substr(offset));
  return position;
}

// Where each key of the top-level object starts (the offset of its opening quote), in order.
std::size_t TooDeepAt(std::string_view text, std::size_t max_depth) {
  std::size_t depth = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"') {
      ++i;
      while (i < text.size() && text[i] != '"') i += text[i] == '\\' ? 2 : 1;
    } else if (c == '{' || c == '[') {
      if (++depth > max_depth) return i;
    } else if ((c == '}' || c == ']') && depth > 0) {
      --depth;
    }
  }
  return std::string_view::npos;
}

void CheckJsonDepth(std::string_view text, const std::string& source, const std::string& needs) {
  const std::size_t deep = TooDeepAt(text, kMaxJsonDepth);
  if (deep == std::string_view::npos) return;
  const Position at = PositionOf(text, deep);
  throw InputError(source, at.line, at.column,
                   "the JSON nests arrays and objects more than " + std::to_string(kMaxJsonDepth) +
                       " levels deep here (" + needs + "); remove the extra brackets");
}

nlohmann::json ParseJsonObject(std::string_view text, const std::string& source,
                               const JsonFileKind& kind) {
  const std::string_view body = text::StripByteOrderMark(text);
  const std::size_t first = body.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) {
    throw InputError(source, 0, 0,
                     "the file is empty (a " + kind.name + " is a JSON object such as " +
                         kind.example + kind.empty_note + ")");
  }
  CheckJsonDepth(text, source, kind.needs);
  nlohmann::json document;
  try {
    document = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& error) {
    // error.byte counts the characters read, the offending one included.
    const Position at = PositionOf(text, error.byte == 0 ? 0 : error.byte - 1);
    throw InputError(source, at.line, at.column,
                     "malformed JSON: " + ParseErrorText(error.what()) + " (a " + kind.name +
                         " is one JSON object such as " + kind.example + ")");
  } catch (const nlohmann::json::out_of_range& error) {
    // A number too large for a double ("number overflow parsing '1e999'"): no offset is given,
    // so the number's text, quoted in the message, is looked up in the file.
    const std::string what = error.what();
    const std::size_t open = what.find('\'');
    const std::size_t close = open == std::string::npos ? open : what.find('\'', open + 1);
    const std::string number =
        close == std::string::npos ? "" : what.substr(open + 1, close - open - 1);
    const std::size_t offset = number.empty() ? std::string_view::npos : text.find(number);
    const Position at =
        offset == std::string_view::npos ? Position{0, 0} : PositionOf(text, offset);
    throw InputError(
        source, at.line, at.column,
        "value is not finite (" + number + " overflows a double); write a finite number");
  }
  if (!document.is_object()) {
    const Position at =
        PositionOf(text, static_cast<std::size_t>(body.data() + first - text.data()));
    throw InputError(source, at.line, at.column,
                     "the " + kind.name + " must be a JSON object ({...}), not " +
                         Describe(document) + "; e.g. " + kind.example);
  }
  return document;
}

std::vector<KeyAt> TopLevelKeys(std::string_view text) {
  std::vector<KeyAt> keys;
  int depth = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"') {
      std::size_t end = i + 1;
      while (end < text.size() && text[end] != '"') end += text[end] == '\\' ? 2 : 1;
      if (depth == 1) {
        std::size_t next = end + 1;
        while (next < text.size() && std::isspace(static_cast<unsigned char>(text[next]))) ++next;
        if (next < text.size() && text[next] == ':') {
          keys.push_back({std::string(text.substr(i + 1, end - i - 1)), i});
        }
      }
      i = end;
    } else if (c == '{' || c == '[') {
      ++depth;
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return keys;
}

// The JSON type of a value, for messages.
std::string Describe(const nlohmann::json& value) {
  std::string dumped = value.dump();
  if (dumped.size() > 40) dumped = dumped.substr(0, 37) + "...";
  return std::string(value.type_name()) + " (" + dumped + ")";
}

// nlohmann's message without its "[json.exception.parse_error.101] parse error at line L,
// column C: " prefix, which the InputError's location replaces.
std::string ParseErrorText(const std::string& what) {
  std::string text = what;
  const std::size_t bracket = text.find("] ");
  if (text.front() == '[' && bracket != std::string::npos) text = text.substr(bracket + 2);
  const std::size_t colon = text.find(": ");
  if (text.rfind("parse error", 0) == 0 && colon != std::string::npos) {
    text = text.substr(colon + 2);
  }
  return text;
}

}  // namespace longhaul::json_text
