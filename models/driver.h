// The PI driver models of Chapter 4, which map the speed error to the wheel power.
//
// Driver model #1, PI with an ad hoc anti-windup that stops integrating while saturated:
//   (4.3)  e = v_ref − v,   p = K_p e + K_i I,   p_sat = sat(p)
//   (4.4)  İ = e if −p_max < p < p_max, else 0
// Driver model #2, PI with back-calculation anti-windup:
//   (4.15) İ = K_i e + (p_sat − p) / K_b
//   (4.16) p = K_p e + I,   p_sat = sat(p)
// sat is (4.5) or its smooth form (4.17), see saturation.h.
//
// Units: e [m/s]; I [m] for driver #1 (the integrated speed error) and [W] for driver #2 (the
// integral term itself); K_p [W s/m]; K_i [W/m] (#1) or [W/m] per second (#2); K_b [s] (the
// back-calculation time constant: (p_sat − p)/K_b is a rate of I [W/s]); p [W].
#pragma once

#include "models/saturation.h"

namespace longhaul::models {

// Parameters of both driver models (defaults: Fig. 6.20 gains, p_max = 350 kW).
template <typename T>
struct BasicDriverParams {
  T Kp = T(7.5832e5);      // proportional gain K_p [W s/m]
  T Ki = T(2.6019e5);      // integral gain K_i
  T Kb = T(1.0);           // back-calculation gain K_b of driver #2 [s]
  T pmax = T(3.5e5);       // power limit p_max [W]
  T smoothness = T(5e-6);  // a of the smooth saturation (4.17) [1/W], Fig. 4.6

  template <typename U>
  BasicDriverParams<U> Cast() const {
    BasicDriverParams<U> out;
    out.Kp = U(Kp);
    out.Ki = U(Ki);
    out.Kb = U(Kb);
    out.pmax = U(pmax);
    out.smoothness = U(smoothness);
    return out;
  }
};
using DriverParams = BasicDriverParams<double>;

// sat(p) of the chosen kind.
template <typename T>
T SaturatePower(const BasicDriverParams<T>& d, const T& power, Saturation kind) {
  return kind == Saturation::kSmooth ? SmoothSaturation(power, d.pmax, d.smoothness)
                                     : HardSaturation(power, d.pmax);
}

// (4.3): p = K_p e + K_i I (driver #1, before saturation).
template <typename T>
T Driver1Power(const BasicDriverParams<T>& d, const T& error, const T& integral) {
  return d.Kp * error + d.Ki * integral;
}

// (4.4): İ of driver #1: the error while unsaturated, zero while saturated.
template <typename T>
T Driver1IntegratorRate(const BasicDriverParams<T>& d, const T& power, const T& error) {
  if (power < d.pmax && power > -d.pmax) return error;
  return T(0.0);
}

// (4.16): p = K_p e + I (driver #2, before saturation).
template <typename T>
T Driver2Power(const BasicDriverParams<T>& d, const T& error, const T& integral) {
  return d.Kp * error + integral;
}

// (4.15): İ = K_i e + (p_sat − p) / K_b (driver #2).
template <typename T>
T Driver2IntegratorRate(const BasicDriverParams<T>& d, const T& error, const T& power,
                        const T& saturated_power) {
  return d.Ki * error + (saturated_power - power) / d.Kb;
}

// (5.9) and its driver #2 form: the integrator state that reproduces a measured power p at
// speed error e, I = (p − K_p e)/K_i (#1) or I = p − K_p e (#2).
template <typename T>
T Driver1IntegratorFromPower(const BasicDriverParams<T>& d, const T& power, const T& error) {
  return (power - d.Kp * error) / d.Ki;
}
template <typename T>
T Driver2IntegratorFromPower(const BasicDriverParams<T>& d, const T& power, const T& error) {
  return power - d.Kp * error;
}

}  // namespace longhaul::models
