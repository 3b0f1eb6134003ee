// VECTO's outputs, read and validated (formats/vecto_trace.h).
#include "formats/vecto_trace.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/text_fields.h"

namespace longhaul {
namespace {

// A VECTO CSV: header names (trimmed, byte order mark dropped) and the rows as text fields, each
// row with its line number.
struct CsvTable {
  std::vector<std::string> names;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> row_lines;

  std::size_t Index(const std::string& name, const std::string& source) const {
    const auto found = std::find(names.begin(), names.end(), name);
    if (found == names.end()) {
      throw InputError(source, 1, 0,
                       "column '" + name + "' is missing (is this a VECTO 3.0 output file?)");
    }
    return static_cast<std::size_t>(found - names.begin());
  }
};

std::string Trim(std::string text) {
  while (!text.empty() && (text.back() == '\r' || text.back() == ' ')) text.pop_back();
  while (!text.empty() && text.front() == ' ') text.erase(0, 1);
  return text;
}

CsvTable ParseCsv(std::string_view file_text, const std::string& source) {
  const std::vector<text::Line> lines = text::SplitLines(file_text);
  if (lines.empty()) throw InputError(source, 0, 0, "the file is empty");
  CsvTable table;
  for (const std::string_view field : text::SplitFields(lines.front().text)) {
    table.names.push_back(Trim(std::string(field)));
  }
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (text::IsBlank(lines[i].text)) continue;
    std::vector<std::string> row;
    for (const std::string_view field : text::SplitFields(lines[i].text)) {
      row.push_back(Trim(std::string(field)));
    }
    row.resize(table.names.size());
    table.rows.push_back(std::move(row));
    table.row_lines.push_back(lines[i].number);
  }
  return table;
}

// A field as a number; VECTO writes "-" where a value does not apply (read as 0). Anything else
// must be a finite number: an InputError at its line and column otherwise.
double Number(const std::string& field, const std::string& source, std::size_t line,
              std::size_t column) {
  if (field.empty() || field == "-") return 0.0;
  double value = 0.0;
  const std::string why = text::ParseFiniteNumber(field, &value);
  if (!why.empty()) throw InputError(source, line, column + 1, why);
  return value;
}

}  // namespace

VectoTrace ReadVectoTrace(const std::filesystem::path& path) {
  return ParseVectoTrace(ReadWholeFile(path), path.string());
}

VectoTrace ParseVectoTrace(std::string_view file_text, const std::string& source) {
  const CsvTable table = ParseCsv(file_text, source);
  const std::size_t time = table.Index("time [s]", source);
  const std::size_t distance = table.Index("dist [m]", source);
  const std::size_t speed = table.Index("v_act [km/h]", source);
  const std::size_t gear = table.Index("Gear [-]", source);
  const std::size_t power = table.Index("Pwheel [kW]", source);
  const auto optional = [&table](const std::string& name) {
    const auto found = std::find(table.names.begin(), table.names.end(), name);
    return found == table.names.end() ? table.names.size()
                                      : static_cast<std::size_t>(found - table.names.begin());
  };
  const std::size_t target = optional("v_targ [km/h]");
  const std::size_t grade = optional("grad [%]");
  VectoTrace trace;
  trace.source = source;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const std::vector<std::string>& row = table.rows[r];
    const auto number = [&](std::size_t column) {
      return Number(row[column], source, table.row_lines[r], column);
    };
    if (target < table.names.size()) trace.target_speed.push_back(number(target) / 3.6);
    if (grade < table.names.size()) trace.gradient.push_back(std::atan(number(grade) / 100.0));
    trace.time.push_back(number(time));
    trace.distance.push_back(number(distance));
    trace.speed.push_back(number(speed) / 3.6);
    trace.gear.push_back(number(gear));
    trace.wheel_power.push_back(1000.0 * number(power));
    if (!std::isfinite(trace.wheel_power.back())) {
      throw InputError(source, table.row_lines[r], power + 1,
                       "'" + row[power] + "' kW overflows a double in W; write a finite power");
    }
  }
  if (trace.time.size() < 2) throw InputError(source, 0, 0, "the trace has fewer than two rows");
  return trace;
}

MeasurementLog VectoTraceToLog(const VectoTrace& trace) {
  MeasurementLog log;
  std::vector<double> t(trace.time.size());
  for (std::size_t k = 0; k < t.size(); ++k) t[k] = trace.time[k] - trace.time.front();
  log.AddColumn("t", std::move(t));
  log.AddColumn("s", trace.distance);
  log.AddColumn("v", trace.speed);
  log.AddColumn("p", trace.wheel_power);
  log.AddColumn("gear", trace.gear);
  if (!trace.target_speed.empty()) log.AddColumn("vref", trace.target_speed);
  if (!trace.gradient.empty()) log.AddColumn("theta", trace.gradient);
  log.set_source(trace.source);
  return log;
}

VectoSums ReadVectoSums(const std::filesystem::path& path, const std::string& cycle,
                        double loading) {
  const std::string source = path.string();
  const CsvTable table = ParseCsv(ReadWholeFile(path), source);
  const std::size_t cycle_column = table.Index("Cycle [-]", source);
  const std::size_t loading_column = table.Index("Loading [kg]", source);
  const std::size_t time = table.Index("time [s]", source);
  const std::size_t distance = table.Index("distance [km]", source);
  const std::size_t roll = table.Index("Eroll [kWh]", source);
  const std::size_t air = table.Index("Eair [kWh]", source);
  const std::size_t brake = table.Index("Ebrake [kWh]", source);
  const std::size_t positive = table.Index("PwheelPos [kW]", source);
  constexpr double kWh = 3.6e6;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const std::vector<std::string>& row = table.rows[r];
    const auto number = [&](std::size_t column) {
      return Number(row[column], source, table.row_lines[r], column);
    };
    if (row[cycle_column] != cycle || number(loading_column) != loading) continue;
    VectoSums sums;
    sums.time = number(time);
    sums.distance = 1000.0 * number(distance);
    sums.roll = -kWh * number(roll);
    sums.air = -kWh * number(air);
    sums.brake = -kWh * number(brake);
    sums.wheel_positive = 1000.0 * number(positive) * sums.time;
    return sums;
  }
  throw InputError(
      source, 0, 0,
      "no row for cycle '" + cycle + "' with loading " + std::to_string(loading) + " kg");
}

}  // namespace longhaul
