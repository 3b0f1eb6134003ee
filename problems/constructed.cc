#include "problems/constructed.h"

#include <algorithm>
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

// The truth's input and phase step by step: the kind's inputs while cruising, and the stops of
// the header (braking to 0 exactly at a sample, standing, launching).
class TruthInputs {
 public:
  TruthInputs(const models::TruckParams& truck, const ConstructOptions& options)
      : truck_(truck), options_(options) {
    for (int i = 0; i < options.stops; ++i) {
      stand_starts_.push_back(options.duration * (i + 1) / (options.stops + 1) -
                              0.5 * options.stop_duration);
    }
  }

  // The torque of the step whose input is taken at time t with the speed v at its start, and
  // whether the truck stands through it. Call once per step, in order.
  double Torque(double t, double v, double theta, bool* stands) {
    *stands = false;
    const double mass = models::EquivalentMass(truck_);
    if (phase_ == Phase::kCruise && next_stop_ < stand_starts_.size() &&
        t + v / kStopDeceleration >= stand_starts_[next_stop_]) {
      braking_steps_left_ = std::max(1L, std::lround(v / (kStopDeceleration * options_.dt)));
      deceleration_ = v / (static_cast<double>(braking_steps_left_) * options_.dt);
      phase_ = Phase::kBraking;
    }
    switch (phase_) {
      case Phase::kBraking:
        if (--braking_steps_left_ == 0) {
          phase_ = Phase::kStanding;
          stand_end_ = t + options_.dt + options_.stop_duration;
          ++next_stop_;
        }
        return models::SteadyStateTorque(truck_, v, theta) - truck_.r_wheel * mass * deceleration_;
      case Phase::kStanding:
        if (t + 0.5 * options_.dt < stand_end_) {
          *stands = true;
          return 0.0;
        }
        phase_ = Phase::kLaunching;
        [[fallthrough]];
      case Phase::kLaunching:
        if (v < SetSpeed(t)) {
          return models::SteadyStateTorque(truck_, v, theta) +
                 truck_.r_wheel * mass * kStopDeceleration;
        }
        phase_ = Phase::kCruise;
        [[fallthrough]];
      case Phase::kCruise:
        break;
    }
    return options_.kind == ConstructedKind::kRich
               ? RichTorque(truck_, t, v, theta)
               : models::SteadyStateTorque(truck_, kPoorSpeed, kPoorSlope);
  }
  // True right after the step that ends a braking phase: the speed is then 0 exactly.
  bool JustStopped() const { return phase_ == Phase::kStanding && stand_end_ > 0.0; }

 private:
  enum class Phase { kCruise, kBraking, kStanding, kLaunching };
  double SetSpeed(double t) const {
    return options_.kind == ConstructedKind::kRich ? RichSetSpeed(t) : kPoorSpeed;
  }
  const models::TruckParams& truck_;
  const ConstructOptions& options_;
  std::vector<double> stand_starts_;
  std::size_t next_stop_ = 0;
  Phase phase_ = Phase::kCruise;
  long braking_steps_left_ = 0;
  double deceleration_ = 0.0;
  double stand_end_ = 0.0;
};

// The measured and true columns of a log.
struct Columns {
  std::vector<double> t, s_true, v_true, tau_true, theta_true;
  std::vector<bool> stands;  // the truck stands through the row (its speed reads 0)
};

// The truth: forward Euler (2.5) of (2.4s) with the log's step (v=instant), or kSubsteps
// sub-steps per step written as step means (v=step_mean); see the header.
Columns SimulateTruth(const models::TruckParams& truck, const ConstructOptions& options,
                      std::size_t rows) {
  Columns c;
  const bool rich = options.kind == ConstructedKind::kRich;
  const bool means = options.sampling.speed == SpeedSampling::kStepMean;
  const int substeps = means ? kSubsteps : 1;
  const double h = options.dt / substeps;
  TruthInputs inputs(truck, options);
  models::TruckState<double> x(0.0, rich ? RichSetSpeed(0.0) : kPoorSpeed);
  for (std::size_t k = 0; k < rows; ++k) {
    const double t = static_cast<double>(k) * options.dt;
    const double theta = rich ? RichSlope(t) : kPoorSlope;
    bool stands = false;
    const double tau = inputs.Torque(t, x(1), theta, &stands);
    const models::TruckState<double> start = x;
    for (int j = 0; j < substeps; ++j) {
      const models::TruckState<double> next = models::EulerStep(
          [&](double, const models::TruckState<double>& state) {
            return models::TruckDynamicsRolling(truck, state, tau, theta, stands ? 0.0 : 1.0);
          },
          x, h);
      // A log of step means: each sub-step at a constant acceleration, its distance exact for it
      // (the instantaneous log keeps the Euler step (2.5) itself).
      x(0) = means ? x(0) + 0.5 * h * (x(1) + next(1)) : next(0);
      x(1) = next(1);
    }
    if (inputs.JustStopped() && !stands) x(1) = 0.0;  // the braking lands on 0 (to rounding)
    c.t.push_back(t);
    c.theta_true.push_back(theta);
    c.tau_true.push_back(tau);
    c.stands.push_back(stands);
    if (means) {
      // The mean of the sub-steps' path (its positions are their left Riemann sum), so that
      // s[k] − s[k−1] = Δt·v[k] holds as VECTO's does.
      c.v_true.push_back((x(0) - start(0)) / options.dt);
      c.s_true.push_back(options.sampling.position == PositionSampling::kStepStart ? start(0)
                         : options.sampling.position == PositionSampling::kStepEnd
                             ? x(0)
                             : 0.5 * (start(0) + x(0)));
    } else {
      c.v_true.push_back(start(1));
      c.s_true.push_back(start(0));
    }
  }
  return c;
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
  if (stops < 0 || stops > 1000) return fail("stops must be between 0 and 1000");
  if (!(stop_duration > 0.0) || !std::isfinite(stop_duration) || stop_duration > 1e5) {
    return fail("the stop duration must be in (0, 1e5] s");
  }
  if (stops > 0 && duration / (stops + 1) < stop_duration + 2.0 * 25.0 / kStopDeceleration) {
    return fail(
        "the stops do not fit: each needs its stop duration and about 100 s to brake "
        "and launch; use fewer stops or a longer duration");
  }
  if (sampling.speed == SpeedSampling::kInstant &&
      sampling.position != PositionSampling::kInstant) {
    return fail("v=instant takes s=instant");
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
  Columns c = SimulateTruth(truck, options, rows);

  std::vector<double> s = c.s_true, v = c.v_true, tau = c.tau_true, theta = c.theta_true;
  if (options.add_noise) {
    NormalGenerator normal(options.seed);
    for (std::size_t k = 0; k < rows; ++k) {
      s[k] += options.noise.s * normal();
      const double speed_noise = options.noise.v * normal();
      if (!c.stands[k]) v[k] += speed_noise;  // a standing truck's speed reads 0 (see header)
      tau[k] += options.noise.tau * normal();
      theta[k] += options.noise.theta * normal();
    }
  }

  MeasurementLog log;
  log.AddColumn("t", std::move(c.t));
  log.AddColumn("s", std::move(s));
  log.AddColumn("v", std::move(v));
  log.AddColumn("tau", std::move(tau));
  log.AddColumn("theta", std::move(theta));
  log.AddColumn("s_true", std::move(c.s_true));
  log.AddColumn("v_true", std::move(c.v_true));
  log.AddColumn("tau_true", std::move(c.tau_true));
  log.AddColumn("theta_true", std::move(c.theta_true));
  log.set_sampling(options.sampling);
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
