// The truck model of Chapter 2 and its power-input and space-domain forms.
//
// A moving mass on an inclined plane driven through one lumped wheel:
//
//   (2.1)  F_d − F_r − F_a − m g sin θ = m s̈,
//          F_r = C_roll m g cos θ,  F_a = ½ C_d ρ_a A_f (v − W)²
//   (2.2)  τ − F_d r_wheel − J_wheel ω̇ = 0,   ω̇ = s̈ / r_wheel
//   (2.4)  ṡ = v
//          v̇ = (τ / r_wheel − C_roll m g cos θ − ½ C_d ρ_a A_f (v − W)² − m g sin θ)
//              / (m + J_wheel / r_wheel²)
//   (4.1)  τ = p r_wheel / v      (wheel power p instead of torque)
//   (4.2)  v̇ = (p / v − C_roll m g cos θ − ½ C_d ρ_a A_f (v − W)² − m g sin θ)
//              / (m + J_wheel / r_wheel²)
//   (5.1)  dv/ds = v̇ / v
//   (5.2)  dv/ds = (p / v − C_roll m g cos θ − ½ C_d ρ_a A_f (v − W)² − m g sin θ)
//              / ((m + J_wheel / r_wheel²) v)
//
// Standstill (issue 21): (2.4) describes a rolling truck. A truck that stands is held by its
// brakes, which supply whatever force keeps it standing (up to their capacity, which a log does
// not tell), so neither the rolling resistance nor any other force moves it. Over a time step of
// which the truck rolls the fraction φ ∈ [0, 1] (0: it stands throughout, 1: it rolls
// throughout), the speed changes by φ times the rolling truck's change:
//   (2.4s) ṡ = v,  v̇ = φ·(τ / r_wheel − C_roll m g cos θ − ½ C_d ρ_a A_f (v − W)² − m g sin θ)
//                       / (m + J_wheel / r_wheel²)
// φ is a property of the data (problems/model_sampling.h derives it from the measured speeds
// with kStandstillSpeed, or reads it from the log), never of the estimated state: it is not
// differentiated, the model stays smooth in every variable that is, and its Jacobians are φ times
// those of (2.4). A step that stands (φ = 0) has v̇ = 0 whatever ρ: it carries no information on
// the resistances, in any estimator.
//
// Units: SI. s [m], v [m/s], τ [Nm], p [W], θ [rad] (positive uphill), W [m/s].
// Every function is templated on the scalar so that the same code serves double, ceres::Jet
// (autodiff) and any other scalar with the usual arithmetic and cos/sin/sqrt overloads.
#pragma once

#include <Eigen/Core>

#include "models/slope_trig.h"

namespace longhaul::models {

// The truck's parameters (Table 6.1 defaults). C_d and A_f enter the model only through their
// product, so the model carries the drag area CdAf = C_d·A_f (Table 6.1: 0.53 · 9.0 m²).
template <typename T>
struct BasicTruckParams {
  T m = T(35737.0);        // mass [kg]
  T J_wheel = T(14.0);     // lumped wheel inertia [kg m²]
  T r_wheel = T(0.49);     // wheel radius [m]
  T CdAf = T(0.53 * 9.0);  // drag area C_d·A_f [m²]
  T C_roll = T(4.8e-3);    // rolling resistance coefficient [-]
  T rho_a = T(1.18);       // air density [kg/m³]
  T g = T(9.82);           // gravitational acceleration [m/s²]
  T W = T(5.0);            // wind speed along the direction of travel [m/s]

