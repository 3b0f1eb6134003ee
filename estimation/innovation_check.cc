// innovation_check.h states what is computed.
#include "estimation/innovation_check.h"

#include <ceres/jet.h>

#include <cmath>
#include <cstdio>

namespace longhaul {

InnovationCheck CheckInnovations(const MeasurementLog& data, const models::TruckParams& truck,
                                 const NoiseDeviations& sigma) {
  InnovationCheck check;
  if (data.rows() < 2) return check;
  const MeasurementLog log = ModelSamples(data);  // the model's sampling and φ_k (issue 21)
  const std::vector<double>& rolling = log.Column(kRollingFractionColumn);
  const std::vector<double>& t = log.Column("t");
  const std::vector<double>& s = log.Column("s");
  const std::vector<double>& v = log.Column("v");
  const std::vector<double>& tau = log.Column("tau");
  const std::vector<double>& theta = log.Column("theta");
  // f and its derivatives in (v, τ, θ) at the measured values, by a Jet of three slots.
  using Jet = ceres::Jet<double, 3>;
  const models::BasicTruckParams<Jet> jet_truck = truck.Cast<Jet>();
  double sum_s = 0.0, sum_v = 0.0;
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    const double dt = t[k + 1] - t[k];
    if (!(dt > 0.0)) continue;
    const Jet f = rolling[k] * models::TruckAcceleration(jet_truck, Jet(v[k], 0), Jet(tau[k], 1),
                                                         Jet(theta[k], 2));
    const double e_s = s[k + 1] - s[k] - dt * v[k];
    const double e_v = v[k + 1] - v[k] - dt * f.a;
    const double var_s = 2.0 * sigma.s * sigma.s + dt * dt * sigma.v * sigma.v;
    const double carried = 1.0 + dt * f.v(0);
    const double var_v =
        sigma.v * sigma.v * (1.0 + carried * carried) +
        dt * dt *
            (f.v(1) * f.v(1) * sigma.tau * sigma.tau + f.v(2) * f.v(2) * sigma.theta * sigma.theta);
    sum_s += e_s * e_s / var_s;
    sum_v += e_v * e_v / var_v;
    ++check.samples;
  }
  if (check.samples > 0) {
    check.s_ratio = std::sqrt(sum_s / check.samples);
    check.v_ratio = std::sqrt(sum_v / check.samples);
  }
  return check;
}

std::vector<std::string> InnovationWarnings(const InnovationCheck& check,
                                            const NoiseDeviations& sigma, double factor) {
  std::vector<std::string> warnings;
  if (check.samples == 0) return warnings;
  const struct {
    const char* name;
    double ratio;
    double stated;
  } channels[] = {{"s", check.s_ratio, sigma.s}, {"v", check.v_ratio, sigma.v}};
  for (const auto& channel : channels) {
    if (!std::isfinite(channel.ratio)) continue;
    char line[400];
    if (channel.ratio > factor) {
      std::snprintf(line, sizeof line,
                    "the log's %s innovations are %.3g times what the stated sigma %.3g implies: "
                    "the data are noisier than stated, or the model does not fit them (--sigma "
                    "%s=%.2g fits them)",
                    channel.name, channel.ratio, channel.stated, channel.name,
                    channel.ratio * channel.stated);
      warnings.emplace_back(line);
    } else if (channel.ratio < 1.0 / factor) {
      std::snprintf(line, sizeof line,
                    "the log's %s innovations are %.3g of what the stated sigma %.3g implies: the "
                    "measurements are more exact than stated, or their noise is not white (--sigma "
                    "%s=%.2g fits them)",
                    channel.name, channel.ratio, channel.stated, channel.name,
                    channel.ratio * channel.stated);
      warnings.emplace_back(line);
    }
  }
  return warnings;
}

}  // namespace longhaul
