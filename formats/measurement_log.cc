// The measurement log reader and writer (docs/formats.md, "Measurement log").
//
// Reading is one pass over the lines: comments and blank lines are skipped, the first other line
// is the header, and every later line is a row whose fields are checked as they are parsed, so an
// error names the exact line and field. Writing prints 17 significant digits, which is enough for
// any double to read back to the same bits.
#include "formats/measurement_log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/text_fields.h"

namespace longhaul {
namespace {

// Sane ranges for the columns that have one; a value outside is almost always a unit mistake.
constexpr double kMaxAbsSlope = 0.5;  // |theta| [rad], about 27°: steeper than any road
constexpr double kMinSpeed = -5.0;    // v [m/s]: a little reversing is possible, no more
constexpr double kMaxSpeed = 70.0;    // v [m/s]: 252 km/h, far above any truck

bool IsComment(std::string_view line) {
  const std::string_view trimmed = text::Trim(line);
  return !trimmed.empty() && trimmed.front() == '#';
}

// A header name without surrounding double quotes (some tools quote every header field).
std::string_view Unquote(std::string_view name) {
  if (name.size() >= 2 && name.front() == '"' && name.back() == '"') {
    name = text::Trim(name.substr(1, name.size() - 2));
  }
  return name;
}

// The first character a column name may not hold (npos if none): a control character (a line
// break, a NUL, ...), ',' (the separator), '"' (the reader drops surrounding quotes, so a name
// holding them would not read back) or '#' (a header starting with it would be a comment). What
// the reader refuses, the writer refuses too, so every log written reads back.
std::size_t BadNameCharacter(std::string_view name) {
  for (std::size_t i = 0; i < name.size(); ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f || c == ',' || c == '"' || c == '#') return i;
  }
  return std::string_view::npos;
}

std::string Join(const std::vector<std::string>& names) {
  std::string joined;
  for (const std::string& name : names) {
    if (!joined.empty()) joined += ',';
    joined += name;
  }
  return joined;
}

std::string FormatStep(double step) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.10g", step);
  return buffer;
}

// "%.17g", with the non-finite values spelled the same on every platform.
void AppendNumber(double value, std::string* out) {
  if (std::isnan(value)) {
    *out += "nan";
  } else if (std::isinf(value)) {
    *out += value > 0 ? "inf" : "-inf";
  } else {
    char buffer[32];
    const int length = std::snprintf(buffer, sizeof(buffer), "%.17g", value);
    out->append(buffer, static_cast<std::size_t>(length));
  }
}

// The text after "sampling:" if `line` is a sampling line (a comment whose text after '#' and
// blanks starts with kSamplingKey), else an empty optional-like null view.
bool SamplingText(std::string_view line, std::string_view* rest) {
  std::string_view text = text::Trim(line);
  if (text.empty() || text.front() != '#') return false;
  text = text::Trim(text.substr(1));
  if (text.substr(0, kSamplingKey.size()) != kSamplingKey) return false;
  *rest = text.substr(kSamplingKey.size());
  return true;
}

constexpr const char* kSpeedNames[] = {"instant", "step_mean"};
constexpr const char* kPositionNames[] = {"instant", "step_start", "step_end"};

// The residual RMS_k(d_k − reading) of the three readings of the positions (see ParseLog).
struct PositionReadings {
  double end = 0.0, start = 0.0, mid = 0.0, scale = 0.0;  // scale: RMS(d) [m]
};

PositionReadings ReadPositions(const std::vector<double>& t, const std::vector<double>& s,
                               const std::vector<double>& v) {
  PositionReadings r;
  const double dt = t[1] - t[0];
  for (std::size_t k = 1; k < s.size(); ++k) {
    const double d = s[k] - s[k - 1];
    r.end += (d - dt * v[k]) * (d - dt * v[k]);
    r.start += (d - dt * v[k - 1]) * (d - dt * v[k - 1]);
    const double mid = d - 0.5 * dt * (v[k - 1] + v[k]);
    r.mid += mid * mid;
    r.scale += d * d;
  }
  const double n = static_cast<double>(s.size() - 1);
  r.end = std::sqrt(r.end / n);
  r.start = std::sqrt(r.start / n);
  r.mid = std::sqrt(r.mid / n);
  r.scale = std::sqrt(r.scale / n);
  return r;
}

