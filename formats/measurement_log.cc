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

}  // namespace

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

  // The header: the first line that is neither blank nor a comment.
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
  const text::Line& header_line = lines[index++];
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
      out += line.empty() ? "#\n" : "# " + std::string(line) + "\n";
    }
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
