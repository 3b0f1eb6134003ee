// Our drive against VECTO's, and noise on a VECTO log (problems/vecto_comparison.h).
#include "problems/vecto_comparison.h"

#include <algorithm>
#include <cmath>

#include "problems/random.h"

namespace longhaul {
namespace {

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
  noisy.set_sampling(log.sampling());
  return noisy;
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
