// The road loader: three formats told apart by content, one set of checks (docs/formats.md,
// "Road").
//
// Each format parser hands its points, with the place each came from, to a RoadBuilder that
// applies the checks every format shares (positions strictly increasing, vlim > 0 except at a
// stop, stop times not negative), so a bad value is reported at its own line and column.
#include "formats/road.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/text_fields.h"

namespace longhaul {
namespace {

constexpr double kKilometresPerHourPerMetrePerSecond = 3.6;

// Where a value came from: its line and its column (a field index or a character column).
struct Place {
  std::size_t line = 0;
  std::size_t column = 0;
};

// Collects the points and checks each as it arrives.
class RoadBuilder {
 public:
  RoadBuilder(const std::string& source, RoadFormat format) : source_(source) {
    road_.source = source;
    road_.format = format;
  }

  // `speed_text` describes the speed limit for messages ("vlim 0" or "<v> 0 km/h").
  void Add(double s, Place s_place, double vlim, Place vlim_place, const std::string& speed_text,
           double alt, double stop, Place stop_place) {
    if (!road_.s.empty() && !(s > road_.s.back())) {
      throw InputError(source_, s_place.line, s_place.column,
                       "position " + text::FormatShortest(s) + " is not after the previous " +
                           text::FormatShortest(road_.s.back()) +
                           " (positions must be strictly increasing: sort the rows and remove "
                           "repeated positions)");
    }
    if (stop < 0.0) {
      throw InputError(source_, stop_place.line, stop_place.column,
                       "stop time " + text::FormatShortest(stop) +
                           " is negative (write 0 where the road does not stop)");
    }
    if (!(vlim > 0.0) && !(stop > 0.0)) {
      throw InputError(source_, vlim_place.line, vlim_place.column,
                       speed_text +
                           " is not positive at a point that is not a stop (the speed limit must "
                           "be > 0 except at a stop; give the limit or a stop time > 0)");
    }
    if (!road_.s.empty() && !std::isfinite(s - road_.s.front())) {
      throw InputError(source_, s_place.line, s_place.column,
                       "position " + text::FormatShortest(s) + " is too far from the first " +
                           text::FormatShortest(road_.s.front()) +
                           ": the road's length overflows a double (positions are metres; "
                           "check the unit)");
    }
    if (!std::isfinite(alt) || (!road_.alt.empty() && !std::isfinite(alt - road_.alt.back()))) {
      throw InputError(source_, s_place.line, s_place.column,
                       "the altitude at position " + text::FormatShortest(s) +
                           (std::isfinite(alt) ? " differs from the previous point's by more "
                                                 "than a double holds"
                                               : " is not finite (the grade over the distance "
                                                 "from the previous point overflows)") +
                           "; check the units of the altitude or grade");
    }
    road_.s.push_back(s);
    road_.vlim.push_back(vlim);
    road_.alt.push_back(alt);
    road_.stop.push_back(stop);
  }

  const Road& road() const { return road_; }

  Road Finish(std::size_t last_line) {
    if (road_.size() < 2) {
      throw InputError(
          source_, last_line, 0,
          "the road has " + std::to_string(road_.size()) + " point(s); it needs at least two");
    }
    return std::move(road_);
  }

 private:
  const std::string& source_;
  Road road_;
};

bool StartsWith(std::string_view text, char c) {
  const std::string_view trimmed = text::Trim(text);
  return !trimmed.empty() && trimmed.front() == c;
}

std::string Lower(std::string_view text) {
  std::string lower(text);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return lower;
}

std::string_view Unquote(std::string_view name) {
  if (name.size() >= 2 && name.front() == '"' && name.back() == '"') {
    name = text::Trim(name.substr(1, name.size() - 2));
  }
  return name;
}

double ParseField(std::string_view field, const std::string& what, const std::string& source,
                  Place place) {
  double value = 0.0;
  const std::string why = text::ParseFiniteNumber(field, &value);
  if (!why.empty()) throw InputError(source, place.line, place.column, why + " (" + what + ")");
  return value;
}

// A header of named columns: the index of each wanted name (case-insensitive if asked).
struct Header {
  std::size_t line = 0;
  std::vector<std::string> names;  // as written (unquoted, trimmed)