// Throws InputError at (line, column) if the positions contradict `sampling` (see ParseLog).
void CheckSamplingAgainstPositions(const LogSampling& sampling, const std::vector<double>& t,
                                   const std::vector<double>& s, const std::vector<double>& v,
                                   const std::string& source, std::size_t line,
                                   std::size_t column) {
  const PositionReadings r = ReadPositions(t, s, v);
  struct Reading {
    double residual;
    const char* what;  // the sampling the reading belongs to
  };
  const Reading end{r.end, "v=step_mean, s=step_end (s[k] - s[k-1] = dt*v[k])"};
  const Reading start{r.start, "v=step_mean, s=step_start (s[k+1] - s[k] = dt*v[k])"};
  const Reading mid{r.mid, "s=instant (s[k] - s[k-1] = dt*(v[k-1] + v[k])/2)"};
  double stated = 0.0;
  std::vector<Reading> others;
  if (sampling.speed == SpeedSampling::kInstant) {
    stated = std::min(r.mid, r.start);
    others = {end};
  } else if (sampling.position == PositionSampling::kStepEnd) {
    stated = r.end;
    others = {start, mid};
  } else if (sampling.position == PositionSampling::kStepStart) {
    stated = r.start;
    others = {end, mid};
  } else {
    stated = r.mid;
    others = {end, start};
  }
  const double rounding = 1e-6 * r.scale + 1e-9;
  for (const Reading& other : others) {
    if (stated > kSamplingContradiction * other.residual + rounding) {
      throw InputError(source, line, column,
                       "the positions contradict the sampling line 'v=" +
                           std::string(kSpeedNames[static_cast<int>(sampling.speed)]) + ", s=" +
                           kPositionNames[static_cast<int>(sampling.position)] + "': they follow " +
                           other.what + " to " + text::FormatShortest(other.residual) +
                           " m RMS against " + text::FormatShortest(stated) +
                           " m for the stated sampling; state the sampling the log was made "
                           "with");
    }
  }
}

// The log's sampling line, if any: parsed, with where its s= value is (for the position check).
struct SamplingLine {
  bool present = false;
  LogSampling sampling;
  std::size_t line = 0, column = 0;
};

// Scans the comments: at most one sampling line, and only before the header (line `header`).
SamplingLine FindSamplingLine(const std::vector<text::Line>& lines, std::size_t header,
                              const std::string& source) {
  SamplingLine found;
  for (const text::Line& line : lines) {
    std::string_view rest;
    if (!IsComment(line.text) || !SamplingText(line.text, &rest)) continue;
    const std::size_t column = text::ColumnOf(line.text, rest);
    if (line.number > header) {
      throw InputError(source, line.number, 1,
                       "the sampling line comes after the header; move it above the header");
    }
    if (found.present) {
      throw InputError(source, line.number, 1,
                       "a second sampling line (the first is line " + std::to_string(found.line) +
                           "); keep one");
    }
    found.present = true;
    found.sampling = ParseSampling(rest, source, line.number, column);
    found.line = line.number;
    const std::size_t s_at = rest.find("s=");
    found.column = s_at == std::string_view::npos ? column : column + s_at;
  }
  return found;
}

}  // namespace

std::string FormatSampling(const LogSampling& sampling) {
  return std::string("v=") + kSpeedNames[static_cast<int>(sampling.speed)] +
         ", s=" + kPositionNames[static_cast<int>(sampling.position)];
}

