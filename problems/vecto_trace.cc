// VECTO's outputs and the comparison figures (problems/vecto_trace.h).
#include "problems/vecto_trace.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "problems/atomic_file.h"
#include "problems/errors.h"
#include "problems/random.h"

namespace longhaul {
namespace {

// A VECTO CSV: header names (trimmed, byte order mark dropped) and the rows as text fields.
struct CsvTable {
  std::vector<std::string> names;
  std::vector<std::vector<std::string>> rows;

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

CsvTable ReadCsv(const std::filesystem::path& path) {
  std::string content = ReadWholeFile(path);
  if (content.rfind("\xEF\xBB\xBF", 0) == 0) content.erase(0, 3);
  std::istringstream in(content);
  std::string line;
  CsvTable table;
  if (!std::getline(in, line)) throw InputError(path.string(), 0, 0, "the file is empty");
  std::stringstream header(line);
  std::string field;
  while (std::getline(header, field, ',')) table.names.push_back(Trim(field));
  while (std::getline(in, line)) {
    if (Trim(line).empty()) continue;
    std::vector<std::string> row;
    std::stringstream fields(line);
    while (std::getline(fields, field, ',')) row.push_back(Trim(field));
    row.resize(table.names.size());
    table.rows.push_back(std::move(row));
  }
  return table;
}

// A field as a number; VECTO writes "-" where a value does not apply (read as 0).
double Number(const std::string& field) {
  if (field.empty() || field == "-") return 0.0;
  return std::strtod(field.c_str(), nullptr);
}

double Interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  const auto hi = std::upper_bound(x.begin(), x.end(), at);
  if (hi == x.begin()) return y.front();
  if (hi == x.end()) return y.back();
  const std::size_t i = static_cast<std::size_t>(hi - x.begin());
  return y[i - 1] + (at - x[i - 1]) / (x[i] - x[i - 1]) * (y[i] - y[i - 1]);
}

// Speed against strictly increasing distance (standing rows dropped).
void OnDistance(const std::vector<double>& s, const std::vector<double>& v, std::vector<double>* x,
                std::vector<double>* y) {
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (!x->empty() && !(s[k] > x->back())) continue;
    x->push_back(s[k]);
    y->push_back(v[k]);
  }
}

}  // namespace

VectoTrace ReadVectoTrace(const std::filesystem::path& path) {
  const std::string source = path.string();
  const CsvTable table = ReadCsv(path);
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
  for (const std::vector<std::string>& row : table.rows) {
    if (target < table.names.size()) trace.target_speed.push_back(Number(row[target]) / 3.6);
    if (grade < table.names.size()) {
      trace.gradient.push_back(std::atan(Number(row[grade]) / 100.0));
    }
    trace.time.push_back(Number(row[time]));
    trace.distance.push_back(Number(row[distance]));
    trace.speed.push_back(Number(row[speed]) / 3.6);
    trace.gear.push_back(Number(row[gear]));
    trace.wheel_power.push_back(1000.0 * Number(row[power]));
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

MeasurementLog AddMeasurementNoise(const MeasurementLog& log, const NoiseDeviations& deviations,
                                   double power_deviation, std::uint64_t seed) {
  NormalGenerator normal(seed);
  MeasurementLog noisy;
  for (const std::string& name : log.names()) {
    std::vector<double> values = log.Column(name);
    double deviation = 0.0;
    if (name == "s") deviation = deviations.s;
    if (name == "v") deviation = deviations.v;
    if (name == "theta") deviation = deviations.theta;
    if (name == "p") deviation = power_deviation;
    if (deviation > 0.0) {
      for (double& x : values) x = normal(x, deviation);
    }
    noisy.AddColumn(name, std::move(values));
  }
  noisy.set_source(log.source());
  return noisy;
}

VectoSums ReadVectoSums(const std::filesystem::path& path, const std::string& cycle,
                        double loading) {
  const std::string source = path.string();
  const CsvTable table = ReadCsv(path);
  const std::size_t cycle_column = table.Index("Cycle [-]", source);
  const std::size_t loading_column = table.Index("Loading [kg]", source);
  const std::size_t time = table.Index("time [s]", source);
  const std::size_t distance = table.Index("distance [km]", source);
  const std::size_t roll = table.Index("Eroll [kWh]", source);
  const std::size_t air = table.Index("Eair [kWh]", source);
  const std::size_t brake = table.Index("Ebrake [kWh]", source);
  const std::size_t positive = table.Index("PwheelPos [kW]", source);
  constexpr double kWh = 3.6e6;
  for (const std::vector<std::string>& row : table.rows) {
    if (row[cycle_column] != cycle || Number(row[loading_column]) != loading) continue;
    VectoSums sums;
    sums.time = Number(row[time]);
    sums.distance = 1000.0 * Number(row[distance]);
    sums.roll = -kWh * Number(row[roll]);
    sums.air = -kWh * Number(row[air]);
    sums.brake = -kWh * Number(row[brake]);
    sums.wheel_positive = 1000.0 * Number(row[positive]) * sums.time;
    return sums;
  }
  throw InputError(
      source, 0, 0,
      "no row for cycle '" + cycle + "' with loading " + std::to_string(loading) + " kg");
}

VectoComparison CompareWithVecto(const PlantResult& ours, int top_gear, const VectoTrace& trace,
                                 const VectoSums& sums) {
  VectoComparison c;
  std::vector<double> ours_s, ours_v, vecto_s, vecto_v;
  OnDistance(ours.log.Column("s_true"), ours.log.Column("v_true"), &ours_s, &ours_v);
  OnDistance(trace.distance, trace.speed, &vecto_s, &vecto_v);
  const double length = std::min(ours_s.back(), vecto_s.back());
  double sum = 0.0;
  int points = 0;
  for (double x = 0.0; x <= length; x += 10.0, ++points) {
    sum += std::abs(Interpolate(ours_s, ours_v, x) - Interpolate(vecto_s, vecto_v, x));
  }
  c.mean_speed_difference = sum / points;
  c.duration = ours.summary.duration;
  c.vecto_duration = sums.time;
  c.wheel_positive = ours.summary.energy.wheel_positive;
  const double step = trace.time[1] - trace.time[0];
  for (double p : trace.wheel_power) c.vecto_wheel_positive += std::max(p, 0.0) * step;
  c.roll = ours.summary.energy.roll;
  c.vecto_roll = sums.roll;
  c.air = ours.summary.energy.air;
  c.vecto_air = sums.air;
  const std::vector<double>& gear_time = ours.summary.gear_time;
  c.top_gear_share = top_gear < static_cast<int>(gear_time.size()) && ours.summary.moving_time > 0
                         ? gear_time[static_cast<std::size_t>(top_gear)] / ours.summary.moving_time
                         : 0.0;
  int moving = 0;
  int top = 0;
  for (std::size_t k = 0; k < trace.speed.size(); ++k) {
    if (trace.speed[k] > 0.0) {
      ++moving;
      if (trace.gear[k] == top_gear) ++top;
    }
  }
  c.vecto_top_gear_share = moving > 0 ? static_cast<double>(top) / moving : 0.0;
  return c;
}

}  // namespace longhaul
