// The AMT shift strategy with the clutch closed (VECTO's AMT rules, formats/powertrain_file.h
// ShiftStrategy), written once for the reference plant (problems/plant.cc) and the closed loop #3
// predictor (models/closed_loop3.h, prediction/driver3_integrator.h).
//
// With the clutch closed in gear g at speed v and the wheel torque τ the driver wants:
//   ω_g = v i_g i_a / r_wheel (P3),  T_e = clamp(T_c(τ), T_drag − T_aux, T_full − T_aux) + T_aux
//   the polygon torque (the engine's torque that delivers τ, auxiliaries included)        (S1)
//   g fits τ with reserve ρ:  ω_idle ≤ ω_g ≤ ω_max,  ω_g ≥ ω_down(T_e),
//                             T_c(τ) + T_aux ≤ (1 − ρ) T_full(ω_g)                            (S2)
//   ω_g < ω_idle: a lower gear (if traction is wanted; neutral or a launch otherwise)
//   ω_g > ω_max:  the next gear whose engine speed is in the window
//   ω_g < ω_down(T_e) (P6), t since a shift ≥ t_min and since an upshift ≥ the delay:
//                 down one gear, or (skip) down to the first gear at or above its own line
//   upshift, t since a shift ≥ t_min, since a downshift ≥ the delay, not decelerating, and
//   ω_g > ω_up(T_e) or early upshifts: the highest gear (next only without skipping) that fits
//                 with the reserve and accelerates by min(a_up,min, wanted) at full load;
//                 else the next gear if the up line was crossed and it is above idle          (S3)
// Units: SI, engine speeds rad/s, torques Nm, times s.
#pragma once

#include <algorithm>

#include "models/powertrain.h"
#include "models/truck.h"

