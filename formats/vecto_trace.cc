// VECTO's outputs, read and validated (formats/vecto_trace.h).
#include "formats/vecto_trace.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <stdexcept>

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

// The checks of a variable-step trace's newest row (see vecto_trace.h), at its line.
void CheckStep(const VectoTrace& trace, const std::string& source, std::size_t line,
               std::size_t step_column, std::size_t time_column, std::size_t distance_column) {
  const std::size_t k = trace.time.size() - 1;
  const double dt = trace.step[k];
  // A step shorter than VECTO's print resolution (4 decimals) reads 0.
  if (!(dt >= 0.0)) {
    throw InputError(source, line, step_column + 1,
                     "the step dt = " + text::FormatShortest(dt) + " s is negative");
  }
  if (k == 0) return;
  const double end = trace.time[k - 1] + 0.5 * trace.step[k - 1];
  const double start = trace.time[k] - 0.5 * dt;
  if (!(std::abs(start - end) <= kVectoStepTolerance)) {
    throw InputError(source, line, time_column + 1,
                     "time " + text::FormatShortest(trace.time[k]) + " s with dt " +
                         text::FormatShortest(dt) + " s starts its step at " +
                         text::FormatShortest(start) + " s, but the previous row's step ends at " +
                         text::FormatShortest(end) +
                         " s (time is the step's middle): the dt column disagrees with the times");
  }
  if (trace.distance[k] < trace.distance[k - 1]) {
    throw InputError(source, line, distance_column + 1,
                     "dist " + text::FormatShortest(trace.distance[k]) +
                         " m is less than the previous row's " +
                         text::FormatShortest(trace.distance[k - 1]) +
                         " m: positions must not "
                         "decrease");
  }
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
  std::size_t target = optional("v_targ [km/h]");
  if (target == table.names.size()) target = optional("v_targ");
  const std::size_t grade = optional("grad [%]");
  const std::size_t step = optional("dt [s]");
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
    if (step < table.names.size()) {
      trace.step.push_back(number(step));
      CheckStep(trace, source, table.row_lines[r], step, time, distance);
    }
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

namespace {

// A function of time, linear between its nodes (strictly increasing times).
struct PiecewiseLinear {
  std::vector<double> t, y;
  double At(double at, std::size_t* hint) const {
    std::size_t k = *hint;
    while (k + 2 < t.size() && at > t[k + 1]) ++k;
    *hint = k;
    const double w = std::clamp((at - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0);
    return y[k] + w * (y[k + 1] - y[k]);
  }
};

}  // namespace

// Steps shorter than this [s] are merged into the previous one (below VECTO's 1e-4 s print).
constexpr double kMinimumStep = 1e-6;

MeasurementLog ResampleVectoTrace(const VectoTrace& trace, double dt, double r_wheel) {
  if (!(dt >= 0.01 && dt <= 10.0)) throw std::invalid_argument("dt must be in [0.01, 10] s");
  if (!(r_wheel > 0.0) || !std::isfinite(r_wheel)) {
    throw std::invalid_argument("r_wheel must be positive");
  }
  const std::size_t n = trace.time.size();
  // The steps: VECTO's own, or the uniform step of a 2.x trace (its times' spacing).
  std::vector<double> step = trace.step;
  if (step.empty()) {
    for (std::size_t k = 0; k < n; ++k) {
      step.push_back(k + 1 < n ? trace.time[k + 1] - trace.time[k]
                               : trace.time[k] - trace.time[k - 1]);
    }
  }
  // Nodes at the step boundaries: the first step's start, then each step's end.
  PiecewiseLinear s, energy, travelled;  // travelled: ∫ v_act dt (VECTO's speed)
  const double t0 = trace.time[0] - 0.5 * step[0];
  s.t.push_back(0.0);
  s.y.push_back(trace.distance[0] - trace.speed[0] * step[0]);
  energy.t.push_back(0.0);
  energy.y.push_back(0.0);
  travelled.t.push_back(0.0);
  travelled.y.push_back(0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const double end = trace.time[k] + 0.5 * step[k] - t0;
    if (!(end > s.t.back() + kMinimumStep)) {
      // A step shorter than the times' resolution (VECTO prints dt = 0 for one): its distance
      // joins the previous node, its energy (P dt ≈ 0) is dropped.
      if (k > 0 && end >= s.t.back() - kVectoStepTolerance) {
        s.y.back() = std::max(s.y.back(), trace.distance[k]);
        continue;
      }
      throw InputError(trace.source, 0, 0,
                       "the trace's steps do not advance at its row " + std::to_string(k + 1) +
                           " (time " + text::FormatShortest(trace.time[k]) + " s)");
    }
    s.t.push_back(end);
    s.y.push_back(std::max(trace.distance[k], s.y.back()));
    const double length = end - s.t[s.t.size() - 2];
    energy.t.push_back(end);
    energy.y.push_back(energy.y.back() + trace.wheel_power[k] * length);
    travelled.t.push_back(end);
    travelled.y.push_back(travelled.y.back() + trace.speed[k] * length);
  }
  const double last = s.t.back();
  std::vector<double> t, position, v, p, tau, gear, vref, theta;
  std::size_t hint_s = 0, hint_a = 0, hint_b = 0, hint_ea = 0, hint_eb = 0, row = 0;
  for (std::size_t j = 0;; ++j) {
    const double tj = static_cast<double>(j) * dt;
    if (tj > last + 1e-9 * last) break;
    const double a = std::max(0.0, tj - 0.5 * dt), b = std::min(last, tj + 0.5 * dt);
    const double ds = travelled.At(b, &hint_b) - travelled.At(a, &hint_a);
    const double de = energy.At(b, &hint_eb) - energy.At(a, &hint_ea);
    t.push_back(tj);
    position.push_back(s.At(tj, &hint_s));
    v.push_back(ds / (b - a));
    p.push_back(de / (b - a));
    tau.push_back(v.back() >= 1e-3 ? r_wheel * de / ds : 0.0);
    // The VECTO step holding t_j (its end the first boundary after t_j).
    while (row + 1 < n && tj >= trace.time[row] + 0.5 * step[row] - t0) ++row;
    gear.push_back(trace.gear[row]);
    if (!trace.target_speed.empty()) vref.push_back(trace.target_speed[row]);
    if (!trace.gradient.empty()) theta.push_back(trace.gradient[row]);
  }
  MeasurementLog log;
  log.AddColumn("t", std::move(t));
  log.AddColumn("s", std::move(position));
  log.AddColumn("v", std::move(v));
  log.AddColumn("tau", std::move(tau));
  log.AddColumn("p", std::move(p));
  log.AddColumn("gear", std::move(gear));
  if (!trace.target_speed.empty()) log.AddColumn("vref", std::move(vref));
  if (!trace.gradient.empty()) log.AddColumn("theta", std::move(theta));
  log.set_source(trace.source);
  log.set_sampling({SpeedSampling::kStepMean, PositionSampling::kInstant});
  return log;
}

void AddVectoTorque(double r_wheel, MeasurementLog* log) {
  const std::vector<double>& v = log->Column("v");
  const std::vector<double>& p = log->Column("p");
  std::vector<double> tau(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) tau[k] = v[k] >= 1e-3 ? p[k] * r_wheel / v[k] : 0.0;
  log->AddColumn("tau", std::move(tau));
  log->set_sampling({SpeedSampling::kStepMean, PositionSampling::kStepEnd});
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