LogSampling ParseSampling(std::string_view text, const std::string& source, std::size_t line,
                          std::size_t column) {
  LogSampling sampling;
  bool has_speed = false, has_position = false;
  std::size_t position_column = column;
  std::size_t i = 0;
  while (i < text.size()) {
    if (text[i] == ',' || text::IsBlankChar(text[i])) {
      ++i;
      continue;
    }
    std::size_t end = i;
    while (end < text.size() && text[end] != ',' && !text::IsBlankChar(text[end])) ++end;
    const std::string_view item = text.substr(i, end - i);
    const std::size_t at = text::ColumnOf(text, item) - 1 + column;
    const std::size_t equals = item.find('=');
    const std::string_view key = item.substr(0, equals);
    const std::string_view value =
        equals == std::string_view::npos ? std::string_view() : item.substr(equals + 1);
    if (key != "v" && key != "s") {
      throw InputError(source, line, at,
                       "unknown sampling key '" + std::string(key) +
                           "' (the sampling line is '# sampling: v=instant|step_mean, "
                           "s=instant|step_start|step_end')");
    }
    if ((key == "v" && has_speed) || (key == "s" && has_position)) {
      throw InputError(source, line, at, "the sampling line gives " + std::string(key) + " twice");
    }
    const std::size_t value_at = at + key.size() + 1;
    bool known = false;
    if (key == "v") {
      for (int n = 0; n < 2; ++n) {
        if (value == kSpeedNames[n]) {
          sampling.speed = static_cast<SpeedSampling>(n);
          known = true;
        }
      }
      has_speed = true;
    } else {
      for (int n = 0; n < 3; ++n) {
        if (value == kPositionNames[n]) {
          sampling.position = static_cast<PositionSampling>(n);
          known = true;
        }
      }
      has_position = true;
      position_column = value_at;
    }
    if (!known) {
      throw InputError(
          source, line, value_at,
          "unknown sampling " + std::string(key) + "='" + std::string(value) + "' (allowed: " +
              (key == "v" ? "instant, step_mean" : "instant, step_start, step_end") + ")");
    }
    i = end;
  }
  if (!has_speed || !has_position) {
    throw InputError(source, line, column,
                     std::string("the sampling line lacks ") + (has_speed ? "s=" : "v=") +
                         " (write e.g. '# sampling: v=step_mean, s=step_end')");
  }
  if (sampling.speed == SpeedSampling::kInstant &&
      sampling.position != PositionSampling::kInstant) {
    throw InputError(source, line, position_column,
                     "v=instant takes s=instant (a position at a step's start or end belongs to "
                     "v=step_mean)");
  }
  return sampling;
}

void MeasurementLog::AddColumn(std::string name, std::vector<double> values) {
  if (Has(name)) {
    throw std::invalid_argument("MeasurementLog::AddColumn: duplicate column '" + name + "'");
  }
  if (!columns_.empty() && values.size() != rows()) {
    throw std::invalid_argument("MeasurementLog::AddColumn: column '" + name + "' has " +
                                std::to_string(values.size()) + " rows, the log has " +
                                std::to_string(rows()));
  }
  names_.push_back(std::move(name));
  columns_.push_back(std::move(values));
}

bool MeasurementLog::Has(std::string_view name) const {
  return std::find(names_.begin(), names_.end(), name) != names_.end();
}

const std::vector<double>& MeasurementLog::Column(std::string_view name) const {
  const auto found = std::find(names_.begin(), names_.end(), name);
  if (found == names_.end()) {
    throw InputError(source_, 0, 0,
                     "the log has no column '" + std::string(name) +
                         "' (its columns: " + Join(names_) + "); add it to the log");
  }
  return columns_[static_cast<std::size_t>(found - names_.begin())];
}

std::vector<double>& MeasurementLog::MutableColumn(std::string_view name) {
  return const_cast<std::vector<double>&>(std::as_const(*this).Column(name));
}

double MeasurementLog::dt() const {
  const std::vector<double>& t = Column("t");
  if (t.size() < 2) {
    throw InputError(source_, 0, 0,
                     "the log has " + std::to_string(t.size()) +
                         " row(s); it needs at least two to define the time step");
  }
  return t[1] - t[0];
}

