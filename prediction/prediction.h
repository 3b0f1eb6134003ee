// What both model integrators share: the closed loop they integrate, the initial state, the
// predicted trajectory with its status, and the initial integrator state from a measured power.
//
//   (5.3)  closed loop #1 in space, state (v, I, t):  p = K_p e + K_i I,  dI/ds = e/v or 0
//   (5.6)  closed loop #2 in space:                  p = K_p e + I,  dI/ds = (K_i e + (p_sat −
//   p)/K_b)/v
//          with e = vlim − v, p_sat = clamp(p, −p_max, p_max), dv/ds = (5.2) with p_sat, dt/ds =
//          1/v
//   (5.9)  the integrator state that reproduces a measured power p at the start:
//          I = (p − K_p e)/K_i (#1),  I = p − K_p e (#2)
//   Function 1, line 22: the torque τ = p_sat r_wheel / v
//
// Units: SI (s [m], t [s], v [m/s], τ [Nm], p [W]); I [m] for driver #1, [W] for driver #2.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "models/closed_loop.h"
#include "models/driver.h"
#include "models/truck.h"

namespace longhaul::prediction {

// The default speed floor: space-domain integration divides by v, so it stops below this.
inline constexpr double kDefaultSpeedFloor = 1.0;  // [m/s]

// The closed loop: the truck, the PI driver and which of the two driver models.
struct ClosedLoop {
  models::TruckParams truck;
  models::DriverParams driver;
  models::DriverModel model = models::DriverModel::kModel1;

  // True if the parameters are usable by the integrators (masses and radii positive, K_p ≥ 0,
  // K_i ≥ 0, K_b > 0 for driver #2, p_max > 0, all finite); otherwise says why.
  bool IsValid(std::string* why) const;
};

// The state at the start of the horizon, s = s_0.
struct InitialState {
  double v = 22.0;  // speed [m/s]
  double I = 0.0;   // integrator state (unit of the driver model's I)
  double t = 0.0;   // time [s]
};

// (5.9) and its driver #2 form: the integrator state giving power `power` [W] at speed error
// `error` = vlim − v [m/s]. Driver #1 needs K_i ≠ 0.
double IntegratorFromPower(const ClosedLoop& loop, double power, double error);

enum class PredictionStatus {
  kSuccess,          // the whole planned horizon was integrated
  kSpeedBelowFloor,  // the speed fell below the floor; the rows stop before it
  kNonFinite,        // a state became NaN or infinite (parameters far out of range)
  kInvalidInput,     // the closed loop or the options are not usable (see `message`)
};
const char* ToString(PredictionStatus status);

// What an integrator reports about its run.
struct PredictionSummary {
  PredictionStatus status = PredictionStatus::kSuccess;
  double stop_position = 0.0;     // where integration stopped early [m] (status ≠ kSuccess)
  std::size_t steps = 0;          // integration steps taken
  std::size_t evaluations = 0;    // evaluations of the closed loop's right-hand side
  std::size_t mode_switches = 0;  // saturation switches located (fast integrator)
  // Pieces of road where the fast integrator stopped locating switches because they did not
  // advance (fast_integrator.cc); 0 in every case the tests know of.
  std::size_t chattering_pieces = 0;
  std::string message;  // empty on success; otherwise what happened, where

  bool ok() const { return status == PredictionStatus::kSuccess; }
};

// The predicted trajectory on the road plan's grid: row i is s_i (the rows end early when the
// status is not kSuccess). Columns as `longhaul predict` writes them.
struct Prediction {
  std::vector<double> s;    // position [m]
  std::vector<double> t;    // time [s]
  std::vector<double> v;    // speed [m/s]
  std::vector<double> tau;  // wheel torque [Nm]
  std::vector<double> p;    // wheel power [W] (saturated)
  std::vector<double> I;    // integrator state
  PredictionSummary summary;

  std::size_t rows() const { return s.size(); }
  // Sets every column to `rows` entries, keeping the capacity (no allocation once grown).
  void Resize(std::size_t rows);
};

}  // namespace longhaul::prediction