namespace longhaul::models {

// The parameters of (S1)–(S3).
template <typename T>
struct BasicShiftRules {
  BasicShiftPolygon<T> polygon;                               // (P6)
  T min_time_between_shifts = T(2.0);                         // [s]
  T downshift_after_upshift_delay = T(10.0);                  // [s]
  T upshift_after_downshift_delay = T(10.0);                  // [s]
  T upshift_min_acceleration = T(0.1);                        // [m/s²]
  T torque_reserve = T(0.2);                                  // ρ [-]
  T launch_speed = T(600.0 * 3.14159265358979323846 / 30.0);  // [rad/s]
  T traction_interruption = T(1.0);  // [s] without wheel torque at each shift
  // The starting gear ((L1) of models/launch.h) must give this acceleration at the launch speed
  // with this share of its full load in reserve.
  T start_acceleration = T(0.6);    // [m/s²]
  T start_torque_reserve = T(0.2);  // [-]
  bool skip_gears = true;
  bool early_upshift = true;
};
using ShiftRules = BasicShiftRules<double>;

// The wheel-torque range of gear g with the clutch closed at speed v [Nm]: the engine's drag
// and full-load clutch torques (less the auxiliaries) through the gearbox and axle (P4).
template <typename T>
struct WheelTorqueRange {
  T low;
  T high;
};
template <typename T>
WheelTorqueRange<T> ClosedWheelTorqueRange(const BasicTruckParams<T>& truck,
                                           const BasicPowertrainParams<T>& p, int gear,
                                           const T& v) {
  const T w = EngineSpeed(p, gear, v, truck.r_wheel);
  return {WheelTorqueFromClutch(p, gear, w, MinClutchTorque(p.engine, w)),
          WheelTorqueFromClutch(p, gear, w, MaxClutchTorque(p.engine, w))};
}

// (S1): the engine (flywheel) torque that delivers wheel torque `wheel` in gear g at speed v.
template <typename T>
T PolygonTorque(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p, int gear,
                const T& v, const T& wheel) {
  const T w = EngineSpeed(p, gear, v, truck.r_wheel);
  const T clutch = std::clamp(ClutchTorqueForWheel(p, gear, w, wheel), MinClutchTorque(p.engine, w),
                              MaxClutchTorque(p.engine, w));
  return clutch + AuxiliaryTorque(p.engine, w);
}

// (S2): gear g takes wheel torque `wheel` at speed v with `reserve` of its full load left free.
template <typename T>
bool GearFits(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p,
              const BasicShiftRules<T>& rules, int gear, const T& v, const T& wheel,
              const T& reserve) {
  const T w = EngineSpeed(p, gear, v, truck.r_wheel);
  if (w < p.engine.idle_speed || w > p.engine.max_speed) return false;
  const T torque = PolygonTorque(truck, p, gear, v, wheel);
  if (w < DownshiftSpeed(rules.polygon, torque)) return false;
  const T needed = ClutchTorqueForWheel(p, gear, w, wheel) + AuxiliaryTorque(p.engine, w);
  return needed <= (T(1.0) - reserve) * FullLoadTorque(p.engine, w);
}

// The gear to engage at speed v for wheel torque `wheel`: the highest that fits with the
// reserve, else the lowest whose engine speed is in its window; 0 if none.
template <typename T>
int EngageGear(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p,
               const BasicShiftRules<T>& rules, const T& v, const T& wheel) {
  for (int g = p.gear_count(); g >= 1; --g) {
    if (GearFits(truck, p, rules, g, v, wheel, rules.torque_reserve)) return g;
  }
  for (int g = 1; g <= p.gear_count(); ++g) {
    const T w = EngineSpeed(p, g, v, truck.r_wheel);
    if (w >= p.engine.idle_speed && w <= p.engine.max_speed) return g;
  }
  return 0;
}

// What (S3) decides for the clutch-closed state.
enum class ShiftAction {
  kKeep,     // stay in the gear
  kShift,    // shift to `gear` (a traction interruption follows)
  kNeutral,  // too slow for any gear and no traction wanted: open the clutch
  kLaunch,   // too slow for any gear with the clutch closed: launch with a slipping clutch
};
struct ShiftDecision {
  ShiftAction action = ShiftAction::kKeep;
  int gear = 0;  // the target of kShift
};

// The situation (S3) decides on.
template <typename T>
struct ShiftSituation {
  int gear = 1;                // the gear engaged
  T v = T(0.0);                // [m/s]
  T wheel = T(0.0);            // the wheel torque wanted (the drag while coasting or braking) [Nm]
  T resistance = T(0.0);       // F_r + F_a + m g sin θ [N]
  T since_shift = T(1e300);    // [s] since the last shift
  T since_upshift = T(1e300);  // [s]
  T since_downshift = T(1e300);  // [s]
  bool decelerating = false;     // the speed fell since the last decision
  bool braking = false;          // the brakes act (no early upshift)
  bool wants_traction = true;    // the driver wants positive wheel torque
};

// (S3).
template <typename T>
ShiftDecision DecideShift(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p,
                          const BasicShiftRules<T>& rules, const ShiftSituation<T>& x) {
  const auto speed = [&](int g) { return EngineSpeed(p, g, x.v, truck.r_wheel); };
  const auto mass = [&](int g) { return CoupledEquivalentMass(truck, p, g); };
  const BasicEngineParams<T>& engine = p.engine;
  const int gear = x.gear;
  const int top = p.gear_count();
  const T w = speed(gear);
  const T torque = PolygonTorque(truck, p, gear, x.v, x.wheel);
  const bool may_shift = x.since_shift >= rules.min_time_between_shifts;
  const bool may_shift_down = may_shift && x.since_upshift >= rules.downshift_after_upshift_delay;
  const bool may_shift_up =
      may_shift && x.since_downshift >= rules.upshift_after_downshift_delay && !x.decelerating;
  // The driver's wanted acceleration, and what gear g could give at full load: an upshift
  // while accelerating needs min(upshift_min_acceleration, wanted) in the new gear.
  const T wanted = (x.wheel / truck.r_wheel - x.resistance) / mass(gear);
  const auto accelerates = [&](int g) {
    if (!(wanted > T(0.0))) return true;
    const WheelTorqueRange<T> range = ClosedWheelTorqueRange(truck, p, g, x.v);
    const T possible = (range.high / truck.r_wheel - x.resistance) / mass(g);
    return possible > std::min(rules.upshift_min_acceleration, wanted);
  };
  ShiftDecision d;
  if (w < engine.idle_speed) {
    // Too slow for this gear: a lower gear if the driver wants traction, else neutral.
    int g = gear - 1;
    while (g >= 1 && speed(g) < engine.idle_speed) --g;
    while (g >= 1 && speed(g) > engine.max_speed) ++g;
    if (!x.wants_traction) {
      d.action = ShiftAction::kNeutral;
    } else if (g >= 1 && speed(g) >= rules.launch_speed) {
      d = {ShiftAction::kShift, g};
    } else {
      d.action = ShiftAction::kLaunch;
    }
  } else if (w > engine.max_speed && gear < top) {
    int g = gear + 1;
    while (g < top && speed(g) > engine.max_speed) ++g;
    d = {ShiftAction::kShift, g};
  } else if (may_shift_down && gear > 1 && w < DownshiftSpeed(rules.polygon, torque)) {
    int g = gear - 1;
    if (rules.skip_gears) {
      while (g > 1 &&
             speed(g) < DownshiftSpeed(rules.polygon, PolygonTorque(truck, p, g, x.v, x.wheel))) {
        --g;
      }
    }
    while (g < gear - 1 && speed(g) > engine.max_speed) ++g;
    if (speed(g) <= engine.max_speed) d = {ShiftAction::kShift, g};
  } else if (may_shift_up && gear < top) {
    const bool crossed_up = w > UpshiftSpeed(rules.polygon, torque);
    const bool early = rules.early_upshift && !x.braking;
    if (crossed_up || early) {
      int best = 0;
      const int last = rules.skip_gears ? top : gear + 1;
      for (int g = gear + 1; g <= last; ++g) {
        if (GearFits(truck, p, rules, g, x.v, x.wheel, rules.torque_reserve) && accelerates(g)) {
          best = g;
        }
      }
      if (best == 0 && crossed_up && speed(gear + 1) >= engine.idle_speed &&
          accelerates(gear + 1)) {
        best = gear + 1;
      }
      if (best > gear) d = {ShiftAction::kShift, best};
    }
  }
  return d;
}

}  // namespace longhaul::models