namespace {

// The index of the header: the first line that is neither blank nor a comment.
std::size_t HeaderIndex(const std::vector<text::Line>& lines, const std::string& source) {
  std::size_t index = 0;
  while (index < lines.size() &&
         (text::IsBlank(lines[index].text) || IsComment(lines[index].text))) {
    ++index;
  }
  if (index == lines.size()) {
    const bool blank = std::all_of(lines.begin(), lines.end(),
                                   [](const text::Line& line) { return text::IsBlank(line.text); });
    throw InputError(source, 0, 0,
                     std::string(blank ? "the file is empty" : "the file has only comments") +
                         " (a log needs a header line such as " + Join(kTruckEstimationColumns) +
                         " and at least two data rows)");
  }
  return index;
}

// The column names of the log's header line: each named, plain text, none twice, and every one of
// `required` among them.
std::vector<std::string> ParseHeader(const text::Line& header_line, const std::string& source,
                                     const std::vector<std::string>& required) {
  const std::vector<std::string_view> header_fields = text::SplitFields(header_line.text);
  if (std::all_of(header_fields.begin(), header_fields.end(), [](std::string_view field) {
        double ignored = 0.0;
        return text::ParseFiniteNumber(field, &ignored).empty();
      })) {
    throw InputError(source, header_line.number, 1,
                     "the first line is numbers, not a header; add a header line such as " +
                         Join(required.empty() ? kTruckEstimationColumns : required));
  }
  std::vector<std::string> names;
  for (const std::string_view field : header_fields) {
    const std::size_t column = names.size() + 1;
    const std::string_view name = Unquote(field);
    if (name.empty()) {
      throw InputError(source, header_line.number, column,
                       "header column " + std::to_string(column) +
                           " has no name (remove the extra comma or name the column)");
    }
    if (const std::size_t bad = BadNameCharacter(name); bad != std::string_view::npos) {
      char code[8];
      std::snprintf(code, sizeof(code), "0x%02x", static_cast<unsigned char>(name[bad]));
      throw InputError(source, header_line.number, column,
                       "header column " + std::to_string(column) + " has a name with character " +
                           code +
                           " (control characters, '\"' inside a name and '#' are not allowed; "
                           "name the column with plain text)");
    }
    const auto previous = std::find(names.begin(), names.end(), name);
    if (previous != names.end()) {
      throw InputError(source, header_line.number, column,
                       "duplicate column '" + std::string(name) + "' (columns " +
                           std::to_string(previous - names.begin() + 1) + " and " +
                           std::to_string(column) + "); rename or remove one");
    }
    names.emplace_back(name);
  }
  for (const std::string& name : required) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      throw InputError(source, header_line.number, 0,
                       "column '" + name + "' is missing (the log needs " + Join(required) + ")");
    }
  }
  return names;
}

}  // namespace

