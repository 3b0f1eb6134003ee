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

// Evaluates driver #1 or #2 at the speed error e = v_ref − v.
template <typename T>
DriverOutput<T> EvaluateDriver(const BasicDriverParams<T>& d, DriverModel model,
                               Saturation saturation, const T& error, const T& integral) {
  DriverOutput<T> out;
  if (model == DriverModel::kModel1) {
    out.power = Driver1Power(d, error, integral);
    out.saturated_power = SaturatePower(d, out.power, saturation);
    out.integrator_rate = Driver1IntegratorRate(d, out.power, error);
  } else {
    out.power = Driver2Power(d, error, integral);
    out.saturated_power = SaturatePower(d, out.power, saturation);
    out.integrator_rate = Driver2IntegratorRate(d, error, out.power, out.saturated_power);
  }
  return out;
}

// (4.18) for driver #2 and its driver #1 counterpart: d/dt of (s, v, I).
template <typename T>
TimeLoopState<T> ClosedLoopTimeDynamics(const BasicTruckParams<T>& truck,
                                        const BasicDriverParams<T>& driver, DriverModel model,
                                        Saturation saturation, const TimeLoopState<T>& x,
                                        const T& v_ref, const T& theta) {
  const T& v = x(1);
  const DriverOutput<T> out = EvaluateDriver(driver, model, saturation, T(v_ref - v), x(2));
  TimeLoopState<T> xdot;
  xdot(0) = v;
  xdot(1) = TruckAccelerationFromPower(truck, v, out.saturated_power, theta);
  xdot(2) = out.integrator_rate;
  return xdot;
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
