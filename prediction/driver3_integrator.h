// Closed loop #3 (models/closed_loop3.h) integrated in space over the road plan, in the thesis's
// form (Function 1: forward Euler on the plan's grid), with the gear, the clutch and the shift's
// traction interruption as discrete states:
//
//   for i = 0..n−1:
//     the preview (D1) from the lower limits and the stops in (s_i, s_i + preview distance]
//       (a stop is a lower limit of 0 at its position)
//     outside an interruption, at most once per decision period (0.1 s, the plant's controller
//       period): with the clutch closed (S3) at (g, v_i, the driver's wish) may start a shift to
//       g', t_end = t_i + t_shift (the truck's traction interruption), open the clutch (too slow
//       for any gear without traction wanted) or launch; open or slipping, (L3)–(L4) of
//       models/launch.h engage a gear, start in the starting gear (L1) or close the clutch
//     φ_i = clamp((t_end − t_i)/(ds/v_i), 0, 1): the share of the step without traction, so
//       that Σ φ_i ds/v_i = t_shift (the interruption lasts the shift time, in distance v·t_shift)
//     y_{i+1} = y_i + ds·(D6)(y_i; g, φ_i)
//   rows as the thesis form: p_0 = p_wheel,0, p_{i+1} = p_wheel,i, τ_i = p_i r_wheel / v_i;
//   the trace's gear_i is the gear of step i (0 while the clutch is open or the whole step is
//   interrupted).
//
// Stops and launches (a plan built with StopRule::kThrough; docs/method.md, "Stops in closed
// loop #3"). dv/ds and dt/ds divide by v, which is 0 at a stop, so around a stop the integrator
// works in time: from the grid point where the next stop lies within the next step, or where a
// step would end below v_switch = max(speed floor, ds / T_switch) with a stop ahead, it steps
// (D7) by forward Euler with the time step h (0.1 s, the decision period), the decisions as above; the grid rows it
// crosses are interpolated linearly between the two time steps that bracket them (p = F_wheel v,
// τ = F_wheel r). It reaches the stop by (B2): on passing the stop's position (the crossing
// interpolated) or, slower than 0.3 m/s within 3 m before it, in the time of a constant
// deceleration over the rest, 2 d / max(v, 0.3 m/s); the stop's row is v = 0, p = τ = 0 at the
// arrival time. It stands the stop's time (an event: t jumps by the stop time, the clutch open,
// the integrator reset to 0 as the plant's), then launches by (L1)–(L4) and goes back to space at
// the first grid point where v ≥ v_switch with the clutch not slipping and no stop within the
// next step. The arrival and departure times are in Driver3Integrator::stops(). A start at a stop
// (within 1e-9 steps of s0) stands there for the stop's whole time first. Without a stop ahead
// the speed floor ends the prediction as before (kSpeedBelowFloor). A truck at rest off a stop
// for 120 s has stalled (kSpeedBelowFloor, with its position).
//
// Without a powertrain (Driver3Loop::has_powertrain false) the limit is ±p_max, no shifts; a
// launch then needs the acceleration limit (a_acc > 0), else a plan with a stop is refused.
// Non-finite states as PredictThesisForm. Allocation: none once `out`, the trace and the
// integrator's own buffer have grown to the horizon.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "models/closed_loop3.h"
#include "models/launch.h"
#include "models/powertrain.h"
#include "models/shift_strategy.h"
#include "prediction/prediction.h"
#include "prediction/road_plan.h"

