// The fast model integrator (`--integrator fast`): the same closed loops (5.3) and (5.6) as the
// thesis form (thesis_integrator.h) and the same output rows, computed with fewer, better steps.
//
// - Road terms once per piece: the plan's pieces of constant slope and speed limit carry cos θ and
//   sin θ; per prediction each becomes one grade force F_θ = C_roll m g cos θ + m g sin θ
//   (fast_closed_loop.h), so no trigonometry is evaluated while stepping.
// - Classic RK4 steps (the tableau of models::Rk4Step) over a coarse grid that lands on every
//   breakpoint of the road: each piece [a, b] is crossed in ⌈(b − a)/h⌉ equal steps, h the least
//   of three bounds, with ρ the spectral radius of ∂(dv/ds, dI/ds)/∂(v, I) at the step's start
//   (ModeJacobian), the loop's fastest rate in space [1/m]:
//     max_step;
//     stability_factor/ρ (RK4 is stable for ρh up to about 2.8; a small K_b of driver #2 or
//     K_p ×10 make the loop fast);
//     (60 r ds/ρ³)^(1/4), the accuracy rule: on a mode λ = ρ forward Euler at the plan's ds errs
//     by about λ² ds/2 per metre and RK4 at h by λ⁵h⁴/120 per metre, whose ratio λ³h⁴/(60 ds)
//     is kept at r = accuracy_ratio. So the fast form is as accurate as the thesis form at the
//     same ds with margin 1/r, whatever the gains (at the Fig. 6.20 gains and 80-90 km/h,
//     ρ ≈ 0.02-0.03 1/m and h ≈ 30 m for ds = 1 m).
// - Saturation switches: the loop is integrated in smooth modes (free, saturated, and driver
//   #1's sliding mode on p = ±p_max); a sign change of the mode's switching function within a
//   step is located by safeguarded regula falsi (Illinois), first on the step's interpolant,
//   then bracketed on re-taken RK4 steps, the step is cut there and continued in the next mode.
//   So the order is not lost at the switches. Should switches stop advancing (a grazing
//   contact), the rest of that piece is stepped in the mode of each step's start
//   (summary.chattering_pieces counts it; none in the tests).
// - Output (FastOutput) on the plan's grid: every grid point inside a step is read off its cubic
//   Hermite interpolant (values and slopes at both ends, O(h⁴)); p and τ = p_sat r_wheel/v
//   follow from the interpolated state in the step's mode. At a grid point on a breakpoint the
//   row belongs to the piece that ends there (the left limit, which is what the thesis form's
//   p_{i+1} = psat_i converges to). Or only the steps' ends (kSteps), without interpolation.
// - The speed floor is a switching function too: where v reaches it the run stops with
//   kSpeedBelowFloor (rows up to the last grid point before that position). An RK4 stage below
//   half the floor halves the step instead of dividing by a vanishing speed.
// - No allocation after the first call with a plan of that size (a scratch vector of grade forces
//   and the output columns keep their capacity).
//
// Accuracy (tests/prediction/test_fast_integrator.cc): fourth order in the step; on 3 km of road
// its error against the thesis form at ds = 0.01 m is below the thesis form's at ds = 1 m, on
// speed and on torque.
#pragma once

#include <string>
#include <vector>

#include "prediction/fast_closed_loop.h"
#include "prediction/prediction.h"
#include "prediction/road_plan.h"

namespace longhaul::prediction {

// Where the fast integrator writes its rows.
enum class FastOutput {
  kGrid,   // on the road plan's grid, as the thesis form (`longhaul predict`)
  kSteps,  // at the start and the end of every step (its own coarse grid, breakpoints and
           // switch points included): no interpolation, for callers that need no dense rows
};

struct FastIntegratorOptions {
  // The longest RK4 step [m]; pieces of road shorter than the step are crossed in one step.
  double max_step = 50.0;
  // The largest ρ·h (ρ: the loop's fastest rate in space [1/m]), inside RK4's stability limit
  // of about 2.8.
  double stability_factor = 2.0;
  // The target ratio r of RK4's error per metre to forward Euler's at the plan's ds (header).
  double accuracy_ratio = 0.25;
  // Integration stops when the speed falls below this [m/s].
  double speed_floor = kDefaultSpeedFloor;
  // The rows written.
  FastOutput output = FastOutput::kGrid;

  bool IsValid(std::string* why) const;
};

class FastIntegrator {
 public:
  explicit FastIntegrator(const FastIntegratorOptions& options = {});

  // Integrates the closed loop over `plan` from `initial` into `out` (rows on the plan's grid)
  // and returns the summary (also stored in out->summary). Hard saturation, as the thesis form.
  const PredictionSummary& Predict(const RoadPlan& plan, const ClosedLoop& loop,
                                   const InitialState& initial, Prediction* out);

  const FastIntegratorOptions& options() const { return options_; }

 private:
  FastIntegratorOptions options_;
  std::vector<FastPieceTerms> pieces_;  // scratch: the plan's pieces for the current truck
};

}  // namespace longhaul::prediction