MeasurementLog ParseLog(std::string_view file_text, const std::string& source,
                        const std::vector<std::string>& required) {
  const std::vector<text::Line> lines = text::SplitLines(file_text);

  std::size_t index = HeaderIndex(lines, source);
  const text::Line& header_line = lines[index++];
  const SamplingLine sampling = FindSamplingLine(lines, header_line.number, source);
  std::vector<std::string> names = ParseHeader(header_line, source, required);

  const auto column_of = [&names](std::string_view name) -> std::ptrdiff_t {
    const auto found = std::find(names.begin(), names.end(), name);
    return found == names.end() ? -1 : found - names.begin();
  };
  const std::ptrdiff_t t_column = column_of("t");
  const std::ptrdiff_t v_column = column_of("v");
  const std::ptrdiff_t theta_column = column_of("theta");

  std::vector<std::vector<double>> columns(names.size());
  std::string_view previous_t_text;
  double previous_t = 0.0;
  double first_step = 0.0;
  std::size_t last_row_line = header_line.number;
  for (; index < lines.size(); ++index) {
    const text::Line& line = lines[index];
    if (text::IsBlank(line.text) || IsComment(line.text)) continue;
    const std::vector<std::string_view> fields = text::SplitFields(line.text);
    if (fields.size() < names.size()) {
      throw InputError(source, line.number, fields.size() + 1,
                       "the row has " + std::to_string(fields.size()) +
                           " fields but the header has " + std::to_string(names.size()) +
                           " (no value for '" + names[fields.size()] +
                           "'); add the missing values");
    }
    if (fields.size() > names.size()) {
      throw InputError(source, line.number, names.size() + 1,
                       "the row has " + std::to_string(fields.size()) +
                           " fields but the header has " + std::to_string(names.size()) + " (" +
                           Join(names) + "); remove the extra fields or name them in the header");
    }
    const std::size_t row = columns.front().size();
    for (std::size_t column = 0; column < fields.size(); ++column) {
      double value = 0.0;
      const std::string why = text::ParseFiniteNumber(fields[column], &value);
      if (!why.empty()) {
        throw InputError(source, line.number, column + 1,
                         why + " (column '" + names[column] + "')");
      }
      const auto at = static_cast<std::ptrdiff_t>(column);
      if (at == theta_column && std::abs(value) > kMaxAbsSlope) {
        throw InputError(source, line.number, column + 1,
                         "theta " + std::string(fields[column]) +
                             " is out of range (|theta| <= 0.5 rad); theta is the road slope in "
                             "radians: was it written in degrees or percent?");
      }
      if (at == v_column && (value < kMinSpeed || value > kMaxSpeed)) {
        throw InputError(source, line.number, column + 1,
                         "v " + std::string(fields[column]) +
                             " is out of range (-5 <= v <= 70 m/s); v is the speed in m/s: was "
                             "it written in km/h?");
      }
      if (at == t_column && row > 0) {
        if (!(value > previous_t)) {
          throw InputError(source, line.number, column + 1,
                           "t is not strictly increasing (" + std::string(fields[column]) +
                               " after " + std::string(previous_t_text) +
                               "); the rows must be in time order without repeats");
        }
        const double step = value - previous_t;
        if (row == 1) {
          first_step = step;
        } else if (std::abs(step - first_step) > kUniformStepTolerance * first_step) {
          throw InputError(source, line.number, column + 1,
                           "time step " + FormatStep(step) + " differs from the first step " +
                               FormatStep(first_step) +
                               " (the log must be sampled uniformly; resample it)");
        }
      }
      if (at == t_column) {
        previous_t = value;
        previous_t_text = fields[column];
      }
      columns[column].push_back(value);
    }
    last_row_line = line.number;
  }
  const std::size_t rows = columns.front().size();
  if (rows == 0) {
    throw InputError(source, header_line.number, 0,
                     "the log has a header but no data rows (it needs at least two)");
  }
  if (rows == 1) {
    throw InputError(source, last_row_line, 0,
                     "the log has only one data row (it needs at least two to define the time "
                     "step)");
  }

  MeasurementLog log;
  for (std::size_t column = 0; column < names.size(); ++column) {
    log.AddColumn(std::move(names[column]), std::move(columns[column]));
  }
  log.set_source(source);
  if (sampling.present) {
    log.set_sampling(sampling.sampling);
    if (log.Has("t") && log.Has("s") && log.Has("v")) {
      CheckSamplingAgainstPositions(sampling.sampling, log.Column("t"), log.Column("s"),
                                    log.Column("v"), source, sampling.line, sampling.column);
    }
  }
  return log;
}

MeasurementLog ReadLog(const std::filesystem::path& path,
                       const std::vector<std::string>& required) {
  return ParseLog(ReadWholeFile(path), path.string(), required);
}