  std::optional<std::size_t> Find(std::string_view name, bool ignore_case) const {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (ignore_case ? Lower(names[i]) == Lower(name) : names[i] == name) return i;
    }
    return std::nullopt;
  }
};

Header ReadHeader(const text::Line& line, const std::string& source, bool ignore_case) {
  Header header;
  header.line = line.number;
  for (const std::string_view field : text::SplitFields(line.text)) {
    const std::size_t column = header.names.size() + 1;
    const std::string_view name = Unquote(field);
    if (name.empty()) {
      throw InputError(source, line.number, column,
                       "header column " + std::to_string(column) +
                           " has no name (remove the extra comma or name the column)");
    }
    if (const auto previous = header.Find(name, ignore_case)) {
      throw InputError(source, line.number, column,
                       "duplicate column '" + std::string(name) + "' (columns " +
                           std::to_string(*previous + 1) + " and " + std::to_string(column) +
                           "); rename or remove one");
    }
    header.names.emplace_back(name);
  }
  return header;
}

// The fields of a data row, checked to match the header's count.
std::vector<std::string_view> RowFields(const text::Line& line, const Header& header,
                                        const std::string& source) {
  std::vector<std::string_view> fields = text::SplitFields(line.text);
  if (fields.size() != header.names.size()) {
    const std::size_t column = std::min(fields.size(), header.names.size()) + 1;
    throw InputError(source, line.number, column,
                     "the row has " + std::to_string(fields.size()) +
                         " fields but the header has " + std::to_string(header.names.size()) +
                         (fields.size() < header.names.size() ? "; add the missing values"
                                                              : "; remove the extra fields"));
  }
  return fields;
}

// --- CSV: header s,vlim,alt[,stop] in any order, '#' comments, other columns ignored. ---------

Road ParseCsvRoad(const std::vector<text::Line>& lines, std::size_t header_index,
                  const std::string& source) {
  const Header header = ReadHeader(lines[header_index], source, /*ignore_case=*/false);
  const auto require = [&](const char* name) {
    const auto index = header.Find(name, false);
    if (!index) {
      throw InputError(source, header.line, 0,
                       std::string("column '") + name +
                           "' is missing (a CSV road needs s,vlim,alt and may add stop)");
    }
    return *index;
  };
  const std::size_t s_column = require("s");
  const std::size_t vlim_column = require("vlim");
  const std::size_t alt_column = require("alt");
  const std::optional<std::size_t> stop_column = header.Find("stop", false);

  RoadBuilder builder(source, RoadFormat::kCsv);
  std::size_t last_line = header.line;
  for (std::size_t i = header_index + 1; i < lines.size(); ++i) {
    const text::Line& line = lines[i];
    if (text::IsBlank(line.text) || StartsWith(line.text, '#')) continue;
    const std::vector<std::string_view> fields = RowFields(line, header, source);
    const auto place = [&line](std::size_t column) { return Place{line.number, column + 1}; };
    const double s = ParseField(fields[s_column], "column 's'", source, place(s_column));
    const double vlim =
        ParseField(fields[vlim_column], "column 'vlim'", source, place(vlim_column));
    const double alt = ParseField(fields[alt_column], "column 'alt'", source, place(alt_column));
    const double stop =
        stop_column ? ParseField(fields[*stop_column], "column 'stop'", source, place(*stop_column))
                    : 0.0;
    builder.Add(s, place(s_column), vlim, place(vlim_column),
                "vlim " + std::string(fields[vlim_column]), alt, stop,
                place(stop_column.value_or(0)));
    last_line = line.number;
  }
  return builder.Finish(last_line);
}

// --- VECTO .vdri: <s>,<v>,<grad>,<stop> [m, km/h, %, s]; other columns ignored. --------------

Road ParseVdri(const std::vector<text::Line>& lines, std::size_t header_index,
               const std::string& source) {
  // VECTO reads identifiers without regard to case.
  const Header header = ReadHeader(lines[header_index], source, /*ignore_case=*/true);
  const auto require = [&](const char* name) {
    const auto index = header.Find(name, true);
    if (!index) {
      throw InputError(source, header.line, 0,
                       std::string("column '") + name +
                           "' is missing (a distance-based VECTO cycle needs <s>,<v>,<stop> and "
                           "usually <grad>)");
    }
    return *index;
  };
  const std::size_t s_column = require("<s>");
  const std::size_t v_column = require("<v>");
  const std::size_t stop_column = require("<stop>");
  // VDRI.md: the gradient is optional (a flat road without it).
  const std::optional<std::size_t> grad_column = header.Find("<grad>", true);

  RoadBuilder builder(source, RoadFormat::kVdri);
  std::size_t last_line = header.line;
  double previous_grad = 0.0;
  for (std::size_t i = header_index + 1; i < lines.size(); ++i) {
    const text::Line& line = lines[i];
    if (text::IsBlank(line.text) || StartsWith(line.text, '#')) continue;
    const std::vector<std::string_view> fields = RowFields(line, header, source);
    const auto place = [&line](std::size_t column) { return Place{line.number, column + 1}; };
    const double s = ParseField(fields[s_column], "column <s>", source, place(s_column));
    const double v_kmh = ParseField(fields[v_column], "column <v>", source, place(v_column));
    const double stop =
        ParseField(fields[stop_column], "column <stop>", source, place(stop_column));
    const double grad =
        grad_column ? ParseField(fields[*grad_column], "column <grad>", source, place(*grad_column))
                    : 0.0;
    if (stop > 0.0 && v_kmh != 0.0) {
      throw InputError(source, line.number, v_column + 1,
                       "a stop row (<stop> " + std::string(fields[stop_column]) +
                           " s) must have <v> = 0, not " + std::string(fields[v_column]) +
                           " km/h (VECTO stops the vehicle there)");
    }
    // alt(s_{j+1}) = alt(s_j) + (s_{j+1} − s_j)·grad_j/100 with alt(s_0) = 0: the gradient of a
    // row holds until the next row. (A bad s is reported by Add below, before alt is used.)
    const Road& road = builder.road();
    const double alt =
        road.s.empty() ? 0.0 : road.alt.back() + (s - road.s.back()) * previous_grad / 100.0;
    builder.Add(s, place(s_column), v_kmh / kKilometresPerHourPerMetrePerSecond, place(v_column),
                "<v> " + std::string(fields[v_column]) + " km/h", alt, stop, place(stop_column));
    previous_grad = grad;
    last_line = line.number;
  }
  return builder.Finish(last_line);
}

// --- The thesis Road_Matrix text (Appendix A). ------------------------------------------------
//
//   % comments
//   Road_Matrix = [
//       1.0000 ,      0.0000 ,      23.6111 ,      128.2000
//       ...
//      31.0000 ,   2598.7800 ,      23.6111 ,      132.3700];
//
// Rows end at a line break or ';'; values are separated by commas and/or blanks; '%' starts a
// comment anywhere; only comments and blank lines may come before "Road_Matrix = [" and after
// "]".

// A line without its '%' comment.
std::string_view StripPercentComment(std::string_view line) {
  return line.substr(0, line.find('%'));
}

struct Token {
  std::string_view text;
  std::size_t column = 0;
};

// The index of the line that opens the matrix ('Road_Matrix = ['); only '%' comments before it.
std::size_t FindRoadMatrixLine(const std::vector<text::Line>& lines, const std::string& source) {
  std::size_t index = 0;
  for (; index < lines.size(); ++index) {
    const std::string_view code = text::Trim(StripPercentComment(lines[index].text));
    if (code.empty()) continue;
    if (lines[index].text.find("Road_Matrix") != std::string_view::npos) break;
    throw InputError(source, lines[index].number, text::ColumnOf(lines[index].text, code),
                     "unexpected text before 'Road_Matrix = [' (only '%' comments may come "
                     "first)");
  }
  if (index == lines.size()) {
    // The name is only in a comment: the detection saw it, the matrix is not there.
    throw InputError(source, 0, 0,
                     "no 'Road_Matrix = [' line (the name appears only in a "
                     "comment); start the matrix with 'Road_Matrix = ['");
  }
  return index;
}

// Only '%' comments after the line `close_line` that closes the matrix.
void RequireOnlyCommentsAfter(const std::vector<text::Line>& lines, std::size_t close_line,
                              const std::string& source) {
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].number <= close_line) continue;
    const std::string_view code = text::Trim(StripPercentComment(lines[i].text));
    if (!code.empty()) {
      throw InputError(source, lines[i].number, text::ColumnOf(lines[i].text, code),
                       "unexpected text after the closing '];' (only '%' comments may follow)");
    }
  }
}