  // The same parameters in another scalar type (e.g. double → ceres::Jet).
  template <typename U>
  BasicTruckParams<U> Cast() const {
    BasicTruckParams<U> out;
    out.m = U(m);
    out.J_wheel = U(J_wheel);
    out.r_wheel = U(r_wheel);
    out.CdAf = U(CdAf);
    out.C_roll = U(C_roll);
    out.rho_a = U(rho_a);
    out.g = U(g);
    out.W = U(W);
    return out;
  }
};
using TruckParams = BasicTruckParams<double>;

// Table 6.1 values of the two factors of the drag area, for files and reports.
inline constexpr double kTable61FrontArea = 9.0;   // A_f [m²]
inline constexpr double kTable61DragCoeff = 0.53;  // C_d [-]

// The truck's position and speed, x = (s, v).
template <typename T>
using TruckState = Eigen::Matrix<T, 2, 1>;

// The speed at or below which a measured truck stands [m/s]: 0.36 km/h, below any rolling speed
// a drive log holds outside a stop (VECTO writes exactly 0 at its stops and ≥ 0.5 m/s in the
// first second of a launch), and well above a speed sensor's resolution at rest.
inline constexpr double kStandstillSpeed = 0.1;

// m + J_wheel / r_wheel²: the mass with the wheel's rotating inertia lumped in [kg].
template <typename T>
T EquivalentMass(const BasicTruckParams<T>& p) {
  return p.m + p.J_wheel / (p.r_wheel * p.r_wheel);
}

// F_r + F_a + m g sin θ of (2.1) with the slope given by cos θ and sin θ [N].
template <typename T>
T ResistanceForceOnSlope(const BasicTruckParams<T>& p, const T& v, const T& cos_theta,
                         const T& sin_theta) {
  const T relative_air_speed = v - p.W;
  return p.C_roll * p.m * p.g * cos_theta +
         T(0.5) * p.CdAf * p.rho_a * relative_air_speed * relative_air_speed +
         p.m * p.g * sin_theta;
}

// F_r + F_a + m g sin θ of (2.1): every force that opposes the motion [N].
template <typename T>
T ResistanceForce(const BasicTruckParams<T>& p, const T& v, const T& theta) {
  using std::cos;
  using std::sin;
  return ResistanceForceOnSlope(p, v, T(cos(theta)), T(sin(theta)));
}

// v̇ of (2.4) for wheel torque tau with the slope given by cos θ and sin θ [m/s²] (for callers
// that have them: the MHE's defect at the slope's models::SlopeSinCos, issue 14).
template <typename T>
T TruckAccelerationOnSlope(const BasicTruckParams<T>& p, const T& v, const T& tau,
                           const T& cos_theta, const T& sin_theta) {
  return (tau / p.r_wheel - ResistanceForceOnSlope(p, v, cos_theta, sin_theta)) / EquivalentMass(p);
}

// v̇ of (2.4) for wheel torque tau [m/s²].
template <typename T>
T TruckAcceleration(const BasicTruckParams<T>& p, const T& v, const T& tau, const T& theta) {
  return (tau / p.r_wheel - ResistanceForce(p, v, theta)) / EquivalentMass(p);
}

// (2.4): ẋ = (ṡ, v̇) for x = (s, v).
template <typename T>
TruckState<T> TruckDynamics(const BasicTruckParams<T>& p, const TruckState<T>& x, const T& tau,
                            const T& theta) {
  TruckState<T> xdot;
  xdot(0) = x(1);
  xdot(1) = TruckAcceleration(p, x(1), tau, theta);
  return xdot;
}

// (2.4s): ẋ = (v, φ·v̇) over a step of which the truck rolls the fraction `rolling` = φ.
template <typename T>
TruckState<T> TruckDynamicsRolling(const BasicTruckParams<T>& p, const TruckState<T>& x,
                                   const T& tau, const T& theta, double rolling) {
  TruckState<T> xdot;
  xdot(0) = x(1);
  xdot(1) = T(rolling) * TruckAcceleration(p, x(1), tau, theta);
  return xdot;
}

// v̇ of (2.4) with its partial derivatives, for solvers that need the Jacobian of the model at
// the cost of one evaluation (the MHE's linearization, issue 14). With F_v = m g (C_roll cos θ +
// sin θ) + ½ CdAf ρ_a (v − W)² and M = m + J_wheel / r_wheel²:
//   ∂v̇/∂v = −CdAf ρ_a (v − W) / M          ∂v̇/∂τ = 1 / (r_wheel M)
//   ∂v̇/∂θ = m g (C_roll sin θ − cos θ) / M ∂v̇/∂C_roll = −m g cos θ / M
//   ∂v̇/∂CdAf = −½ ρ_a (v − W)² / M         ∂v̇/∂W = CdAf ρ_a (v − W) / M
//   ∂v̇/∂m = −(g (C_roll cos θ + sin θ) + v̇) / M   (m enters M and the gravity and rolling
//           terms: ∂/∂m of N/M with N = τ/r − m g (C_roll cos θ + sin θ) − ½ CdAf ρ_a (v − W)²
//           is (−g (C_roll cos θ + sin θ) M − N) / M², and N / M = v̇; issue 21)
// The value is TruckAccelerationOnSlope's at SlopeSinCos(θ) (models/slope_trig.h: within one ulp
// of the library's cos and sin, so the value is TruckAcceleration's to the rounding of the force
// balance). The value and derivatives are checked against automatic differentiation of
// TruckAcceleration (tests/models/test_truck.cc).
template <typename T>
struct TruckAccelerationPartials {
  T value;     // v̇ [m/s²]
  T d_v;       // [1/s]
  T d_tau;     // [1/(kg m)]
  T d_theta;   // [m/s²]
  T d_C_roll;  // [m/s²]
  T d_CdAf;    // [1/(m s²)]
  T d_W;       // [1/s]
  T d_m;       // [m/(kg s²)]
};

template <typename T>
TruckAccelerationPartials<T> TruckAccelerationWithPartials(const BasicTruckParams<T>& p, const T& v,
                                                           const T& tau, const T& theta) {
  const SinCos<T> slope = SlopeSinCos(theta);
  const T& cos_theta = slope.cos;
  const T& sin_theta = slope.sin;
  const T relative_air_speed = v - p.W;
  const T resistance = ResistanceForceOnSlope(p, v, cos_theta, sin_theta);
  const T inverse_mass = T(1.0) / EquivalentMass(p);
  const T air = p.CdAf * p.rho_a * relative_air_speed * inverse_mass;
  TruckAccelerationPartials<T> out;
  out.value = (tau / p.r_wheel - resistance) / EquivalentMass(p);
  out.d_v = -air;
  out.d_tau = inverse_mass / p.r_wheel;
  out.d_theta = p.m * p.g * (p.C_roll * sin_theta - cos_theta) * inverse_mass;
  out.d_C_roll = -p.m * p.g * cos_theta * inverse_mass;
  out.d_CdAf = T(-0.5) * p.rho_a * relative_air_speed * relative_air_speed * inverse_mass;
  out.d_W = air;
  out.d_m = -(p.g * (p.C_roll * cos_theta + sin_theta) + out.value) * inverse_mass;
  return out;
}

// v̇ of (4.2) for wheel power [W] with the slope given by cos θ and sin θ (for callers that have
// them: the driver MHE's closed loop at the slope's models::SlopeSinCos, issue 14).
template <typename T>
T TruckAccelerationFromPowerOnSlope(const BasicTruckParams<T>& p, const T& v, const T& power,
                                    const T& cos_theta, const T& sin_theta) {
  return (power / v - ResistanceForceOnSlope(p, v, cos_theta, sin_theta)) / EquivalentMass(p);
}

// v̇ of (4.2) for wheel power [W]; undefined at v = 0 (callers keep v above a floor).
template <typename T>
T TruckAccelerationFromPower(const BasicTruckParams<T>& p, const T& v, const T& power,
                             const T& theta) {
  using std::cos;
  using std::sin;
  return TruckAccelerationFromPowerOnSlope(p, v, power, T(cos(theta)), T(sin(theta)));
}

// (4.1): wheel torque from wheel power, τ = p r_wheel / v [Nm].
template <typename T>
T TorqueFromPower(const BasicTruckParams<T>& p, const T& v, const T& power) {
  return power * p.r_wheel / v;
}

// (5.2): dv/ds for wheel power [1/s].
template <typename T>
T TruckSpeedSlope(const BasicTruckParams<T>& p, const T& v, const T& power, const T& theta) {
  return TruckAccelerationFromPower(p, v, power, theta) / v;
}

// The wheel torque that holds speed v on slope θ: v̇ = 0 in (2.4),
// τ = r_wheel·(F_r + F_a + m g sin θ).
template <typename T>
T SteadyStateTorque(const BasicTruckParams<T>& p, const T& v, const T& theta) {
  return p.r_wheel * ResistanceForce(p, v, theta);
}

}  // namespace longhaul::models
