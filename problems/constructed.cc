#include "problems/constructed.h"

#include <cmath>
#include <numbers>
#include <vector>

#include "formats/errors.h"
#include "models/integrators.h"
#include "problems/random.h"

namespace longhaul {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// The rich inputs, as functions of time (see the header for the design).
double RichSlope(double t) {
  return 0.020 * std::sin(kTwoPi * t / 90.0 + 0.3) + 0.008 * std::sin(kTwoPi * t / 23.0 + 1.1);
}
double RichSetSpeed(double t) {
  return 21.0 + 2.5 * std::sin(kTwoPi * t / 150.0) + 1.0 * std::sin(kTwoPi * t / 47.0 + 0.7);
}
constexpr double kRichPullTime = 10.0;        // time constant of the pull to the set speed [s]
constexpr double kRichTorqueRipple = 1500.0;  // [Nm]
constexpr double kRichRipplePeriod = 11.0;    // [s]

double RichTorque(const models::TruckParams& truck, double t, double v, double theta) {
  const double pull = models::EquivalentMass(truck) * (RichSetSpeed(t) - v) / kRichPullTime;
  return models::SteadyStateTorque(truck, v, theta) + truck.r_wheel * pull +
         kRichTorqueRipple * std::sin(kTwoPi * t / kRichRipplePeriod);
}

}  // namespace

bool ConstructOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(dt > 0.0) || !std::isfinite(dt) || dt > 10.0) {
    return fail("dt must be in (0, 10] s");
  }
  if (!(duration >= 2.0 * dt) || !std::isfinite(duration) || duration > 1e6) {
    return fail("duration must cover at least two steps and at most 1e6 s");
  }
  if (!(noise.s >= 0.0 && noise.v >= 0.0 && noise.tau >= 0.0 && noise.theta >= 0.0) ||
      !std::isfinite(noise.s + noise.v + noise.tau + noise.theta)) {
    return fail("noise deviations must be finite and non-negative");
  }
  return true;
}

MeasurementLog ConstructData(const models::TruckParams& truck, const ConstructOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const auto rows = static_cast<std::size_t>(std::llround(options.duration / options.dt)) + 1;

  std::vector<double> t(rows), s_true(rows), v_true(rows), tau_true(rows), theta_true(rows);
  const bool rich = options.kind == ConstructedKind::kRich;
  models::TruckState<double> x(0.0, rich ? RichSetSpeed(0.0) : kPoorSpeed);
  const double poor_torque = models::SteadyStateTorque(truck, kPoorSpeed, kPoorSlope);
  for (std::size_t k = 0; k < rows; ++k) {
    t[k] = static_cast<double>(k) * options.dt;
    s_true[k] = x(0);
    v_true[k] = x(1);
    theta_true[k] = rich ? RichSlope(t[k]) : kPoorSlope;
    tau_true[k] = rich ? RichTorque(truck, t[k], x(1), theta_true[k]) : poor_torque;
    const double tau = tau_true[k];
    const double theta = theta_true[k];
    x = models::EulerStep(
        [&](double, const models::TruckState<double>& state) {
          return models::TruckDynamics(truck, state, tau, theta);
        },
        x, options.dt);
  }

  std::vector<double> s = s_true, v = v_true, tau = tau_true, theta = theta_true;
  if (options.add_noise) {
    NormalGenerator normal(options.seed);
    for (std::size_t k = 0; k < rows; ++k) {
      s[k] += options.noise.s * normal();
      v[k] += options.noise.v * normal();
      tau[k] += options.noise.tau * normal();
      theta[k] += options.noise.theta * normal();
    }
  }

  MeasurementLog log;
  log.AddColumn("t", std::move(t));
  log.AddColumn("s", std::move(s));
  log.AddColumn("v", std::move(v));
  log.AddColumn("tau", std::move(tau));
  log.AddColumn("theta", std::move(theta));
  log.AddColumn("s_true", std::move(s_true));
  log.AddColumn("v_true", std::move(v_true));
  log.AddColumn("tau_true", std::move(tau_true));
  log.AddColumn("theta_true", std::move(theta_true));
  return log;
}

double MeasuredNoiseDeviation(const MeasurementLog& log, const std::string& name) {
  const std::vector<double>& measured = log.Column(name);
  const std::vector<double>& truth = log.Column(name + "_true");
  const auto n = static_cast<double>(measured.size());
  double mean = 0.0;
  for (std::size_t k = 0; k < measured.size(); ++k) mean += measured[k] - truth[k];
  mean /= n;
  double sum_squares = 0.0;
  for (std::size_t k = 0; k < measured.size(); ++k) {
    const double d = measured[k] - truth[k] - mean;
    sum_squares += d * d;
  }
  return std::sqrt(sum_squares / (n - 1.0));
}

}  // namespace longhaul
