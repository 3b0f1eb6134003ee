#include "problems/driver_data.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "formats/errors.h"
#include "models/closed_loop.h"
#include "models/integrators.h"
#include "problems/random.h"

namespace longhaul {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Stepwise speed limits: a new limit every 150 s [m/s].
double SpeedLimit(double t) {
  static const double levels[] = {22.0, 20.0, 23.5, 21.0, 24.0, 19.5, 22.5};
  const auto index = static_cast<std::size_t>(t / 150.0) % (sizeof levels / sizeof levels[0]);
  return levels[index];
}

// Hills along the road: up to about ±4.5 %, periods of 2 km and 700 m.
double Slope(double s) {
  return 0.03 * std::sin(kTwoPi * s / 2000.0) + 0.015 * std::sin(kTwoPi * s / 700.0 + 0.5);
}

}  // namespace

bool DriverDataOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(dt > 0.0 && dt <= 1.0)) return fail("dt must be in (0, 1] s");
  if (!(duration >= 10.0 * dt && duration <= 1e6)) return fail("duration must cover 10 steps");
  if (!(power_noise >= 0.0 && speed_noise >= 0.0)) return fail("noise must be non-negative");
  if (!(outlier_fraction >= 0.0 && outlier_fraction < 0.5)) {
    return fail("outlier_fraction must be in [0, 0.5)");
  }
  return true;
}

MeasurementLog ConstructDriverData(const models::TruckParams& truck,
                                   const models::DriverParams& driver,
                                   const DriverDataOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const auto rows = static_cast<std::size_t>(std::llround(options.duration / options.dt)) + 1;
  std::vector<double> t(rows), s(rows), v(rows), tau(rows), theta(rows), p(rows), vref(rows),
      integral(rows);
  // Start at the first limit, with the integrator that holds it on the first slope.
  models::TimeLoopState<double> x(0.0, SpeedLimit(0.0), 0.0);
  const double hold_power =
      models::SteadyStateTorque(truck, x(1), Slope(0.0)) / truck.r_wheel * x(1);
  x(2) = options.model == models::DriverModel::kModel1 ? hold_power / driver.Ki : hold_power;
  for (std::size_t k = 0; k < rows; ++k) {
    t[k] = static_cast<double>(k) * options.dt;
    s[k] = x(0);
    v[k] = x(1);
    integral[k] = x(2);
    vref[k] = SpeedLimit(t[k]);
    theta[k] = Slope(x(0));
    const models::DriverOutput<double> out =
        models::EvaluateDriver(driver, options.model, options.saturation, vref[k] - x(1), x(2));
    p[k] = out.saturated_power;
    tau[k] = models::TorqueFromPower(truck, x(1), out.saturated_power);
    const double limit = vref[k], slope = theta[k];
    x = models::EulerStep(
        [&](double, const models::TimeLoopState<double>& state) {
          return models::ClosedLoopTimeDynamics(truck, driver, options.model, options.saturation,
                                                state, limit, slope);
        },
        x, options.dt);
  }
  // Gross outliers where the truck accelerates (e > 0.05 m/s), where a real truck shifts gears
  // (the torque dips of Fig. 4.1): as many as outlier_fraction of all samples.
  std::size_t accelerating = 0;
  for (std::size_t k = 0; k < rows; ++k) accelerating += vref[k] - v[k] > 0.05 ? 1 : 0;
  const double dip_probability =
      accelerating == 0 ? 0.0
                        : std::min(1.0, options.outlier_fraction * static_cast<double>(rows) /
                                            static_cast<double>(accelerating));
  std::vector<double> p_measured = p, v_measured = v;
  NormalGenerator normal(options.seed);
  for (std::size_t k = 0; k < rows; ++k) {
    p_measured[k] += options.power_noise * normal();
    v_measured[k] += options.speed_noise * normal();
    if (vref[k] - v[k] > 0.05 && normal.Uniform() < dip_probability) {
      p_measured[k] -= options.outlier_depth * (0.5 + normal.Uniform());
    }
  }
  MeasurementLog log;
  log.AddColumn("t", t);
  log.AddColumn("s", s);
  log.AddColumn("v", v_measured);
  log.AddColumn("tau", tau);
  log.AddColumn("theta", theta);
  log.AddColumn("p", p_measured);
  log.AddColumn("vref", vref);
  log.AddColumn("s_true", s);
  log.AddColumn("v_true", v);
  log.AddColumn("tau_true", tau);
  log.AddColumn("theta_true", theta);
  log.AddColumn("p_true", p);
  log.AddColumn("I_true", integral);
  return log;
}