Road ParseRoadMatrix(const std::vector<text::Line>& lines, const std::string& source) {
  const std::size_t index = FindRoadMatrixLine(lines, source);

  // "Road_Matrix = [" and possibly the first rows on the same line.
  const text::Line& open_line = lines[index];
  std::string_view rest = text::Trim(StripPercentComment(open_line.text));
  const auto expect = [&](std::string_view what) {
    if (rest.substr(0, what.size()) != what) {
      throw InputError(
          source, open_line.number, text::ColumnOf(open_line.text, rest),
          "expected '" + std::string(what) + "' here (the matrix starts with 'Road_Matrix = [')");
    }
    rest = text::Trim(rest.substr(what.size()));
  };
  expect("Road_Matrix");
  expect("=");
  const std::size_t open_column = text::ColumnOf(open_line.text, rest);
  expect("[");

  RoadBuilder builder(source, RoadFormat::kRoadMatrix);
  std::vector<Token> row;
  std::size_t row_line = open_line.number;
  const auto finish_row = [&]() {
    if (row.empty()) return;
    if (row.size() != 4) {
      const Token& at = row.size() > 4 ? row[4] : row.front();
      throw InputError(source, row_line, at.column,
                       "a Road_Matrix row needs 4 values (row, pos, vlim, alt) but has " +
                           std::to_string(row.size()));
    }
    const auto place = [&](const Token& token) { return Place{row_line, token.column}; };
    ParseField(row[0].text, "the row number", source, place(row[0]));
    const double s = ParseField(row[1].text, "pos", source, place(row[1]));
    const double vlim = ParseField(row[2].text, "vlim", source, place(row[2]));
    const double alt = ParseField(row[3].text, "alt", source, place(row[3]));
    builder.Add(s, place(row[1]), vlim, place(row[2]), "vlim " + std::string(row[2].text), alt, 0.0,
                place(row[0]));
    row.clear();
  };

  bool closed = false;
  std::size_t close_line = 0;
  for (std::size_t i = index; i < lines.size() && !closed; ++i) {
    const text::Line& line = lines[i];
    std::string_view code = StripPercentComment(line.text);
    if (i == index) code = rest;  // the part of the opening line after '['
    row_line = line.number;
    bool after_comma = false;
    std::size_t position = 0;
    while (position < code.size()) {
      const char c = code[position];
      if (text::IsBlankChar(c)) {
        ++position;
      } else if (c == ',') {
        if (after_comma || row.empty()) {
          throw InputError(source, line.number, text::ColumnOf(line.text, code.substr(position)),
                           "empty value before this comma (write a number or remove the comma)");
        }
        after_comma = true;
        ++position;
      } else if (c == ';' || c == ']') {
        if (after_comma) {
          throw InputError(source, line.number, text::ColumnOf(line.text, code.substr(position)),
                           "a row ends with a comma (remove it)");
        }
        finish_row();
        ++position;
        if (c == ']') {
          closed = true;
          close_line = line.number;
          std::string_view tail = text::Trim(code.substr(position));
          if (!tail.empty() && tail.front() == ';') tail = text::Trim(tail.substr(1));
          if (!tail.empty()) {
            throw InputError(source, line.number, text::ColumnOf(line.text, tail),
                             "unexpected text after the closing ']' (end the matrix with '];')");
          }
          break;
        }
      } else {
        const std::size_t end = code.find_first_of(" \t\r\v,;]", position);
        const std::string_view token = code.substr(position, end - position);
        row.push_back({token, text::ColumnOf(line.text, token)});
        after_comma = false;
        position = end == std::string_view::npos ? code.size() : end;
      }
    }
    if (!closed) {
      if (after_comma) {
        throw InputError(source, line.number, 0, "a row ends with a comma (remove it)");
      }
      finish_row();  // a line break ends a row
    }
  }
  if (!closed) {
    throw InputError(source, open_line.number, open_column,
                     "'Road_Matrix = [' is never closed; add '];' after the last row");
  }
  RequireOnlyCommentsAfter(lines, close_line, source);
  return builder.Finish(close_line);
}

