// Closed loop #3: the PI driver of #2 (4.15)–(4.16) with the powertrain and the road ahead
// (the thesis's future work, Sections 7 and 9, Fig. 6.20). In space, state y = (v, I, t), with
// the gear g and the end of the current shift's traction interruption as discrete states that
// the integrator (prediction/driver3_integrator.h) advances by the shift strategy (S3) of
// models/shift_strategy.h.
//
// At position s with set speed v_set (the speed limit), the preview's coasting and braking
// curves before the next lower limit v_c at s_c (within the preview distance):
//   v_coast(s) = √(v_c² + 2 a_coast (s_c − s)),  v_brake(s) = √(v_c² + 2 a_brake (s_c − s))   (D1)
//   v_target = min(v_set, v_brake),  e = v_target − v,  p = K_p e + I                          (D2)
// Tractive limits of gear g at speed v (powertrain: (P4) of the clutch torque range):
//   p_high = τ_full(g, v) v / r,  p_low = τ_drag(g, v) v / r   (no powertrain: ±p_max)        (D3)
//   p_high ← max(p_low, min(p_high, v (m_eq a_acc(v) + F_res)))   (acceleration limit, a_acc > 0;
//   a_acc(v) = a_acc A(v)/A(v_max) with the truck's acceleration table A, the plant's; or a_acc)
// The driver's traction power, coasting (engine drag) when v > v_coast and v_coast < v_set:
//   p_trac = p_low if coasting, else clamp(p, p_low, p_high);  × (1 − φ) during a shift       (D4)
//   (φ: the share of the step inside the traction interruption)
// Brakes keep v under v_over = min(v_set + δ, v_brake) (δ the overspeed tolerance, where
// v_set ≥ v_δ,min), as the plant's (R5):
//   a_nat = (p_trac/v − F_res)/m_eq,  a_des = −ȧ_curve + (v_over − v)/T_b,
//   F_b = clamp(m_eq (a_nat − a_des), 0, m a_brake,max),  p_wheel = p_trac − F_b v            (D5)
//   ȧ_curve = a_brake min(v/v_brake, 2) while v_brake < v_set + δ, else 0
// State equations (the form of (5.6), with p_wheel):
//   dv/ds = (p_wheel/v − F_res)/(m_eq v),  dI/ds = (1 − φ)(K_i e + (p_trac − p)/K_b)/v,
//   dt/ds = 1/v                                                                               (D6)
// m_eq = (P5): the engine's inertia only while coupled (not during the interruption).
//
// With no powertrain (p_high = p_max, p_low = −p_max), no preview, no brakes (a_brake,max = 0)
// and no acceleration limit, (D2)–(D6) are (5.6) exactly: closed loop #3 reduces to #2.
//
// Units: SI. K_p [W s/m], K_i [W/m per s], K_b [s], I [W] (as driver #2).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "models/closed_loop.h"
#include "models/launch.h"
#include "models/powertrain.h"
#include "models/truck.h"

namespace longhaul::models {

// The parameters of closed loop #3, with their units, defaults and ranges (IsValid).
template <typename T>
struct BasicDriver3Params {
  T Kp = T(7.5832e5);  // proportional gain K_p [W s/m], ≥ 0
  T Ki = T(2.6019e5);  // integral gain K_i [W/m per s], ≥ 0
  T Kb = T(1.0);       // back-calculation time constant K_b [s], > 0
  T pmax = T(3.5e5);   // power limit without a powertrain [W], > 0
  // Cruise with preview.
  T overspeed = T(5.0 / 3.6);             // δ [m/s] above v_set before braking, 0–10
  T overspeed_min_speed = T(50.0 / 3.6);  // v_δ,min [m/s]: δ applies where v_set ≥ this
  T preview_distance = T(2000.0);         // [m] lower limits this far ahead are seen; 0: none
  T coast_deceleration = T(0.5);          // a_coast [m/s²] of the coasting curve, > 0
  T brake_deceleration = T(0.5);          // a_brake [m/s²] of the braking curve, > 0
  T acceleration_limit = T(0.5);          // a_acc [m/s²]; 0: no acceleration limit
  T brake_time_constant = T(1.0);         // T_b [s] of the brakes' speed correction, > 0
  T max_brake_deceleration = T(5.0);      // a_brake,max [m/s²] brake capacity; 0: no brakes