std::string FormatLog(const MeasurementLog& log, const std::vector<std::string>& comments) {
  std::string out;
  for (const std::string& comment : comments) {
    for (const std::string_view line : text::SplitFields(comment, '\n')) {
      std::string_view ignored;
      if (SamplingText("# " + std::string(line), &ignored)) {
        throw std::invalid_argument("FormatLog: the comment '" + std::string(line) +
                                    "' would read as the log's sampling line");
      }
      out += line.empty() ? "#\n" : "# " + std::string(line) + "\n";
    }
  }
  if (log.sampling() != LogSampling{}) {
    out += "# " + std::string(kSamplingKey) + " " + FormatSampling(log.sampling()) + "\n";
  }
  for (const std::string& name : log.names()) {
    if (name.empty() || BadNameCharacter(name) != std::string_view::npos ||
        text::Trim(name) != name) {
      throw std::invalid_argument("FormatLog: column name '" + name +
                                  "' cannot be written to CSV (empty, or a comma, '#', '\"', "
                                  "control character or surrounding space)");
    }
  }
  out += Join(log.names()) + "\n";

  std::vector<const std::vector<double>*> columns;
  for (const std::string& name : log.names()) columns.push_back(&log.Column(name));
  out.reserve(out.size() + log.rows() * columns.size() * 24);
  for (std::size_t row = 0; row < log.rows(); ++row) {
    for (std::size_t column = 0; column < columns.size(); ++column) {
      if (column > 0) out += ',';
      AppendNumber((*columns[column])[row], &out);
    }
    out += '\n';
  }
  return out;
}

void ValidateLog(const MeasurementLog& log, const std::vector<std::string>& required) {
  const std::string& source = log.source();
  for (const std::string& name : required) {
    if (!log.Has(name)) {
      throw InputError(source, 0, 0,
                       "column '" + name + "' is missing (the log needs " + Join(required) + ")");
    }
  }
  for (const std::string& name : log.names()) {
    if (name.empty() || BadNameCharacter(name) != std::string_view::npos) {
      throw InputError(source, 0, 0,
                       "column name '" + name +
                           "' cannot be written to a log (empty, or a control character, ',', "
                           "'\"' or '#'); name the column with plain text");
    }
  }
  if (log.rows() < 2) {
    throw InputError(
        source, 0, 0,
        "the log has " + std::to_string(log.rows()) + " row(s); it needs at least two");
  }
  const auto where = [](std::size_t row, const std::string& name) {
    return "row " + std::to_string(row + 1) + ", column '" + name + "': ";
  };
  for (const std::string& name : log.names()) {
    const std::vector<double>& column = log.Column(name);
    for (std::size_t row = 0; row < column.size(); ++row) {
      const double value = column[row];
      if (!std::isfinite(value)) {
        throw InputError(source, 0, 0, where(row, name) + "the value is not a finite number");
      }
      if (name == "theta" && std::abs(value) > kMaxAbsSlope) {
        throw InputError(source, 0, 0,
                         where(row, name) +
                             "theta is out of range (|theta| <= 0.5 rad); theta is the road slope "
                             "in radians: was it written in degrees or percent?");
      }
      if (name == "v" && (value < kMinSpeed || value > kMaxSpeed)) {
        throw InputError(source, 0, 0,
                         where(row, name) +
                             "v is out of range (-5 <= v <= 70 m/s); v is the speed in m/s: was it "
                             "written in km/h?");
      }
    }
  }
  if (!log.Has("t")) return;
  const std::vector<double>& t = log.Column("t");
  const double first_step = t[1] - t[0];
  for (std::size_t row = 1; row < t.size(); ++row) {
    const double step = t[row] - t[row - 1];
    if (!(step > 0.0)) {
      throw InputError(source, 0, 0,
                       where(row, "t") +
                           "t is not strictly increasing; the rows must be in time "
                           "order without repeats");
    }
    if (std::abs(step - first_step) > kUniformStepTolerance * first_step) {
      throw InputError(source, 0, 0,
                       where(row, "t") + "time step " + FormatStep(step) +
                           " differs from the first step " + FormatStep(first_step) +
                           " (the log must be sampled uniformly; resample it)");
    }
  }
}

void WriteLog(const std::filesystem::path& path, const MeasurementLog& log,
              const std::vector<std::string>& comments) {
  const std::string text = FormatLog(log, comments);
  WriteFileAtomically(path, [&text](std::ostream& out) { out << text; });
}

}  // namespace longhaul
