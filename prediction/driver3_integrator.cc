// Closed loop #3 in space, with time-domain segments at stops; see driver3_integrator.h.
#include "prediction/driver3_integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "models/launch.h"
#include "prediction/number_text.h"

namespace longhaul::prediction {

using internal::NumberText;

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kStallTime = 120.0;  // [s] at rest off a stop: stalled (the plant's rule)
// Back to space once v ≥ this × v_switch: a hysteresis, so that the approach to a stop (where the
// space step and the time steps predict slightly different speeds) does not alternate.
constexpr double kResumeFactor = 1.5;

}  // namespace

// One run of Driver3Integrator::Predict: the continuous state (s, v, I, t), the discrete states
// and the rows written so far.
class Driver3Run {
 public:
  Driver3Run(Driver3Integrator& owner, const RoadPlan& plan, const Driver3Loop& loop,
             Prediction* out, Driver3Trace* trace)
      : options_(owner.options_),
        drops_(owner.drops_),
        stops_(owner.stops_),
        time_steps_total_(owner.time_steps_),
        plan_(plan),
        loop_(loop),
        truck_(loop.truck),
        d_(loop.driver),
        powertrain_(loop.has_powertrain ? &loop.powertrain : nullptr),
        out_(out),
        trace_(trace),
        n_(plan.steps()),
        ds_(plan.ds) {}

  const PredictionSummary& Run(const InitialState& initial);

 private:
  enum class Next { kSpace, kDone, kFailed };

  void BuildDrops();
  // (D1), or (B3) with the deceleration table: v_brake before the limit v_c at s_c.
  double BrakeCurve(double v_c, double s_c, double here) const;
  void Preview(double here);
  bool DecisionDue(double t) const {
    return powertrain_ != nullptr && !(options_.fixed_gear && clutch_ == models::Clutch::kClosed) &&
           !(t < interruption_end_) && !(t < last_decision_ + options_.decision_period);
  }
  // The gear and clutch decision at time t and speed v; `now` is the driver's output in the
  // state before it (valid if the function returns true and nothing changed: *changed false).
  bool Decide(double t, double v, double integral, models::Driver3Output<double>* now,
              bool* changed);
  // The inputs of the step from time t at speed v.
  void SetDiscreteInputs(double t, double step_time, double v);
  bool StopAhead(double until) const {
    return next_stop_ < plan_.stops.size() && plan_.stops[next_stop_].s <= until;
  }
  // Row k from (v, I, t, p, τ, F_b) and the current discrete inputs.
  void Row(std::size_t k, double v, double integral, double t, double p, double tau,
           double brake_force);
  void TraceRow(std::size_t k, double brake_power);
  Next SpaceSteps();
  Next TimeSegment();
  void Arrive(double t);
  void CrossRows(double limit, double s_b, double v_b, double i_b, double t_b,
                 const models::Driver3Output<double>& drive);
  void ArriveAfter(double s_b, double v_b, double i_b, double t_b);
  const PredictionSummary& Fail(PredictionStatus status, double position, std::size_t rows,
                                std::string message);
  const PredictionSummary& Finish();

  const Driver3Options& options_;
  std::vector<Driver3Integrator::Drop>& drops_;
  std::vector<Driver3Stop>& stops_;
  std::size_t& time_steps_total_;
  const RoadPlan& plan_;
  const Driver3Loop& loop_;
  const models::TruckParams& truck_;
  const models::Driver3Params& d_;
  const models::PowertrainParams* powertrain_;
  Prediction* out_;
  Driver3Trace* trace_;
  const std::size_t n_;
  const double ds_;
  double v_switch_ = 0.0;