  // False, with the reason, if a field is not finite or out of its range.
  bool IsValid(std::string* why) const {
    const auto fail = [why](const char* text) {
      if (why != nullptr) *why = text;
      return false;
    };
    const auto in = [](const T& x, double low, double high) {
      using std::isfinite;
      return isfinite(x) && x >= T(low) && x <= T(high);
    };
    if (!in(Kp, 0.0, 1e9)) return fail("Kp must be finite, 0 <= Kp <= 1e9 W s/m");
    if (!in(Ki, 0.0, 1e9)) return fail("Ki must be finite, 0 <= Ki <= 1e9 W/m per s");
    if (!in(Kb, 1e-3, 1e4)) return fail("Kb must be finite, 1e-3 <= Kb <= 1e4 s");
    if (!in(pmax, 1.0, 1e7)) return fail("pmax must be finite, 1 <= pmax <= 1e7 W");
    if (!in(overspeed, 0.0, 10.0)) return fail("overspeed must be between 0 and 10 m/s");
    if (!in(overspeed_min_speed, 0.0, 50.0)) {
      return fail("overspeed_min_speed must be between 0 and 50 m/s");
    }
    if (!in(preview_distance, 0.0, 1e5)) {
      return fail("preview_distance must be between 0 and 100000 m");
    }
    if (!in(coast_deceleration, 0.01, 5.0)) {
      return fail("coast_deceleration must be between 0.01 and 5 m/s^2");
    }
    if (!in(brake_deceleration, 0.01, 10.0)) {
      return fail("brake_deceleration must be between 0.01 and 10 m/s^2");
    }
    if (!in(acceleration_limit, 0.0, 5.0)) {
      return fail("acceleration_limit must be between 0 (none) and 5 m/s^2");
    }
    if (!in(brake_time_constant, 0.05, 100.0)) {
      return fail("brake_time_constant must be between 0.05 and 100 s");
    }
    if (!in(max_brake_deceleration, 0.0, 10.0)) {
      return fail("max_brake_deceleration must be between 0 (no brakes) and 10 m/s^2");
    }
    return true;
  }
};
using Driver3Params = BasicDriver3Params<double>;

// What the road ahead and the discrete states give at one position.
template <typename T>
struct Driver3Inputs {
  T v_set = T(22.0);                                       // [m/s]
  T v_coast = T(std::numeric_limits<double>::infinity());  // (D1) [m/s]; ∞: no lower limit
  T v_brake = T(std::numeric_limits<double>::infinity());  // (D1) [m/s]
  T theta = T(0.0);                                        // [rad]
  T interrupted = T(0.0);  // φ ∈ [0, 1], the share of the step inside a traction interruption
  int gear = 0;            // the gear (1..gear_count) or 0 without a powertrain
  // The clutch (with a powertrain): open is φ = 1 (no traction, the integrator frozen, the
  // engine uncoupled); slipping limits the traction to (L2) of models/launch.h at
  // `launch_speed`, between 0 and that, the engine uncoupled.
  Clutch clutch = Clutch::kClosed;
  T launch_speed = T(0.0);  // ω_L [rad/s], used while slipping
  // a_acc(v)/a_acc: the shape of the truck's acceleration table at v (the plant's, VECTO's
  // .vacc, over its value at the highest speed); 1: a constant limit a_acc.
  T acceleration_scale = T(1.0);
  // a_brake(v_brake)/a_brake: the shape of the truck's deceleration table at v_brake (with a
  // table the braking curve is (B3) of models/launch.h); 1: a constant a_brake, (D1).
  T brake_scale = T(1.0);
};

// The driver and the truck at one position.
template <typename T>
struct Driver3Output {
  T error;            // e [m/s]
  T power;            // p, the PI's output [W]
  T traction_power;   // p_trac [W]
  T brake_power;      // F_b v ≥ 0 [W]
  T wheel_power;      // p_wheel = p_trac − F_b v [W]
  T high;             // p_high after the acceleration limit [W]
  T low;              // p_low [W]
  T mass;             // m_eq [kg]
  T resistance;       // F_res [N]
  T integrator_rate;  // dI/dt [W/s] (zero during the interruption)
  // The same as forces [N], finite at v = 0 too (the time-domain form at standstill, (D7)):
  T traction_force;  // p_trac / v; at v = 0 its limit v → 0⁺
  T brake_force;     // F_b
  bool coasting;
};

// (D2)–(D5). `powertrain` may be null (the constant limit ±p_max). At v = 0 the powers are 0 and
// the forces their limits as v → 0⁺ (traction_force: the PI's sign picks the high or low limit).
template <typename T>
Driver3Output<T> EvaluateDriver3(const BasicTruckParams<T>& truck,
                                 const BasicPowertrainParams<T>* powertrain,
                                 const BasicDriver3Params<T>& d, const Driver3Inputs<T>& in,
                                 const T& v, const T& integral) {
  Driver3Output<T> out;
  const bool open = powertrain != nullptr && in.clutch == Clutch::kOpen;
  const bool slipping = powertrain != nullptr && in.clutch == Clutch::kSlipping && in.gear >= 1;
  const bool coupled = powertrain != nullptr && in.gear >= 1 && !open && !slipping;
  const T free_share = open ? T(0.0) : T(1.0) - in.interrupted;
  out.resistance = ResistanceForce(truck, v, in.theta);
  // m_eq (P5): the engine coupled unless the whole step is inside the interruption.
  out.mass = coupled && in.interrupted < T(1.0) ? CoupledEquivalentMass(truck, *powertrain, in.gear)
                                                : EquivalentMass(truck);
  const T v_target = std::min(in.v_set, in.v_brake);
  out.error = v_target - v;
  out.power = d.Kp * out.error + integral;
  // (D3): the wheel-torque limits, times v/r.
  T high_torque, low_torque;  // [Nm] (without a powertrain: unused)
  if (coupled) {
    const T w = EngineSpeed(*powertrain, in.gear, v, truck.r_wheel);
    high_torque =
        WheelTorqueFromClutch(*powertrain, in.gear, w, MaxClutchTorque(powertrain->engine, w));
    low_torque =
        WheelTorqueFromClutch(*powertrain, in.gear, w, MinClutchTorque(powertrain->engine, w));
  } else if (slipping) {
    high_torque = SlipWheelTorque(truck, *powertrain, in.gear, v, in.launch_speed);
    low_torque = T(0.0);
  } else {
    high_torque = low_torque = T(0.0);
  }
  if (powertrain != nullptr) {
    const T per_torque = v / truck.r_wheel;
    out.high = high_torque * per_torque;
    out.low = low_torque * per_torque;
  } else {
    out.high = d.pmax;
    out.low = -d.pmax;
  }
  const T acceleration = d.acceleration_limit * in.acceleration_scale;
  if (d.acceleration_limit > T(0.0)) {
    const T limit = v * (out.mass * acceleration + out.resistance);
    out.high = std::max(out.low, std::min(out.high, limit));
  }
  // (D4).
  out.coasting = d.preview_distance > T(0.0) && v > in.v_coast && in.v_coast < in.v_set;
  const T demanded = out.coasting ? out.low : std::clamp(out.power, out.low, out.high);
  out.traction_power = demanded * free_share;
  out.integrator_rate = free_share * (d.Ki * out.error + (demanded - out.power) / d.Kb);
  if (v > T(0.0)) {
    out.traction_force = out.traction_power / v;
  } else {
    // The limit v → 0⁺ of p_trac/v: the PI's power has the sign of its error, so the clamp
    // gives the high limit's force for p > 0 and the low one's for p < 0.
    const T infinite = T(std::numeric_limits<double>::infinity());
    T high_force = powertrain != nullptr ? high_torque / truck.r_wheel : infinite;
    const T low_force = powertrain != nullptr ? low_torque / truck.r_wheel : -infinite;
    if (d.acceleration_limit > T(0.0)) {
      high_force =
          std::max(low_force, std::min(high_force, T(out.mass * acceleration + out.resistance)));
    }
    const T force = out.coasting || out.power < T(0.0) ? low_force
                    : out.power > T(0.0)               ? high_force
                                                       : T(0.0);
    out.traction_force = free_share > T(0.0) ? force * free_share : T(0.0);
  }
  // (D5) = (B1) of models/launch.h.
  out.brake_force = T(0.0);
  if (d.max_brake_deceleration > T(0.0)) {
    const T overspeed = in.v_set >= d.overspeed_min_speed ? d.overspeed : T(0.0);
    const T natural = (out.traction_force - out.resistance) / out.mass;
    out.brake_force = BrakeForce(out.mass, natural, v, in.v_set, overspeed, in.v_brake,
                                 T(d.brake_deceleration * in.brake_scale), d.brake_time_constant,
                                 T(truck.m * d.max_brake_deceleration));
  }
  out.brake_power = out.brake_force * v;
  out.wheel_power = out.traction_power - out.brake_power;
  return out;
}

// (D6): d/ds of (v, I, t) from the driver's output at speed v.
template <typename T>
SpaceLoopState<T> Driver3SpaceRate(const Driver3Output<T>& drive, const T& v) {
  const T inverse_speed = T(1.0) / v;
  SpaceLoopState<T> ydot;
  ydot(0) = (drive.wheel_power * inverse_speed - drive.resistance) / (drive.mass * v);
  ydot(1) = drive.integrator_rate * inverse_speed;
  ydot(2) = inverse_speed;
  return ydot;
}

// (D6): d/ds of (v, I, t); the driver's output into `drive`.
template <typename T>
SpaceLoopState<T> Driver3SpaceDynamics(const BasicTruckParams<T>& truck,
                                       const BasicPowertrainParams<T>* powertrain,
                                       const BasicDriver3Params<T>& d, const Driver3Inputs<T>& in,
                                       const SpaceLoopState<T>& y, Driver3Output<T>* drive) {
  *drive = EvaluateDriver3(truck, powertrain, d, in, y(0), y(1));
  return Driver3SpaceRate(*drive, y(0));
}

// (D7): the time-domain form of (D6) for standstill and launches, d/dt of (s, v, I):
//   ds/dt = v,  dv/dt = (F_trac − F_b − F_res)/m_eq,  dI/dt = İ
// with the forces of EvaluateDriver3 (finite at v = 0). At rest (v = 0) a negative acceleration
// is 0: the brakes hold the truck, it never rolls back (the plant's rule).
template <typename T>
SpaceLoopState<T> Driver3TimeRate(const Driver3Output<T>& drive, const T& v) {
  SpaceLoopState<T> ydot;
  ydot(0) = v;
  ydot(1) = (drive.traction_force - drive.brake_force - drive.resistance) / drive.mass;
  if (!(v > T(0.0)) && ydot(1) < T(0.0)) ydot(1) = T(0.0);
  ydot(2) = drive.integrator_rate;
  return ydot;
}

// (D1): √(v_c² + 2 a (s_c − s)) [m/s].
template <typename T>
T PreviewCurve(const T& v_c, const T& s_c, const T& s, const T& deceleration) {
  using std::sqrt;
  return sqrt(v_c * v_c + T(2.0) * deceleration * (s_c - s));
}

}  // namespace longhaul::models