DriverDataOptions Fig619DataOptions() {
  DriverDataOptions options;
  options.model = models::DriverModel::kModel2;
  options.saturation = models::Saturation::kSmooth;
  options.speed_noise = 0.05;
  return options;
}

Road RoadOfDriverLog(const MeasurementLog& log) {
  const auto& s = log.Column("s_true");
  const auto& vref = log.Column("vref");
  const auto& theta = log.Column("theta_true");
  Road road;
  road.source = log.source();
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (!road.s.empty() && !(s[k] > road.s.back())) continue;
    const double alt =
        road.s.empty() ? 0.0 : road.alt.back() + (s[k] - road.s.back()) * std::tan(theta[k - 1]);
    road.s.push_back(s[k]);
    road.vlim.push_back(vref[k]);
    road.alt.push_back(alt);
    road.stop.push_back(0.0);
  }
  if (road.size() < 2) {
    throw InputError(log.source(), 0, 0, "the truck never moves, so the log gives no road");
  }
  return road;
}

DriverFitData PrepareDriverFit(const MeasurementLog& log, double p_max, double margin, double from,
                               double to) {
  if (!(p_max > 0.0) || !(margin >= 0.0) || margin >= p_max) {
    throw OptionError("--pmax must be positive and larger than the saturation margin");
  }
  const auto& t = log.Column("t");
  const auto& v = log.Column("v");
  const auto& p = log.Column("p");
  const auto& vref = log.Column("vref");
  DriverFitData data;
  data.dt = log.dt();
  const bool whole = from > to;
  std::vector<std::size_t> rows;
  for (std::size_t k = 0; k < log.rows(); ++k) {
    if (whole || (t[k] >= from && t[k] <= to)) rows.push_back(k);
  }
  // Saturated: |p^m| within the margin of p_max; a gap of at most kLongestGap unsaturated samples
  // between saturated ones is noise inside one saturated run (a 3σ dip happens once in ≈ 700
  // samples) and is counted as saturated, so that it neither integrates nor starts a segment.
  constexpr std::size_t kLongestGap = 2;
  std::vector<bool> saturated(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    saturated[i] = std::abs(p[rows[i]]) >= p_max - margin;
  }
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (saturated[i] || !saturated[i - 1]) continue;
    std::size_t end = i;
    while (end < rows.size() && !saturated[end] && end - i < kLongestGap) ++end;
    if (end < rows.size() && saturated[end]) {
      for (std::size_t j = i; j < end; ++j) saturated[j] = true;
    }
  }
  double running = 0.0;
  int segment = 0;
  if (!rows.empty()) data.first_time = t[rows.front()];
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::size_t k = rows[i];
    const double error = vref[k] - v[k];
    data.error.push_back(error);
    data.integral.push_back(running);
    data.power.push_back(p[k]);
    data.saturated.push_back(saturated[i]);
    data.fitted.push_back(p[k] > 0.0 && !saturated[i]);  // (4.10)
    if (i > 0 && saturated[i - 1] && !saturated[i]) ++segment;
    data.segment.push_back(segment);
    running += (saturated[i] ? 0.0 : error) * data.dt;  // (4.8)
  }
  data.segments = segment + 1;
  std::size_t fitted = 0;
  for (bool f : data.fitted) fitted += f ? 1 : 0;
  if (data.error.size() < 10 || fitted == 0) {
    throw InputError(log.source(), 0, 0,
                     "the fit range holds " + std::to_string(data.error.size()) + " samples, " +
                         std::to_string(fitted) +
                         " of them with positive unsaturated power; it needs at least 10 and 1 "
                         "(check --from/--to and --pmax)");
  }
  return data;
}