  // The state at grid point i_ (space) or at s_ between points (time).
  std::size_t i_ = 0;
  std::size_t row_ = 0;  // in a time segment: the last grid point written
  bool row0_written_ = false;
  double s_ = 0.0, v_ = 0.0, integral_ = 0.0, t_ = 0.0;
  double v_set_ = 0.0;
  // Discrete states.
  int gear_ = 0;
  models::Clutch clutch_ = models::Clutch::kClosed;
  double interruption_end_ = -kInfinity;
  double last_shift_ = -kInfinity, last_upshift_ = -kInfinity, last_downshift_ = -kInfinity;
  double previous_v_ = 0.0;  // at the previous decision
  double last_decision_ = -kInfinity;
  std::size_t next_drop_ = 0;
  std::size_t next_stop_ = 0;
  bool standing_ = false;
  double stand_end_ = 0.0;
  models::Driver3Inputs<double> in_;
  std::size_t evaluations_ = 0;
  std::size_t shifts_ = 0;
  std::size_t time_steps_ = 0;
};

void Driver3Run::BuildDrops() {
  // The lower limits ahead: points where the set speed falls (a stop's 0 at the end of a cut
  // plan keeps the previous limit), and the stops (a limit of 0 at their position).
  drops_.clear();
  double previous = plan_.vlim[0];
  for (std::size_t j = 1; j <= n_; ++j) {
    const double v_set = plan_.vlim[j] > 0.0 ? plan_.vlim[j] : previous;
    if (plan_.vlim[j] > 0.0 && v_set < previous) drops_.push_back({plan_.s[j], v_set});
    previous = v_set;
  }
  if (!plan_.stops.empty()) {
    for (const PlanStop& stop : plan_.stops) drops_.push_back({stop.s, 0.0});
    std::sort(drops_.begin(), drops_.end(),
              [](const Driver3Integrator::Drop& a, const Driver3Integrator::Drop& b) {
                return a.s < b.s;
              });
  }
}

double Driver3Run::BrakeCurve(double v_c, double s_c, double here) const {
  if (loop_.braking == nullptr) return models::PreviewCurve(v_c, s_c, here, d_.brake_deceleration);
  const models::BrakingDistance& distance = *loop_.braking;
  return distance.Inverse(distance(v_c) + d_.brake_deceleration * (s_c - here));  // (B3)
}

void Driver3Run::Preview(double here) {
  while (next_drop_ < drops_.size() && drops_[next_drop_].s <= here) ++next_drop_;
  in_.v_coast = kInfinity;
  in_.v_brake = kInfinity;
  if (d_.preview_distance > 0.0) {
    for (std::size_t k = next_drop_; k < drops_.size() && drops_[k].s - here <= d_.preview_distance;
         ++k) {
      in_.v_coast = std::min(
          in_.v_coast, models::PreviewCurve(drops_[k].v, drops_[k].s, here, d_.coast_deceleration));
      in_.v_brake = std::min(in_.v_brake, BrakeCurve(drops_[k].v, drops_[k].s, here));
    }
  }
  // The next stop is always braked for (as the plant's braking curve ends at it), previewed or
  // not.
  if (next_stop_ < plan_.stops.size() && plan_.stops[next_stop_].s > here) {
    in_.v_brake = std::min(in_.v_brake, BrakeCurve(0.0, plan_.stops[next_stop_].s, here));
  }
  in_.brake_scale = loop_.deceleration_speed.empty() || !std::isfinite(in_.v_brake)
                        ? 1.0
                        : models::InterpolateTable(loop_.deceleration_speed,
                                                   loop_.deceleration_shape, in_.v_brake);
}

