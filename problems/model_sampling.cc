// The log in the model's sampling (problems/model_sampling.h).
#include "problems/model_sampling.h"

#include <cmath>
#include <utility>
#include <vector>

#include "formats/errors.h"

namespace longhaul {
namespace {

// r_k or φ_k: the log's rolling_fraction column, checked, or the standstill rule of `instant`.
std::vector<double> RollingOf(const MeasurementLog& log, double standstill_speed, bool instant) {
  const std::vector<double>& v = log.Column("v");
  const std::size_t n = v.size();
  std::vector<double> rolling(n, 1.0);
  if (log.Has(kRollingFractionColumn)) {
    rolling = log.Column(kRollingFractionColumn);
    for (std::size_t k = 0; k < n; ++k) {
      if (!(rolling[k] >= 0.0 && rolling[k] <= 1.0)) {
        throw InputError(log.source(), 0, 0,
                         std::string(kRollingFractionColumn) + " is " + std::to_string(rolling[k]) +
                             " in row " + std::to_string(k + 1) +
                             " of the data; it is the part of the step the truck rolls, in [0, 1]");
      }
    }
    return rolling;
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (instant) {
      rolling[k] = k + 1 < n ? RollingFraction(v[k], v[k + 1], standstill_speed) : 1.0;
    } else {
      rolling[k] = v[k] <= standstill_speed ? 0.0 : 1.0;
    }
  }
  return rolling;
}

}  // namespace

MeasurementLog ModelSamples(const MeasurementLog& log, double standstill_speed) {
  if (!(standstill_speed >= 0.0) || !std::isfinite(standstill_speed)) {
    throw OptionError("the standstill speed must be finite and not negative");
  }
  for (const std::string& name : kTruckEstimationColumns) log.Column(name);  // throws if absent
  const bool instant = log.sampling().speed == SpeedSampling::kInstant;
  if (instant && log.Has(kRollingFractionColumn)) {
    RollingOf(log, standstill_speed, true);  // validates
    return log;
  }
  const std::size_t n = log.rows();
  std::vector<double> rolling = RollingOf(log, standstill_speed, instant);
  std::vector<double> s = log.Column("s");
  std::vector<double> tau = log.Column("tau");
  std::vector<double> theta = log.Column("theta");
  if (!instant) {
    const std::vector<double>& v = log.Column("v");
    const double half_step = 0.5 * log.dt();
    const PositionSampling position = log.sampling().position;
    for (std::size_t k = 0; k < n; ++k) {
      if (position == PositionSampling::kStepEnd) s[k] -= 2.0 * half_step * v[k];
      if (position == PositionSampling::kInstant) s[k] -= half_step * v[k];
    }
    const std::vector<double>& tau_step = log.Column("tau");
    const std::vector<double>& theta_step = log.Column("theta");
    const std::vector<double> step_rolling = rolling;
    for (std::size_t k = 0; k + 1 < n; ++k) {
      const double first = 0.5 * step_rolling[k], second = 0.5 * step_rolling[k + 1];
      rolling[k] = first + second;
      if (rolling[k] > 0.0) {
        tau[k] = (first * tau_step[k] + second * tau_step[k + 1]) / rolling[k];
        theta[k] = (first * theta_step[k] + second * theta_step[k + 1]) / rolling[k];
      }
    }
    rolling[n - 1] *= 0.5;
  }
  MeasurementLog out;
  for (const std::string& name : log.names()) {
    if (name == kRollingFractionColumn) continue;
    if (name == "s") {
      out.AddColumn(name, s);
    } else if (name == "tau") {
      out.AddColumn(name, tau);
    } else if (name == "theta") {
      out.AddColumn(name, theta);
    } else {
      out.AddColumn(name, log.Column(name));
    }
  }
  out.AddColumn(kRollingFractionColumn, std::move(rolling));
  out.set_source(log.source());
  return out;
}

}  // namespace longhaul
