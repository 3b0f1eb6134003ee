// Closed loops of a PI driver and the truck, in time (Chapter 4) and in space (Chapter 5).
//
// Time domain, state x = (s, v, I), inputs v_ref and θ:
//   (4.18)  ṡ = v,  v̇ = (4.2) with p_sat,  İ = K_i e + (p_sat − p)/K_b,  p = K_p e + I   (#2)
//           and its driver #1 counterpart, İ from (4.4) and p = K_p e + K_i I.
// Space domain, state y = (v, I, t), inputs v_lim and θ at position s:
//   (5.3)   dv/ds = (5.2) with p_sat,  dI/ds = (4.4)/v,  dt/ds = 1/v,  p = K_p e + K_i I  (#1)
//   (5.6)   dv/ds = (5.2) with p_sat,  dI/ds = (K_i e + (p_sat − p)/K_b)/v,  dt/ds = 1/v,
//           p = K_p e + I                                                              (#2)
// where e = v_ref − v. (5.6) as printed feeds p to (5.2); the interfaces fix p_sat, which is
// what the driver can deliver, and that is what is implemented.
#pragma once

#include <Eigen/Core>

#include "models/driver.h"
#include "models/saturation.h"
#include "models/slope_trig.h"
#include "models/truck.h"

namespace longhaul::models {

// Which PI driver closes the loop.
enum class DriverModel {
  kModel1,  // (4.3)–(4.4): ad hoc anti-windup
  kModel2,  // (4.13)–(4.16): back-calculation
};

template <typename T>
using TimeLoopState = Eigen::Matrix<T, 3, 1>;  // (s, v, I)
template <typename T>
using SpaceLoopState = Eigen::Matrix<T, 3, 1>;  // (v, I, t)

// The driver's power before and after saturation for speed v and integrator I.
template <typename T>
struct DriverOutput {
  T power;            // p [W]
  T saturated_power;  // p_sat [W]
  T integrator_rate;  // İ [unit of I per second]
};

// Driver #2's output at speed error e for its power p = K_p e + I and p_sat, the saturation of p
// (EvaluateDriver's second case; also for a caller that evaluates the saturations of many stages
// first or keeps them: the driver MHE's window, issue 14).
template <typename T>
DriverOutput<T> Driver2Output(const BasicDriverParams<T>& d, const T& error, const T& power,
                              const T& saturated_power) {
  DriverOutput<T> out;
  out.power = power;
  out.saturated_power = saturated_power;
  out.integrator_rate = Driver2IntegratorRate(d, error, out.power, out.saturated_power);
  return out;
}

// Evaluates driver #1 or #2 at the speed error e = v_ref − v.
template <typename T>
DriverOutput<T> EvaluateDriver(const BasicDriverParams<T>& d, DriverModel model,
                               Saturation saturation, const T& error, const T& integral) {
  DriverOutput<T> out;
  if (model == DriverModel::kModel1) {
    out.power = Driver1Power(d, error, integral);
    out.saturated_power = SaturatePower(d, out.power, saturation);
    out.integrator_rate = Driver1IntegratorRate(d, out.power, error);
    return out;
  }
  const T power = Driver2Power(d, error, integral);
  return Driver2Output(d, error, power, SaturatePower(d, power, saturation));
}

// (4.18)'s d/dt of (s, v, I) with the driver's output at x given (from EvaluateDriver): the part
// after the driver, for callers that evaluate the driver (its saturation's atan) of many stages
// first, so that their dependency chains overlap (the driver MHE's window, issue 14).
template <typename T>
TimeLoopState<T> ClosedLoopTimeRate(const BasicTruckParams<T>& truck, const TimeLoopState<T>& x,
                                    const SinCos<T>& slope, const DriverOutput<T>& drive) {
  const T& v = x(1);
  TimeLoopState<T> xdot;
  xdot(0) = v;
  xdot(1) =
      TruckAccelerationFromPowerOnSlope(truck, v, drive.saturated_power, slope.cos, slope.sin);
  xdot(2) = drive.integrator_rate;
  return xdot;
}

// The same with the slope given by sin θ and cos θ (for callers that have them: the driver MHE's
// window at the slope's models::SlopeSinCos, issue 14); ClosedLoopTimeDynamics is this at the
// library's sin θ and cos θ.
template <typename T>
TimeLoopState<T> ClosedLoopTimeDynamicsOnSlope(const BasicTruckParams<T>& truck,
                                               const BasicDriverParams<T>& driver,
                                               DriverModel model, Saturation saturation,
                                               const TimeLoopState<T>& x, const T& v_ref,
                                               const SinCos<T>& slope, DriverOutput<T>* drive) {
  *drive = EvaluateDriver(driver, model, saturation, T(v_ref - x(1)), x(2));
  return ClosedLoopTimeRate(truck, x, slope, *drive);
}

// (4.18) for driver #2 and its driver #1 counterpart: d/dt of (s, v, I); also the driver's output
// at x into `drive` (the power a residual needs, without evaluating the driver twice).
template <typename T>
TimeLoopState<T> ClosedLoopTimeDynamics(const BasicTruckParams<T>& truck,
                                        const BasicDriverParams<T>& driver, DriverModel model,
                                        Saturation saturation, const TimeLoopState<T>& x,
                                        const T& v_ref, const T& theta, DriverOutput<T>* drive) {
  using std::cos;
  using std::sin;
  const SinCos<T> slope{T(sin(theta)), T(cos(theta))};
  return ClosedLoopTimeDynamicsOnSlope(truck, driver, model, saturation, x, v_ref, slope, drive);
}

// (4.18) for driver #2 and its driver #1 counterpart: d/dt of (s, v, I).
template <typename T>
TimeLoopState<T> ClosedLoopTimeDynamics(const BasicTruckParams<T>& truck,
                                        const BasicDriverParams<T>& driver, DriverModel model,
                                        Saturation saturation, const TimeLoopState<T>& x,
                                        const T& v_ref, const T& theta) {
  DriverOutput<T> drive;
  return ClosedLoopTimeDynamics(truck, driver, model, saturation, x, v_ref, theta, &drive);
}

// (4.18) for driver #2 with the smooth saturation (4.17), and its partial derivatives, for solvers
// that need the Jacobian of the closed loop at the cost of one evaluation (the driver MHE's
// linearization, issue 14). With e = v_ref − v, p = K_p e + I, p_sat = sat_a(p), σ' = dp_sat/dp
// (saturation.h), M = m + J_wheel/r_wheel², v̇ = (p_sat/v − F_v)/M of (4.2) and
// İ = K_i e + (p_sat − p)/K_b of (4.15), ι = ∂İ/∂p = (σ' − 1)/K_b:
//   ṡ:  ∂/∂v = 1
//   v̇:  ∂/∂v = (−σ'K_p/v − p_sat/v² − CdAf ρ_a (v − W))/M,   ∂/∂I = σ'/(vM),
//       ∂/∂v_ref = σ'K_p/(vM),   ∂/∂θ = m g (C_roll sin θ − cos θ)/M,   ∂/∂K_p = σ'e/(vM)
//   İ:  ∂/∂v = −K_i − K_p ι,   ∂/∂I = ι,   ∂/∂v_ref = K_i + K_p ι,
//       ∂/∂K_p = e ι,   ∂/∂K_i = e,   ∂/∂K_b = −(p_sat − p)/K_b²
//   p_sat: ∂/∂v = −σ'K_p,   ∂/∂I = σ',   ∂/∂v_ref = σ'K_p,   ∂/∂K_p = σ'e
// (every other partial zero). The values are ClosedLoopTimeDynamicsOnSlope's with
// DriverModel::kModel2, Saturation::kSmooth and the slope at SlopeSinCos(θ) (slope_trig.h: within
// one ulp of the library's sin and cos), the same operations in the same order; the partials are
// checked against automatic differentiation of ClosedLoopTimeDynamics
// (tests/models/test_closed_loop.cc).
template <typename T>
struct ClosedLoopTimePartials {
  TimeLoopState<T> rate;            // (ṡ, v̇, İ)
  DriverOutput<T> drive;            // p, p_sat, İ
  Eigen::Matrix<T, 3, 3> d_state;   // ∂(ṡ, v̇, İ)/∂(s, v, I)
  Eigen::Matrix<T, 3, 2> d_input;   // ∂(ṡ, v̇, İ)/∂(v_ref, θ)
  Eigen::Matrix<T, 3, 3> d_driver;  // ∂(ṡ, v̇, İ)/∂(K_p, K_i, K_b)
  // ∂p_sat/∂(v, I, v_ref, K_p) (p_sat does not depend on s, θ, K_i or K_b).
  Eigen::Matrix<T, 4, 1> d_saturated_power;
};

// The driver's saturated power p_sat = sat_a(p) and its slope σ' at x (p = K_p e + I of (4.16)):
// the part of ClosedLoopTimeDynamicsWithPartials that a caller may evaluate for many stages
// first, so that their atan's dependency chains overlap (the driver MHE's window, issue 14).
template <typename T>
SaturationWithSlope<T> ClosedLoopSaturation(const BasicDriverParams<T>& driver,
                                            const TimeLoopState<T>& x, const T& v_ref) {
  return SmoothSaturationWithSlope(Driver2Power(driver, T(v_ref - x(1)), x(2)), driver.pmax,
                                   driver.smoothness);
}

// ClosedLoopTimeDynamicsWithPartials with `saturation` = ClosedLoopSaturation(driver, x, v_ref).
template <typename T>
ClosedLoopTimePartials<T> ClosedLoopTimeDynamicsWithPartials(
    const BasicTruckParams<T>& truck, const BasicDriverParams<T>& driver, const TimeLoopState<T>& x,
    const T& v_ref, const T& theta, const SaturationWithSlope<T>& saturation) {
  const T& v = x(1);
  const T error = v_ref - v;
  ClosedLoopTimePartials<T> out;
  // The driver, (4.15)–(4.16) with (4.17): EvaluateDriver's operations.
  out.drive = Driver2Output(driver, error, Driver2Power(driver, error, x(2)), saturation.value);
  const T excess = out.drive.saturated_power - out.drive.power;
  // The truck, (4.2): TruckAccelerationFromPowerOnSlope's operations at SlopeSinCos(θ).
  const SinCos<T> slope_trig = SlopeSinCos(theta);
  const T& cos_theta = slope_trig.cos;
  const T& sin_theta = slope_trig.sin;
  const T relative_air_speed = v - truck.W;
  const T resistance = ResistanceForceOnSlope(truck, v, cos_theta, sin_theta);
  const T mass = EquivalentMass(truck);
  const T power_per_speed = out.drive.saturated_power / v;
  out.rate(0) = v;
  out.rate(1) = (power_per_speed - resistance) / mass;
  out.rate(2) = out.drive.integrator_rate;

  const T slope = saturation.slope;
  const T inverse_mass = T(1.0) / mass;
  const T inverse_speed = T(1.0) / v;
  const T inverse_gain = T(1.0) / driver.Kb;
  const T power_to_acceleration = slope * inverse_speed * inverse_mass;  // ∂v̇/∂p
  const T windup = (slope - T(1.0)) * inverse_gain;                      // ι = ∂İ/∂p
  out.d_saturated_power << -slope * driver.Kp, slope, slope * driver.Kp, slope * error;
  out.d_state << T(0.0), T(1.0), T(0.0),  //
      T(0.0),
      (-slope * driver.Kp - power_per_speed) * inverse_speed * inverse_mass -
          truck.CdAf * truck.rho_a * relative_air_speed * inverse_mass,
      power_to_acceleration,  //
      T(0.0), -driver.Ki - driver.Kp * windup, windup;
  out.d_input << T(0.0), T(0.0),  //
      power_to_acceleration * driver.Kp,
      truck.m * truck.g * (truck.C_roll * sin_theta - cos_theta) * inverse_mass,  //
      driver.Ki + driver.Kp * windup, T(0.0);
  out.d_driver << T(0.0), T(0.0), T(0.0),             //
      power_to_acceleration * error, T(0.0), T(0.0),  //
      error * windup, error, -excess * inverse_gain * inverse_gain;
  return out;
}

template <typename T>
ClosedLoopTimePartials<T> ClosedLoopTimeDynamicsWithPartials(const BasicTruckParams<T>& truck,
                                                             const BasicDriverParams<T>& driver,
                                                             const TimeLoopState<T>& x,
                                                             const T& v_ref, const T& theta) {
  return ClosedLoopTimeDynamicsWithPartials(truck, driver, x, v_ref, theta,
                                            ClosedLoopSaturation(driver, x, v_ref));
}

// (5.3) for driver #1 and (5.6) for driver #2: d/ds of (v, I, t); also the driver's output at y
// into `drive` (the power the torque row needs, without evaluating the driver twice).
template <typename T>
SpaceLoopState<T> ClosedLoopSpaceDynamics(const BasicTruckParams<T>& truck,
                                          const BasicDriverParams<T>& driver, DriverModel model,
                                          Saturation saturation, const SpaceLoopState<T>& y,
                                          const T& v_limit, const T& theta,
                                          DriverOutput<T>* drive) {
  const T& v = y(0);
  *drive = EvaluateDriver(driver, model, saturation, T(v_limit - v), y(1));
  const T inverse_speed = T(1.0) / v;
  SpaceLoopState<T> ydot;
  ydot(0) = TruckSpeedSlope(truck, v, drive->saturated_power, theta);
  ydot(1) = drive->integrator_rate * inverse_speed;
  ydot(2) = inverse_speed;
  return ydot;
}

// (5.3) for driver #1 and (5.6) for driver #2: d/ds of (v, I, t).
template <typename T>
SpaceLoopState<T> ClosedLoopSpaceDynamics(const BasicTruckParams<T>& truck,
                                          const BasicDriverParams<T>& driver, DriverModel model,
                                          Saturation saturation, const SpaceLoopState<T>& y,
                                          const T& v_limit, const T& theta) {
  DriverOutput<T> drive;
  return ClosedLoopSpaceDynamics(truck, driver, model, saturation, y, v_limit, theta, &drive);
}

}  // namespace longhaul::models