bool Driver3Run::Decide(double t, double v, double integral, models::Driver3Output<double>* now,
                        bool* changed) {
  *changed = false;
  if (!DecisionDue(t)) return false;
  last_decision_ = t;
  in_.gear = gear_;
  in_.clutch = clutch_;
  in_.interrupted = 0.0;
  in_.launch_speed = loop_.shift.launch_speed;
  in_.acceleration_scale = loop_.AccelerationScale(v);
  *now = models::EvaluateDriver3(truck_, powertrain_, d_, in_, v, integral);
  ++evaluations_;
  double wish = now->power;
  if (d_.acceleration_limit > 0.0) {
    wish = std::min(
        wish, v * (now->mass * (d_.acceleration_limit * in_.acceleration_scale) + now->resistance));
  }
  const bool braking = now->brake_force > 0.0;
  // At rest the wish's power is 0 whatever the PI asks: its sign is the PI's.
  const bool wants_traction =
      !now->coasting && !braking && (v > 0.0 ? wish > 0.0 : now->power > 0.0);
  const double r = truck_.r_wheel;
  const auto torque = [&](double power) {
    if (v > 0.0) return power * r / v;
    return power > 0.0 ? kInfinity : power < 0.0 ? -kInfinity : 0.0;
  };
  const bool decelerating = v < previous_v_;
  previous_v_ = v;
  const models::ShiftRules& rules = loop_.shift;
  const models::Clutch clutch = clutch_;
  const int gear = gear_;
  if (clutch_ == models::Clutch::kClosed) {
    models::ShiftSituation<double> situation;
    situation.gear = gear_;
    situation.v = v;
    situation.wheel = v > 0.0 ? (now->coasting || braking ? now->low : wish) * r / v : 0.0;
    situation.resistance = now->resistance;
    situation.since_shift = t - last_shift_;
    situation.since_upshift = t - last_upshift_;
    situation.since_downshift = t - last_downshift_;
    situation.decelerating = decelerating;
    situation.braking = braking;
    situation.wants_traction = wants_traction;
    const models::ShiftDecision decision =
        models::DecideShift(truck_, *powertrain_, rules, situation);
    if (decision.action == models::ShiftAction::kShift && decision.gear != gear_) {
      (decision.gear > gear_ ? last_upshift_ : last_downshift_) = t;
      last_shift_ = t;
      gear_ = decision.gear;
      interruption_end_ = t + rules.traction_interruption;
      ++shifts_;
      *changed = true;
    } else if (decision.action == models::ShiftAction::kNeutral) {
      clutch_ = models::Clutch::kOpen;
      gear_ = 0;
    } else if (decision.action == models::ShiftAction::kLaunch) {
      gear_ = models::StartingGear(truck_, *powertrain_, rules, in_.theta);
      clutch_ = models::Clutch::kSlipping;
      last_shift_ = last_upshift_ = t;
    }
  } else {
    const models::ClutchDecision decision =
        clutch_ == models::Clutch::kOpen
            ? models::DecideOpenClutch(truck_, *powertrain_, rules, gear_, v, in_.theta,
                                       torque(wish), now->coasting, wants_traction)
            : models::DecideSlippingClutch(truck_, *powertrain_, rules, gear_, v, wants_traction);
    clutch_ = decision.clutch;
    gear_ = decision.gear;
    if (decision.started) last_shift_ = last_upshift_ = t;
  }
  *changed = *changed || clutch_ != clutch || gear_ != gear;
  return true;
}

void Driver3Run::SetDiscreteInputs(double t, double step_time, double v) {
  in_.acceleration_scale = loop_.AccelerationScale(v);
  in_.gear = powertrain_ != nullptr ? gear_ : 0;
  in_.clutch = powertrain_ != nullptr ? clutch_ : models::Clutch::kClosed;
  in_.launch_speed = loop_.shift.launch_speed;
  in_.interrupted =
      powertrain_ != nullptr ? std::clamp((interruption_end_ - t) / step_time, 0.0, 1.0) : 0.0;
}

void Driver3Run::TraceRow(std::size_t k, double brake_power) {
  if (trace_ == nullptr) return;
  const bool open = in_.clutch == models::Clutch::kOpen || in_.interrupted >= 1.0;
  trace_->gear[k] = open ? 0.0 : static_cast<double>(in_.gear);
  trace_->interrupted[k] = in_.interrupted;
  trace_->brake_power[k] = brake_power;
}

void Driver3Run::Row(std::size_t k, double v, double integral, double t, double p, double tau,
                     double brake_force) {
  out_->s[k] = plan_.s[k];
  out_->v[k] = v;
  out_->I[k] = integral;
  out_->t[k] = t;
  out_->p[k] = p;
  out_->tau[k] = tau;
  TraceRow(k, brake_force * v);
}

