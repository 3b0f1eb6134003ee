// The model integrator in the thesis's form (Function 1, Section 5.2.2): forward Euler in space
// over the road plan's grid, closed loop #1 (5.3) or #2 (5.6). Exactly, for i = 0..n−1:
//
//   e_i    = vlim_i − v_i
//   p_i    = K_p e_i + K_i I_i  (#1, (5.5))    or   K_p e_i + I_i  (#2, (5.8))
//   psat_i = clamp(p_i, −p_max, p_max)                                   (5.4), (5.7)
//   dv/ds  = (psat_i/v_i − C_roll m g cos θ_i − ½ CdAf ρ_a (v_i − W)² − m g sin θ_i)
//            / ((m + J_wheel/r_wheel²) v_i)                                (5.2)
//   dI/ds  = e_i/v_i if |p_i| < p_max else 0  (#1)   or   (K_i e_i + (psat_i − p_i)/K_b)/v_i  (#2)
//   v_{i+1} = v_i + ds·dv/ds,  I_{i+1} = I_i + ds·dI/ds,  t_{i+1} = t_i + ds/v_i      (2.5)
//
// Outputs: p_0 = psat_0, p_{i+1} = psat_i, τ_i = p_i r_wheel / v_i (Function 1, line 22).
//
// The right-hand side is models::ClosedLoopSpaceDynamics, the driver models::EvaluateDriver:
// the same functions the estimators use. Euler is first order in ds (tests/prediction).
//
// Speed floor: if v_{i+1} falls below `speed_floor` the run stops with kSpeedBelowFloor, keeping
// rows 0..i; a v_0 below the floor gives no rows. Nothing is divided by a speed below the floor.
// Allocation: none once `out` has grown to the horizon.
#pragma once

#include <string>

#include "models/saturation.h"
#include "prediction/prediction.h"
#include "prediction/road_plan.h"

namespace longhaul::prediction {

struct ThesisIntegratorOptions {
  // Integration stops when the speed falls below this [m/s] (must be > 0).
  double speed_floor = kDefaultSpeedFloor;
  // The saturation of the driver's power: kHard is the thesis's clamp (the interfaces fix it for
  // `longhaul predict`); kSmooth (4.17) serves the first-order uncertainty propagation.
  models::Saturation saturation = models::Saturation::kHard;

  bool IsValid(std::string* why) const;
};

// Integrates the closed loop over `plan` from `initial` into `out` (rows 0..n) and returns the
// summary (also stored in out->summary).
const PredictionSummary& PredictThesisForm(const RoadPlan& plan, const ClosedLoop& loop,
                                           const InitialState& initial, Prediction* out,
                                           const ThesisIntegratorOptions& options = {});

}  // namespace longhaul::prediction