namespace longhaul::prediction {

// The truck, its powertrain and shift rules (from the truck file) and the driver #3 parameters.
struct Driver3Loop {
  models::TruckParams truck;
  models::Driver3Params driver;
  bool has_powertrain = false;
  models::PowertrainParams powertrain;
  models::ShiftRules shift;
  // The shape of the acceleration limit over speed: a_acc(v) = a_acc · shape(v), linear between
  // the points and held beyond (the truck file's acceleration table over its last value, so that
  // a_acc is the limit at highway speeds). Empty: a constant a_acc.
  std::vector<double> acceleration_speed;  // [m/s], strictly increasing
  std::vector<double> acceleration_shape;  // [-], > 0
  // The braking curve's deceleration over speed, a_brake(v) = a_brake · shape(v) (the truck file's
  // deceleration table over its last value): the curve is then (B3) of models/launch.h,
  // v_brake = D⁻¹(D(v_c) + a_brake (s_c − s)) with D = ∫ u/shape(u) du (`braking`, shared by the
  // copies of the loop). Empty: (D1) with a constant a_brake.
  std::vector<double> deceleration_speed;  // [m/s], strictly increasing
  std::vector<double> deceleration_shape;  // [-], > 0
  std::shared_ptr<const models::BrakingDistance> braking;

  // Sets the deceleration table (and builds `braking`); empty vectors: none.
  void SetDecelerationTable(const std::vector<double>& speed, const std::vector<double>& shape);

  bool IsValid(std::string* why) const;
  // a_acc(v)/a_acc.
  double AccelerationScale(double v) const {
    return acceleration_speed.empty()
               ? 1.0
               : models::InterpolateTable(acceleration_speed, acceleration_shape, v);
  }
};

// A stop made by the prediction.
struct Driver3Stop {
  double position = 0.0;   // the stop's position [m]
  double arrival = 0.0;    // t when the truck came to rest there [s]
  double departure = 0.0;  // t when it launched: arrival + the stop's time [s]
  bool launched = false;   // false: the horizon ended at the stop (departure is then planned)
};

// Per-row extras of closed loop #3.
struct Driver3Trace {
  std::vector<double> gear;         // the gear of step i (0: clutch open or interrupted)
  std::vector<double> interrupted;  // φ_i
  std::vector<double> brake_power;  // F_b v of step i [W]
  std::size_t shifts = 0;
};

struct Driver3Options {
  double speed_floor = kDefaultSpeedFloor;  // [m/s] > 0
  int gear = 0;             // the gear at the start; 0: the shift strategy's choice (EngageGear)
  bool fixed_gear = false;  // true: no shifts, the start gear throughout
  // (S3) is decided at most once per this time [s], as the plant's controller decides once per
  // log step (PlantOptions::dt = 0.1 s); 0: at every grid step.
  double decision_period = 0.1;
  // Stops and launches (see above): the time step h [s] of the time-domain segments, 1e-3–0.5,
  // and T_switch [s], 0.01–10: near a stop a grid step slower than this goes to time.
  double time_step = 0.1;
  double switch_step_time = 0.5;
};

class Driver3Integrator {
 public:
  explicit Driver3Integrator(const Driver3Options& options = {}) : options_(options) {}

  // Integrates from `initial` over `plan` into `out` (and `trace` if not null).
  const PredictionSummary& Predict(const RoadPlan& plan, const Driver3Loop& loop,
                                   const InitialState& initial, Prediction* out,
                                   Driver3Trace* trace = nullptr);

  void set_gear(int gear) { options_.gear = gear; }

  // The stops the last prediction made, in order, and the steps of its time-domain segments.
  const std::vector<Driver3Stop>& stops() const { return stops_; }
  std::size_t time_steps() const { return time_steps_; }

 private:
  struct Drop {
    double s;  // where the lower limit starts [m]
    double v;  // the lower limit [m/s] (0: a stop)
  };
  friend class Driver3Run;
  Driver3Options options_;
  std::vector<Drop> drops_;
  std::vector<Driver3Stop> stops_;
  std::size_t time_steps_ = 0;
};

// The driver #3 integrator state (the #2 form, I = p − K_p e) that gives power `power` at speed
// error `error`.
inline double Driver3IntegratorFromPower(const models::Driver3Params& d, double power,
                                         double error) {
  return power - d.Kp * error;
}

}  // namespace longhaul::prediction