const PredictionSummary& Driver3Run::Fail(PredictionStatus status, double position,
                                          std::size_t rows, std::string message) {
  out_->summary.evaluations = evaluations_;
  out_->Resize(rows);
  if (trace_ != nullptr) {
    trace_->gear.resize(rows);
    trace_->interrupted.resize(rows);
    trace_->brake_power.resize(rows);
    trace_->shifts = shifts_;
  }
  time_steps_total_ = time_steps_;
  out_->summary.status = status;
  out_->summary.stop_position = position;
  out_->summary.message = std::move(message);
  return out_->summary;
}

const PredictionSummary& Driver3Run::Finish() {
  out_->summary.steps = n_;
  out_->summary.evaluations = evaluations_;
  out_->summary.mode_switches = shifts_;
  if (trace_ != nullptr) {
    trace_->shifts = shifts_;
  }
  time_steps_total_ = time_steps_;
  return out_->summary;
}

// The space-domain steps from grid point i_ (the thesis form, Function 1), until the plan's end
// (kDone) or a point from which a stop needs the time domain (kSpace is not returned).
Driver3Run::Next Driver3Run::SpaceSteps() {
  double* const s = out_->s.data();
  double* const t = out_->t.data();
  double* const v = out_->v.data();
  double* const tau = out_->tau.data();
  double* const p = out_->p.data();
  double* const I = out_->I.data();
  models::SpaceLoopState<double> y(v_, integral_, t_);
  models::Driver3Output<double> drive{};
  for (std::size_t i = i_; i <= n_; ++i) {
    const double here = plan_.s[i];
    v_set_ = plan_.vlim[i] > 0.0 ? plan_.vlim[i] : v_set_;
    Preview(here);
    in_.v_set = v_set_;
    in_.theta = i < n_ ? plan_.theta[i] : plan_.theta.empty() ? 0.0 : plan_.theta[n_ - 1];
    const double speed = y(0);
    const double step_time = ds_ / speed;
    // A stop within the next step, or a slipping clutch: the time domain from here.
    if (i < n_ &&
        (StopAhead(plan_.s[i + 1] + kCutTolerance * ds_) || clutch_ == models::Clutch::kSlipping)) {
      i_ = i;
      v_ = y(0), integral_ = y(1), t_ = y(2);
      row0_written_ = row0_written_ || i > 0;
      return TimeSegment();
    }
    // The decision; `now` is also the step's evaluation if nothing changes.
    models::Driver3Output<double> now{};
    bool changed = false;
    const bool evaluated = Decide(y(2), speed, y(1), &now, &changed) && !changed;
    SetDiscreteInputs(y(2), step_time, speed);
    if (i == n_) {
      // The last row: the power of the final state.
      drive = models::EvaluateDriver3(truck_, powertrain_, d_, in_, speed, y(1));
      ++evaluations_;
      p[n_] = n_ == 0 ? drive.wheel_power : p[n_];
      if (n_ == 0) tau[0] = drive.wheel_power * truck_.r_wheel / speed;
      TraceRow(n_, drive.brake_power);
      break;
    }
    models::SpaceLoopState<double> rate;
    if (evaluated && in_.interrupted == 0.0) {
      drive = now;  // the same inputs as the decision's evaluation
      rate = models::Driver3SpaceRate(drive, speed);
    } else {
      rate = models::Driver3SpaceDynamics(truck_, powertrain_, d_, in_, y, &drive);
      ++evaluations_;
    }
    const models::SpaceLoopState<double> next = y + ds_ * rate;
    if (std::isfinite(next(0)) && next(0) < v_switch_ && StopAhead(kInfinity)) {
      // Slowing for a stop: the step is taken in time instead.
      TraceRow(i, drive.brake_power);
      i_ = i;
      v_ = y(0), integral_ = y(1), t_ = y(2);
      row0_written_ = row0_written_ || i > 0;
      if (i == 0) {
        out_->p[0] = drive.wheel_power;
        out_->tau[0] = drive.wheel_power * truck_.r_wheel / speed;
        row0_written_ = true;
      }
      return TimeSegment();
    }
    if (i == 0) {
      p[0] = drive.wheel_power;
      tau[0] = drive.wheel_power * truck_.r_wheel / speed;
    }
    TraceRow(i, drive.brake_power);
    y = next;
    if (!std::isfinite(y(0)) || !std::isfinite(y(1))) {
      out_->summary.steps = i + 1;
      Fail(PredictionStatus::kNonFinite, plan_.s[i + 1], i + 1,
           "the state became non-finite at s = " + NumberText(plan_.s[i + 1]) + " m");
      return Next::kFailed;
    }
    if (!(y(0) >= options_.speed_floor)) {
      out_->summary.steps = i + 1;
      Fail(PredictionStatus::kSpeedBelowFloor, plan_.s[i + 1], i + 1,
           "the predicted speed fell to " + NumberText(y(0)) + " m/s, below the floor " +
               NumberText(options_.speed_floor) + " m/s, at s = " + NumberText(plan_.s[i + 1]) +
               " m; the prediction stops at " + NumberText(plan_.s[i]) + " m");
      return Next::kFailed;
    }
    s[i + 1] = plan_.s[i + 1];
    v[i + 1] = y(0);
    I[i + 1] = y(1);
    t[i + 1] = y(2);
    p[i + 1] = drive.wheel_power;
    tau[i + 1] = drive.wheel_power * truck_.r_wheel / y(0);
  }
  return Next::kDone;
}

