// Closed loop #3 (models/closed_loop3.h) integrated in space over the road plan, in the thesis's
// form (Function 1: forward Euler on the plan's grid), with the gear and the shift's traction
// interruption as discrete states:
//
//   for i = 0..n−1:
//     the preview (D1) from the lower limits in (s_i, s_i + preview distance]
//     outside an interruption, at most once per decision period (0.1 s, the plant's controller
//       period): (S3) at (g, v_i, the driver's wish) may start a shift to g',
//       t_end = t_i + t_shift (the truck's traction interruption)
//     φ_i = clamp((t_end − t_i)/(ds/v_i), 0, 1): the share of the step without traction, so
//       that Σ φ_i ds/v_i = t_shift (the interruption lasts the shift time, in distance v·t_shift)
//     y_{i+1} = y_i + ds·(D6)(y_i; g, φ_i)
//   rows as the thesis form: p_0 = p_wheel,0, p_{i+1} = p_wheel,i, τ_i = p_i r_wheel / v_i;
//   the trace's gear_i is the gear of step i (0 while the whole step is interrupted).
//
// Without a powertrain (Driver3Loop::has_powertrain false) the limit is ±p_max, no shifts.
// Speed floor and non-finite states as PredictThesisForm. Allocation: none once `out`, the trace
// and the integrator's own buffer have grown to the horizon.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "models/closed_loop3.h"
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

  bool IsValid(std::string* why) const;
};

// Per-row extras of closed loop #3.
struct Driver3Trace {
  std::vector<double> gear;         // the gear of step i (0: interrupted the whole step)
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
};

class Driver3Integrator {
 public:
  explicit Driver3Integrator(const Driver3Options& options = {}) : options_(options) {}

  // Integrates from `initial` over `plan` into `out` (and `trace` if not null).
  const PredictionSummary& Predict(const RoadPlan& plan, const Driver3Loop& loop,
                                   const InitialState& initial, Prediction* out,
                                   Driver3Trace* trace = nullptr);

  void set_gear(int gear) { options_.gear = gear; }

 private:
  struct Drop {
    double s;  // where the lower limit starts [m]
    double v;  // the lower limit [m/s]
  };
  Driver3Options options_;
  std::vector<Drop> drops_;
};

// The driver #3 integrator state (the #2 form, I = p − K_p e) that gives power `power` at speed
// error `error`.
inline double Driver3IntegratorFromPower(const models::Driver3Params& d, double power,
                                         double error) {
  return power - d.Kp * error;
}

}  // namespace longhaul::prediction
