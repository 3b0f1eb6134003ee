// Closed loop #3 in space; see driver3_integrator.h.
#include "prediction/driver3_integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "models/integrators.h"
#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using internal::NumberText;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

const PredictionSummary& Stop(PredictionStatus status, double position, std::size_t rows,
                              std::string message, Prediction* out, Driver3Trace* trace) {
  out->Resize(rows);
  if (trace != nullptr) {
    trace->gear.resize(rows);
    trace->interrupted.resize(rows);
    trace->brake_power.resize(rows);
  }
  out->summary.status = status;
  out->summary.stop_position = position;
  out->summary.message = std::move(message);
  return out->summary;
}

}  // namespace

bool Driver3Loop::IsValid(std::string* why) const {
  ClosedLoop base;
  base.truck = truck;
  base.driver.Kp = driver.Kp;
  base.driver.Ki = driver.Ki;
  base.driver.Kb = driver.Kb;
  base.driver.pmax = driver.pmax;
  base.model = models::DriverModel::kModel2;
  if (!base.IsValid(why)) return false;
  if (!driver.IsValid(why)) return false;
  if (has_powertrain && powertrain.gears.empty()) {
    if (why != nullptr) *why = "the powertrain has no gears";
    return false;
  }
  if (has_powertrain &&
      !(shift.traction_interruption >= 0.0 && std::isfinite(shift.traction_interruption))) {
    if (why != nullptr) *why = "the traction interruption must be finite and not negative";
    return false;
  }
  return true;
}