void Driver3Run::Arrive(double t) {
  const PlanStop& stop = plan_.stops[next_stop_];
  s_ = stop.s;
  v_ = 0.0;
  integral_ = 0.0;
  t_ = t;
  standing_ = true;
  stand_end_ = t + stop.time;
  clutch_ = models::Clutch::kOpen;
  gear_ = 0;
  interruption_end_ = -kInfinity;
  stops_.push_back({stop.s, t, stand_end_, false});
}

// Rows row_+1.. whose grid points lie at or before `limit`, interpolated linearly between the
// time step's ends (s_, v_, I, t) and (s_b, v_b, i_b, t_b), with the step's wheel force.
void Driver3Run::CrossRows(double limit, double s_b, double v_b, double i_b, double t_b,
                           const models::Driver3Output<double>& drive) {
  const double wheel_force = drive.traction_force - drive.brake_force;
  while (row_ < n_ && plan_.s[row_ + 1] <= limit) {
    ++row_;
    const double f = s_b > s_ ? std::clamp((plan_.s[row_] - s_) / (s_b - s_), 0.0, 1.0) : 1.0;
    const double v = v_ + f * (v_b - v_);
    Row(row_, v, integral_ + f * (i_b - integral_), t_ + f * (t_b - t_), wheel_force * v,
        wheel_force * truck_.r_wheel, drive.brake_force);
  }
}

// (B2) at the end of a time step (s_b, v_b, i_b, t_b) before the stop: the rest at constant
// deceleration (rows on its way), the stop's row, and the stand.
void Driver3Run::ArriveAfter(double s_b, double v_b, double i_b, double t_b) {
  const double c = plan_.stops[next_stop_].s;
  const double left = c - s_b;
  const double arrival = left > 0.0 ? t_b + 2.0 * left / std::max(v_b, models::kStopSpeed) : t_b;
  while (row_ < n_ && plan_.s[row_ + 1] < c - kCutTolerance * ds_) {
    // Grid points the constant deceleration passes (at most d_stop = 3 m of them):
    // v = v_b √(1 − f), t = t_b + (arrival − t_b)(1 − √(1 − f)), f the share of the rest.
    ++row_;
    const double root = std::sqrt(std::max(0.0, 1.0 - (plan_.s[row_] - s_b) / left));
    Row(row_, v_b * root, i_b, t_b + (arrival - t_b) * (1.0 - root), 0.0, 0.0, 0.0);
  }
  Arrive(arrival);
  if (row_ < n_ && plan_.s[row_ + 1] <= c + kCutTolerance * ds_) {
    ++row_;
    Row(row_, 0.0, 0.0, arrival, 0.0, 0.0, 0.0);
  }
}