std::vector<std::string> PowerLimitWarnings(const DriverFitData& data, double p_max,
                                            double margin) {
  std::vector<std::string> warnings;
  const std::size_t n = data.power.size();
  if (n == 0) return warnings;
  std::size_t above = 0;
  double largest = 0.0;
  for (double p : data.power) {
    if (std::abs(p) > p_max + margin) ++above;
    largest = std::max(largest, std::abs(p));
  }
  const double share = static_cast<double>(above) / static_cast<double>(n);
  char line[400];
  if (share > kPowerCheckShare) {
    std::snprintf(line, sizeof line,
                  "%.1f %% of the samples have |p| above --pmax %.6g W by more than the margin "
                  "(the largest is %.6g W): the truck's limit is higher than stated",
                  100.0 * share, p_max, largest);
    warnings.emplace_back(line);
  }
  if (largest < p_max - margin) {
    std::vector<double> plateau;
    for (double p : data.power) {
      if (std::abs(p) >= largest - 2.0 * margin) plateau.push_back(std::abs(p));
    }
    const double plateau_share = static_cast<double>(plateau.size()) / static_cast<double>(n);
    if (plateau_share > kPowerCheckShare) {
      std::nth_element(plateau.begin(), plateau.begin() + plateau.size() / 2, plateau.end());
      const double median = plateau[plateau.size() / 2];
      std::snprintf(line, sizeof line,
                    "%.1f %% of the samples sit within 2 x the margin of the log's largest |p| "
                    "%.6g W, below --pmax %.6g W minus the margin: a power limit the fit does not "
                    "mask? (--pmax %.0f fits that plateau)",
                    100.0 * plateau_share, largest, p_max, median);
      warnings.emplace_back(line);
    }
  }
  return warnings;
}

const char* DriverWindowName(DriverWindowKind kind) {
  switch (kind) {
    case DriverWindowKind::kUnsaturated:
      return "unsaturated positive power";
    case DriverWindowKind::kLongNegative:
      return "long negative power";
    case DriverWindowKind::kSaturation:
      return "one saturation";
    case DriverWindowKind::kTwoSaturations:
      break;
  }
  return "two saturations and gear shifts";
}

std::vector<DriverWindow> FindDriverWindows(const MeasurementLog& log, double p_max, double margin,
                                            double length) {
  const auto& t = log.Column("t");
  const auto& p = log.Column("p");
  const auto& gear = log.Column("gear");
  const double dt = log.dt();
  const auto span = static_cast<std::size_t>(std::llround(length / dt));
  const auto step = std::max<std::size_t>(1, span / 10);
  const auto min_saturated = static_cast<std::size_t>(std::llround(2.0 / dt));
  const auto min_negative = static_cast<std::size_t>(std::llround(60.0 / dt));
  std::vector<DriverWindow> found;
  auto have = [&](DriverWindowKind kind) {
    for (const DriverWindow& w : found) {
      if (w.kind == kind) return true;
    }
    return false;
  };
  for (std::size_t start = 0; start + span < log.rows() && found.size() < 4; start += step) {
    std::size_t positive = 0, saturated_runs = 0, shifts = 0, run = 0, negative_run = 0,
                longest_negative = 0;
    for (std::size_t k = start; k < start + span; ++k) {
      positive += p[k] > 0.0 ? 1 : 0;
      const bool saturated = std::abs(p[k]) >= p_max - margin;
      run = saturated ? run + 1 : 0;
      if (run == min_saturated) ++saturated_runs;
      negative_run = p[k] < 0.0 ? negative_run + 1 : 0;
      longest_negative = std::max(longest_negative, negative_run);
      if (k > start && gear[k] != gear[k - 1]) ++shifts;
    }
    const DriverWindow window{DriverWindowKind::kUnsaturated, t[start], t[start + span]};
    auto add = [&](DriverWindowKind kind) {
      if (have(kind)) return;
      DriverWindow w = window;
      w.kind = kind;
      found.push_back(w);
    };
    if (saturated_runs == 0 && shifts == 0 && positive >= span * 8 / 10) {
      add(DriverWindowKind::kUnsaturated);
    }
    if (saturated_runs == 0 && longest_negative >= min_negative) {
      add(DriverWindowKind::kLongNegative);
    }
    if (saturated_runs == 1) add(DriverWindowKind::kSaturation);
    if (saturated_runs >= 2 && shifts >= 2) add(DriverWindowKind::kTwoSaturations);
  }
  std::sort(found.begin(), found.end(),
            [](const DriverWindow& a, const DriverWindow& b) { return a.kind < b.kind; });
  return found;
}

}  // namespace longhaul