void AppendNumber(double value, std::string* out) {
  char buffer[32];
  const int length = std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  out->append(buffer, static_cast<std::size_t>(length));
}

}  // namespace

Road ParseRoad(std::string_view file_text, const std::string& source) {
  const std::vector<text::Line> lines = text::SplitLines(file_text);
  if (std::all_of(lines.begin(), lines.end(),
                  [](const text::Line& line) { return text::IsBlank(line.text); })) {
    throw InputError(source, 0, 0,
                     "the file is empty (a road is a CSV with header s,vlim,alt, a Road_Matrix "
                     "text or a VECTO .vdri cycle)");
  }
  for (const text::Line& line : lines) {
    if (!StartsWith(line.text, '#') && line.text.find("Road_Matrix") != std::string_view::npos) {
      return ParseRoadMatrix(lines, source);
    }
  }
  std::size_t header_index = 0;
  while (header_index < lines.size() &&
         (text::IsBlank(lines[header_index].text) || StartsWith(lines[header_index].text, '#'))) {
    ++header_index;
  }
  if (header_index == lines.size()) {
    throw InputError(source, 0, 0,
                     "the file has only comments (a CSV road needs a header line s,vlim,alt)");
  }
  const std::string_view first_field = Unquote(text::SplitFields(lines[header_index].text).front());
  if (first_field == "<s>" || first_field == "<S>") {
    return ParseVdri(lines, header_index, source);
  }
  return ParseCsvRoad(lines, header_index, source);
}