// The time-domain segment from the state (s_, v_, I, t) at grid point i_ (row i_ written but
// for its p and τ at the start of a prediction): (D7) by forward Euler until the plan's end or a
// grid point where the space domain takes over again (then i_ and the state are that point's).
Driver3Run::Next Driver3Run::TimeSegment() {
  const double h = options_.time_step;
  row_ = i_;
  s_ = plan_.s[i_];
  double rest = 0.0;  // time at rest off a stop [s]
  // A cap on the segment's simulated time: ten minutes, 4 s per metre of the plan and the stops'
  // times: past it the truck does not get anywhere.
  double cap = 600.0 + 4.0 * (plan_.end() - plan_.s0);
  for (const PlanStop& stop : plan_.stops) cap += stop.time;
  const double started = t_;
  bool first = true;
  models::Driver3Output<double> drive{};
  while (true) {
    if (standing_) {
      t_ = stand_end_;
      standing_ = false;
      stops_.back().launched = true;
      ++next_stop_;
      previous_v_ = 0.0;
    }
    v_set_ = plan_.vlim[row_] > 0.0 ? plan_.vlim[row_] : v_set_;
    Preview(s_);
    in_.v_set = v_set_;
    in_.theta = row_ < n_ ? plan_.theta[row_] : plan_.theta.empty() ? 0.0 : plan_.theta[n_ - 1];
    models::Driver3Output<double> now{};
    bool changed = false;
    const bool evaluated = Decide(t_, v_, integral_, &now, &changed) && !changed;
    SetDiscreteInputs(t_, h, v_);
    if (evaluated && in_.interrupted == 0.0) {
      drive = now;  // the decision's evaluation had the same inputs
    } else {
      drive = models::EvaluateDriver3(truck_, powertrain_, d_, in_, v_, integral_);
      ++evaluations_;
    }
    ++time_steps_;
    if (first) {  // the gear of step i_, and row 0's power at the start of a prediction
      first = false;
      TraceRow(i_, drive.brake_force * v_);
      if (i_ == 0 && !row0_written_) {
        const double force = drive.traction_force - drive.brake_force;
        out_->p[0] = force * v_;
        out_->tau[0] = force * truck_.r_wheel;
      }
    }
    const models::SpaceLoopState<double> rate = models::Driver3TimeRate(drive, v_);
    double s_b = s_ + h * rate(0);
    double v_b = std::max(0.0, v_ + h * rate(1));
    double i_b = integral_ + h * rate(2);
    double t_b = t_ + h;
    if (!std::isfinite(v_b) || !std::isfinite(i_b)) {
      Fail(PredictionStatus::kNonFinite, s_, row_ + 1,
           "the state became non-finite at s = " + NumberText(s_) + " m");
      return Next::kFailed;
    }
    // (B2): the stop reached within this step, on passing it (the crossing interpolated) or
    // slow and close before it.
    if (next_stop_ < plan_.stops.size()) {
      const double c = plan_.stops[next_stop_].s;
      const bool passes = s_b >= c;
      if (passes || models::ReachesStop(v_b, s_b, c)) {
        if (passes) {
          const double f = s_b > s_ ? (c - s_) / (s_b - s_) : 1.0;
          t_b = t_ + f * h;
          v_b = v_ + f * (v_b - v_);
          i_b = integral_ + f * (i_b - integral_);
          s_b = c;
        }
        CrossRows(std::min(s_b, c - kCutTolerance * ds_), s_b, v_b, i_b, t_b, drive);
        ArriveAfter(s_b, v_b, i_b, t_b);
        if (row_ == n_) return Next::kDone;
        continue;
      }
    }
    const std::size_t before = row_;
    CrossRows(s_b + kCutTolerance * ds_, s_b, v_b, i_b, t_b, drive);
    s_ = s_b;
    v_ = v_b;
    integral_ = i_b;
    t_ = t_b;
    if (row_ == n_) return Next::kDone;
    // Back to space at the grid point just crossed, once fast enough again (with a hysteresis
    // of 1.5 so that the approach to a stop does not alternate between the two).
    if (row_ > before && out_->v[row_] >= kResumeFactor * v_switch_ &&
        clutch_ != models::Clutch::kSlipping &&
        !StopAhead(plan_.s[row_] + ds_ * (1.0 + kCutTolerance))) {
      i_ = row_;
      v_ = out_->v[row_];
      integral_ = out_->I[row_];
      t_ = out_->t[row_];
      return Next::kSpace;
    }
    rest = v_ > 0.0 ? 0.0 : rest + h;
    if (rest > kStallTime || t_ - started > cap) {
      Fail(PredictionStatus::kSpeedBelowFloor, s_, row_ + 1,
           "the predicted truck stalled at s = " + NumberText(s_) + " m, at rest off a stop for " +
               NumberText(rest) + " s (the gradient or the mass is too much for its powertrain)");
      return Next::kFailed;
    }
  }
}

