// Function 1 of the thesis; see thesis_integrator.h for the recursion.
#include "prediction/thesis_integrator.h"

#include <cmath>
#include <cstdio>

#include "models/integrators.h"
#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using internal::NumberText;

const PredictionSummary& Stop(PredictionStatus status, double position, std::size_t rows,
                              std::string message, Prediction* out) {
  out->Resize(rows);
  out->summary.status = status;
  out->summary.stop_position = position;
  out->summary.message = std::move(message);
  return out->summary;
}

}  // namespace

bool ThesisIntegratorOptions::IsValid(std::string* why) const {
  if (!(speed_floor > 0.0) || !std::isfinite(speed_floor)) {
    if (why != nullptr)
      *why = "the speed floor " + NumberText(speed_floor) + " m/s must be positive";
    return false;
  }
  return true;
}

const PredictionSummary& PredictThesisForm(const RoadPlan& plan, const ClosedLoop& loop,
                                           const InitialState& initial, Prediction* out,
                                           const ThesisIntegratorOptions& options) {
  out->summary = PredictionSummary{};
  std::string why;
  if (!loop.IsValid(&why) || !options.IsValid(&why)) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0, why, out);
  }
  if (plan.s.empty()) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0, "the road plan is empty", out);
  }
  if (!std::isfinite(initial.v) || !std::isfinite(initial.I) || !std::isfinite(initial.t)) {
    return Stop(PredictionStatus::kNonFinite, plan.s0, 0, "the initial state is not finite", out);
  }
  if (!(initial.v >= options.speed_floor)) {
    return Stop(PredictionStatus::kSpeedBelowFloor, plan.s0, 0,
                "the initial speed " + NumberText(initial.v) + " m/s is below the speed floor " +
                    NumberText(options.speed_floor) + " m/s",
                out);
  }

  const std::size_t n = plan.steps();
  out->Resize(n + 1);
  const models::TruckParams& truck = loop.truck;
  const models::DriverParams& driver = loop.driver;
  const double ds = plan.ds;
  double* const s = out->s.data();
  double* const t = out->t.data();
  double* const v = out->v.data();
  double* const tau = out->tau.data();
  double* const p = out->p.data();
  double* const I = out->I.data();

  models::SpaceLoopState<double> y(initial.v, initial.I, initial.t);
  s[0] = plan.s[0];
  v[0] = initial.v;
  I[0] = initial.I;
  t[0] = initial.t;
  for (std::size_t i = 0; i < n; ++i) {
    const double v_limit = plan.vlim[i];
    const double theta = plan.theta[i];
    // Lines 5-15: error, control law (5.5)/(5.8), saturation (5.4)/(5.7).
    const models::DriverOutput<double> drive =
        models::EvaluateDriver(driver, loop.model, options.saturation, v_limit - y(0), y(1));
    if (i == 0) {
      // Line 1: the initial torque from the first step's saturated power.
      p[0] = drive.saturated_power;
      tau[0] = drive.saturated_power * truck.r_wheel / y(0);
    }
    // Lines 17-21: the state equations (5.3)/(5.6) and one forward Euler step (2.5).
    y = models::EulerStep(
        [&](double, const models::SpaceLoopState<double>& x) {
          return models::ClosedLoopSpaceDynamics(truck, driver, loop.model, options.saturation, x,
                                                 v_limit, theta);
        },
        y, ds);
    if (!std::isfinite(y(0)) || !std::isfinite(y(1))) {
      out->summary.steps = i + 1;
      out->summary.evaluations = i + 1;
      return Stop(PredictionStatus::kNonFinite, plan.s[i + 1], i + 1,
                  "the state became non-finite at s = " + NumberText(plan.s[i + 1]) + " m", out);
    }
    if (!(y(0) >= options.speed_floor)) {
      out->summary.steps = i + 1;
      out->summary.evaluations = i + 1;
      return Stop(PredictionStatus::kSpeedBelowFloor, plan.s[i + 1], i + 1,
                  "the predicted speed fell to " + NumberText(y(0)) + " m/s, below the floor " +
                      NumberText(options.speed_floor) +
                      " m/s, at s = " + NumberText(plan.s[i + 1]) + " m; the prediction stops at " +
                      NumberText(plan.s[i]) + " m",
                  out);
    }
    // Line 22: p_{i+1} = psat_i, τ_{i+1} = psat_i r_wheel / v_{i+1}.
    s[i + 1] = plan.s[i + 1];
    v[i + 1] = y(0);
    I[i + 1] = y(1);
    t[i + 1] = y(2);
    p[i + 1] = drive.saturated_power;
    tau[i + 1] = drive.saturated_power * truck.r_wheel / y(0);
  }
  if (n == 0) {
    // No step: the power and torque of the initial state.
    const models::DriverOutput<double> drive =
        models::EvaluateDriver(driver, loop.model, options.saturation, plan.vlim[0] - y(0), y(1));
    p[0] = drive.saturated_power;
    tau[0] = drive.saturated_power * truck.r_wheel / y(0);
  }
  out->summary.steps = n;
  out->summary.evaluations = n;
  return out->summary;
}

}  // namespace longhaul::prediction