const PredictionSummary& Driver3Integrator::Predict(const RoadPlan& plan, const Driver3Loop& loop,
                                                    const InitialState& initial, Prediction* out,
                                                    Driver3Trace* trace) {
  out->summary = PredictionSummary{};
  if (trace != nullptr) trace->shifts = 0;
  std::string why;
  if (!loop.IsValid(&why)) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0, why, out, trace);
  }
  if (!(options_.decision_period >= 0.0 && options_.decision_period <= 10.0)) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0,
                "the decision period must be between 0 and 10 s", out, trace);
  }
  if (!(options_.speed_floor > 0.0) || !std::isfinite(options_.speed_floor)) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0,
                "the speed floor " + NumberText(options_.speed_floor) + " m/s must be positive",
                out, trace);
  }
  const int gear_count = loop.has_powertrain ? loop.powertrain.gear_count() : 0;
  if (options_.gear < 0 || options_.gear > gear_count) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0,
                "the start gear " + std::to_string(options_.gear) + " is not between 1 and " +
                    std::to_string(gear_count) + " (0: the shift strategy's choice)",
                out, trace);
  }
  if (plan.s.empty()) {
    return Stop(PredictionStatus::kInvalidInput, plan.s0, 0, "the road plan is empty", out, trace);
  }
  if (!std::isfinite(initial.v) || !std::isfinite(initial.I) || !std::isfinite(initial.t)) {
    return Stop(PredictionStatus::kNonFinite, plan.s0, 0, "the initial state is not finite", out,
                trace);
  }
  if (!(initial.v >= options_.speed_floor)) {
    return Stop(PredictionStatus::kSpeedBelowFloor, plan.s0, 0,
                "the initial speed " + NumberText(initial.v) + " m/s is below the speed floor " +
                    NumberText(options_.speed_floor) + " m/s",
                out, trace);
  }

  const std::size_t n = plan.steps();
  out->Resize(n + 1);
  if (trace != nullptr) {
    trace->gear.resize(n + 1);
    trace->interrupted.resize(n + 1);
    trace->brake_power.resize(n + 1);
  }
  const models::TruckParams& truck = loop.truck;
  const models::Driver3Params& d = loop.driver;
  const models::PowertrainParams* powertrain = loop.has_powertrain ? &loop.powertrain : nullptr;
  const double ds = plan.ds;

  // The set speed of point i (a stop's 0 at the plan's end keeps the previous limit) and the
  // lower limits ahead: points where the set speed falls.
  const auto set_speed = [&plan](std::size_t i, double previous) {
    return plan.vlim[i] > 0.0 ? plan.vlim[i] : previous;
  };
  drops_.clear();
  {
    double previous = set_speed(0, plan.vlim[0]);
    for (std::size_t j = 1; j <= n; ++j) {
      const double v_set = set_speed(j, previous);
      if (plan.vlim[j] > 0.0 && v_set < previous) drops_.push_back({plan.s[j], v_set});
      previous = v_set;
    }
  }

  models::SpaceLoopState<double> y(initial.v, initial.I, initial.t);
  double v_set = set_speed(0, plan.vlim[0] > 0.0 ? plan.vlim[0] : initial.v);
  int gear = options_.gear;
  if (powertrain != nullptr && gear == 0) {
    const double wish = d.Kp * (v_set - initial.v) + initial.I;
    gear = models::EngageGear(truck, *powertrain, loop.shift, initial.v,
                              wish * truck.r_wheel / initial.v);
    if (gear == 0) gear = 1;
  }
  double interruption_end = -kInfinity;
  double last_shift = -kInfinity, last_upshift = -kInfinity, last_downshift = -kInfinity;
  double previous_v = initial.v;  // at the previous decision
  double last_decision = -kInfinity;
  std::size_t next_drop = 0;

  double* const s = out->s.data();
  double* const t = out->t.data();
  double* const v = out->v.data();
  double* const tau = out->tau.data();
  double* const p = out->p.data();
  double* const I = out->I.data();
  s[0] = plan.s[0];
  v[0] = initial.v;
  I[0] = initial.I;
  t[0] = initial.t;

  models::Driver3Inputs<double> in;
  models::Driver3Output<double> drive{};
  std::size_t evaluations = 0;
  std::size_t shifts = 0;
  for (std::size_t i = 0; i <= n; ++i) {
    const double here = plan.s[i];
    v_set = set_speed(i, v_set);
    // (D1): the preview of the lower limits ahead.
    while (next_drop < drops_.size() && drops_[next_drop].s <= here) ++next_drop;
    in.v_coast = kInfinity;
    in.v_brake = kInfinity;
    if (d.preview_distance > 0.0) {
      for (std::size_t k = next_drop; k < drops_.size() && drops_[k].s - here <= d.preview_distance;
           ++k) {
        in.v_coast = std::min(
            in.v_coast, models::PreviewCurve(drops_[k].v, drops_[k].s, here, d.coast_deceleration));
        in.v_brake = std::min(
            in.v_brake, models::PreviewCurve(drops_[k].v, drops_[k].s, here, d.brake_deceleration));
      }
    }
    in.v_set = v_set;
    in.theta = i < n ? plan.theta[i] : plan.theta.empty() ? 0.0 : plan.theta[n - 1];
    const double speed = y(0);
    const double step_time = ds / speed;
    // (S3) outside an interruption. `now` is also the step's evaluation if no shift starts.
    bool evaluated = false;
    models::Driver3Output<double> now{};
    if (powertrain != nullptr && !options_.fixed_gear && !(y(2) < interruption_end) &&
        !(y(2) < last_decision + options_.decision_period)) {
      last_decision = y(2);
      in.gear = gear;
      in.interrupted = 0.0;
      now = models::EvaluateDriver3(truck, powertrain, d, in, speed, y(1));
      evaluated = true;
      ++evaluations;
      double wish = now.power;
      if (d.acceleration_limit > 0.0) {
        wish = std::min(wish, speed * (now.mass * d.acceleration_limit + now.resistance));
      }
      const bool braking = now.brake_power > 0.0;
      models::ShiftSituation<double> situation;
      situation.gear = gear;
      situation.v = speed;
      situation.wheel = (now.coasting || braking ? now.low : wish) * truck.r_wheel / speed;
      situation.resistance = now.resistance;
      situation.since_shift = y(2) - last_shift;
      situation.since_upshift = y(2) - last_upshift;
      situation.since_downshift = y(2) - last_downshift;
      situation.decelerating = speed < previous_v;
      previous_v = speed;
      situation.braking = braking;
      situation.wants_traction = !now.coasting && !braking && wish > 0.0;
      const models::ShiftDecision decision =
          models::DecideShift(truck, *powertrain, loop.shift, situation);
      if (decision.action == models::ShiftAction::kShift && decision.gear != gear) {
        (decision.gear > gear ? last_upshift : last_downshift) = y(2);
        last_shift = y(2);
        gear = decision.gear;
        interruption_end = y(2) + loop.shift.traction_interruption;
        ++shifts;
        evaluated = false;  // the gear changed: evaluate anew
      }
    }
    in.gear = powertrain != nullptr ? gear : 0;
    in.interrupted =
        powertrain != nullptr ? std::clamp((interruption_end - y(2)) / step_time, 0.0, 1.0) : 0.0;
    if (i == n) {
      // The last row: the power of the final state.
      drive = models::EvaluateDriver3(truck, powertrain, d, in, speed, y(1));
      ++evaluations;
      p[n] = n == 0 ? drive.wheel_power : p[n];
      if (n == 0) tau[0] = drive.wheel_power * truck.r_wheel / speed;
      if (trace != nullptr) {
        trace->gear[n] = in.interrupted >= 1.0 ? 0.0 : static_cast<double>(in.gear);
        trace->interrupted[n] = in.interrupted;
        trace->brake_power[n] = drive.brake_power;
      }
      break;
    }
    models::SpaceLoopState<double> rate;
    if (evaluated && in.interrupted == 0.0) {
      drive = now;  // the same inputs as the shift decision's evaluation
      rate = models::Driver3SpaceRate(drive, speed);
    } else {
      rate = models::Driver3SpaceDynamics(truck, powertrain, d, in, y, &drive);
      ++evaluations;
    }
    if (i == 0) {
      p[0] = drive.wheel_power;
      tau[0] = drive.wheel_power * truck.r_wheel / speed;
    }
    if (trace != nullptr) {
      trace->gear[i] = in.interrupted >= 1.0 ? 0.0 : static_cast<double>(in.gear);
      trace->interrupted[i] = in.interrupted;
      trace->brake_power[i] = drive.brake_power;
    }
    y += ds * rate;
    if (!std::isfinite(y(0)) || !std::isfinite(y(1))) {
      out->summary.steps = i + 1;
      out->summary.evaluations = evaluations;
      return Stop(PredictionStatus::kNonFinite, plan.s[i + 1], i + 1,
                  "the state became non-finite at s = " + NumberText(plan.s[i + 1]) + " m", out,
                  trace);
    }
    if (!(y(0) >= options_.speed_floor)) {
      out->summary.steps = i + 1;
      out->summary.evaluations = evaluations;
      return Stop(PredictionStatus::kSpeedBelowFloor, plan.s[i + 1], i + 1,
                  "the predicted speed fell to " + NumberText(y(0)) + " m/s, below the floor " +
                      NumberText(options_.speed_floor) +
                      " m/s, at s = " + NumberText(plan.s[i + 1]) + " m; the prediction stops at " +
                      NumberText(plan.s[i]) + " m",
                  out, trace);
    }
    s[i + 1] = plan.s[i + 1];
    v[i + 1] = y(0);
    I[i + 1] = y(1);
    t[i + 1] = y(2);
    p[i + 1] = drive.wheel_power;
    tau[i + 1] = drive.wheel_power * truck.r_wheel / y(0);
  }
  out->summary.steps = n;
  out->summary.evaluations = evaluations;
  out->summary.mode_switches = shifts;
  if (trace != nullptr) trace->shifts = shifts;
  return out->summary;
}

}  // namespace longhaul::prediction