const PredictionSummary& Driver3Run::Run(const InitialState& initial) {
  v_switch_ = std::max(options_.speed_floor, ds_ / options_.switch_step_time);
  BuildDrops();
  out_->Resize(n_ + 1);
  if (trace_ != nullptr) {
    trace_->gear.resize(n_ + 1);
    trace_->interrupted.resize(n_ + 1);
    trace_->brake_power.resize(n_ + 1);
  }
  stops_.clear();
  v_ = initial.v;
  integral_ = initial.I;
  t_ = initial.t;
  v_set_ = plan_.vlim[0] > 0.0 ? plan_.vlim[0] : initial.v;
  previous_v_ = initial.v;
  gear_ = options_.gear;
  in_.theta = plan_.theta.empty() ? 0.0 : plan_.theta[0];
  const bool at_stop =
      !plan_.stops.empty() && plan_.stops.front().s <= plan_.s0 + kCutTolerance * ds_;
  const bool from_rest = powertrain_ != nullptr && !(initial.v > 0.0);
  if (powertrain_ != nullptr && gear_ == 0 && !at_stop && !from_rest) {
    const double wish = d_.Kp * (v_set_ - initial.v) + initial.I;
    gear_ = models::EngageGear(truck_, *powertrain_, loop_.shift, initial.v,
                               wish * truck_.r_wheel / initial.v);
    if (gear_ == 0) gear_ = 1;
  }
  out_->s[0] = plan_.s[0];
  out_->v[0] = initial.v;
  out_->I[0] = initial.I;
  out_->t[0] = initial.t;
  i_ = 0;
  Next next = Next::kSpace;
  if (at_stop) {
    Arrive(initial.t);
    in_.clutch = models::Clutch::kOpen;
    in_.interrupted = 0.0;
    Row(0, 0.0, 0.0, initial.t, 0.0, 0.0, 0.0);
    row0_written_ = true;
    next = n_ == 0 ? Next::kDone : TimeSegment();
  } else if (from_rest || (initial.v < v_switch_ && StopAhead(kInfinity))) {
    if (from_rest && gear_ == 0) clutch_ = models::Clutch::kOpen;
    if (from_rest && gear_ > 0) clutch_ = models::Clutch::kSlipping;
    next = n_ == 0 ? Next::kDone : TimeSegment();
  }
  while (next == Next::kSpace) next = SpaceSteps();
  if (next == Next::kFailed) return out_->summary;
  return Finish();
}

void Driver3Loop::SetDecelerationTable(const std::vector<double>& speed,
                                       const std::vector<double>& shape) {
  deceleration_speed = speed;
  deceleration_shape = shape;
  braking.reset();
  if (!speed.empty() && speed.size() == shape.size()) {
    braking = std::make_shared<const models::BrakingDistance>(speed, shape);
  }
}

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
  for (const auto& [name, speed, shape] :
       {std::tuple<const char*, const std::vector<double>*, const std::vector<double>*>{
            "acceleration", &acceleration_speed, &acceleration_shape},
        {"deceleration", &deceleration_speed, &deceleration_shape}}) {
    bool ok = speed->size() == shape->size();
    for (std::size_t k = 0; ok && k < speed->size(); ++k) {
      ok = std::isfinite((*speed)[k]) && (*shape)[k] > 0.0 && std::isfinite((*shape)[k]) &&
           (k == 0 || (*speed)[k] > (*speed)[k - 1]);
    }
    if (!ok) {
      if (why != nullptr) {
        *why = std::string("the ") + name +
               " table needs as many values as speeds, increasing finite speeds and finite "
               "values > 0";
      }
      return false;
    }
  }
  if (!deceleration_speed.empty() && braking == nullptr) {
    if (why != nullptr) *why = "the deceleration table is set without SetDecelerationTable";
    return false;
  }
  if (has_powertrain &&
      !(shift.traction_interruption >= 0.0 && std::isfinite(shift.traction_interruption))) {
    if (why != nullptr) *why = "the traction interruption must be finite and not negative";
    return false;
  }
  return true;
}