Road ReadRoad(const std::filesystem::path& path) {
  return ParseRoad(ReadWholeFile(path), path.string());
}

void WriteRoadCsv(const std::filesystem::path& path, const Road& road) {
  const std::string out = FormatRoadCsv(road);
  WriteFileAtomically(path, [&out](std::ostream& stream) { stream << out; });
}

std::string FormatRoadCsv(const Road& road) {
  const std::size_t n = road.s.size();
  if (road.vlim.size() != n || road.alt.size() != n ||
      (!road.stop.empty() && road.stop.size() != n)) {
    throw std::invalid_argument("WriteRoadCsv: the road's columns have different lengths");
  }
  const bool has_stop =
      std::any_of(road.stop.begin(), road.stop.end(), [](double stop) { return stop != 0.0; });
  std::string out = has_stop ? "s,vlim,alt,stop\n" : "s,vlim,alt\n";
  out.reserve(out.size() + n * 80);
  for (std::size_t i = 0; i < n; ++i) {
    AppendNumber(road.s[i], &out);
    out += ',';
    AppendNumber(road.vlim[i], &out);
    out += ',';
    AppendNumber(road.alt[i], &out);
    if (has_stop) {
      out += ',';
      AppendNumber(road.stop[i], &out);
    }
    out += '\n';
  }
  return out;
}

}  // namespace longhaul