namespace {

const PredictionSummary& Refuse(PredictionStatus status, double position, std::string message,
                                Prediction* out, Driver3Trace* trace) {
  out->Resize(0);
  if (trace != nullptr) {
    trace->gear.clear();
    trace->interrupted.clear();
    trace->brake_power.clear();
  }
  out->summary.status = status;
  out->summary.stop_position = position;
  out->summary.message = std::move(message);
  return out->summary;
}

}  // namespace

const PredictionSummary& Driver3Integrator::Predict(const RoadPlan& plan, const Driver3Loop& loop,
                                                    const InitialState& initial, Prediction* out,
                                                    Driver3Trace* trace) {
  out->summary = PredictionSummary{};
  if (trace != nullptr) trace->shifts = 0;
  stops_.clear();
  time_steps_ = 0;
  std::string why;
  if (!loop.IsValid(&why)) return Refuse(PredictionStatus::kInvalidInput, plan.s0, why, out, trace);
  if (!(options_.decision_period >= 0.0 && options_.decision_period <= 10.0)) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0,
                  "the decision period must be between 0 and 10 s", out, trace);
  }
  if (!(options_.time_step >= 1e-3 && options_.time_step <= 0.5)) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0,
                  "the time step must be between 0.001 and 0.5 s", out, trace);
  }
  if (!(options_.switch_step_time >= 0.01 && options_.switch_step_time <= 10.0)) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0,
                  "the switch step time must be between 0.01 and 10 s", out, trace);
  }
  if (!(options_.speed_floor > 0.0) || !std::isfinite(options_.speed_floor)) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0,
                  "the speed floor " + NumberText(options_.speed_floor) + " m/s must be positive",
                  out, trace);
  }
  const int gear_count = loop.has_powertrain ? loop.powertrain.gear_count() : 0;
  if (options_.gear < 0 || options_.gear > gear_count) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0,
                  "the start gear " + std::to_string(options_.gear) + " is not between 1 and " +
                      std::to_string(gear_count) + " (0: the shift strategy's choice)",
                  out, trace);
  }
  if (plan.s.empty()) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0, "the road plan is empty", out, trace);
  }
  if (!plan.stops.empty() && !loop.has_powertrain && !(loop.driver.acceleration_limit > 0.0)) {
    return Refuse(PredictionStatus::kInvalidInput, plan.s0,
                  "closed loop #3 without a powertrain needs an acceleration limit > 0 to launch "
                  "from the stop at " +
                      NumberText(plan.stops.front().s) + " m",
                  out, trace);
  }
  if (!std::isfinite(initial.v) || !std::isfinite(initial.I) || !std::isfinite(initial.t)) {
    return Refuse(PredictionStatus::kNonFinite, plan.s0, "the initial state is not finite", out,
                  trace);
  }
  const bool at_stop =
      !plan.stops.empty() && plan.stops.front().s <= plan.s0 + kCutTolerance * plan.ds;
  const bool stop_ahead = !plan.stops.empty();
  if (!at_stop && !(initial.v >= options_.speed_floor) &&
      !(stop_ahead && initial.v >= 0.0 && (loop.has_powertrain || initial.v > 0.0))) {
    return Refuse(PredictionStatus::kSpeedBelowFloor, plan.s0,
                  "the initial speed " + NumberText(initial.v) + " m/s is below the speed floor " +
                      NumberText(options_.speed_floor) + " m/s",
                  out, trace);
  }
  Driver3Run run(*this, plan, loop, out, trace);
  return run.Run(initial);
}

}  // namespace longhaul::prediction
