// The closed loops (5.3) and (5.6) split at the saturation into smooth modes, on one piece of
// road with its terms precomputed: what the fast integrator steps with (fast_integrator.h).
//
// On a piece of constant slope θ and speed limit vlim the grade terms are a constant force
//   F_θ = C_roll m g cos θ + m g sin θ,
// so (5.2) with wheel power P is, with M = m + J_wheel/r_wheel², k = ½ CdAf ρ_a,
//   f_v = dv/ds = (P/v − F_θ − k (v − W)²) / (M v),    f_t = dt/ds = 1/v.
// The hard saturation makes the right-hand side non-smooth where |p| = p_max, so each side of
// that switch is integrated as its own smooth mode and the switch is located in between:
//
//   mode         P              dI/ds (#1, p = K_p e + K_i I)     dI/ds (#2, p = K_p e + I)
//   kFree        p              e/v                               K_i e/v
//   kHigh/kLow   ±p_max         0                                 (K_i e + (±p_max − p)/K_b)/v
//   kSlideHigh/  ±p_max         (K_p/K_i) f_v                     — (never: #2 is continuous)
//   kSlideLow
//
// with e = vlim − v. In every mode P and the numerator of dI/ds are affine in (v, I), so a mode
// on a piece is eight numbers (ModeCoefficients):
//   P = P_0 + P_v v + P_I I,    f_v = (P/v − F_θ − k (v − W)²)/(M v),
//   f_I = (q_0 + q_v v + q_I I)/v + q_f f_v,
// and the right-hand side is branch-free with one division (ModeDynamics).
//
// Sliding (#1 only). On the surface p = p_max (4.4) switches dI/ds between e/v (free) and 0
// (saturated). When both fields push p towards the surface (saturated: dp/ds = −K_p f_v < 0;
// free: dp/ds = −K_p f_v + K_i e/v > 0) the solution stays on it, with the Filippov rate that
// keeps p constant: K_i dI/ds = K_p f_v, between 0 and e/v. This is the limit of the thesis's
// Euler recursion as ds → 0 (it chatters across the surface with that mean rate); it is the
// normal case while accelerating at full power towards a higher limit.
//
// Each mode holds while its switching function g is positive:
//   kFree: p_max − |p|;  kHigh: p − p_max;  kLow: −p_max − p;
//   kSlideHigh: min(K_p f_v, K_i e/v − K_p f_v);  kSlideLow: min(−K_p f_v, K_p f_v − K_i e/v).
// All in W or W/m, continuous in the state, so a sign change within a step brackets the switch.
//
// ModeDynamics is templated on the scalar so a test can differentiate it with ceres::Jet.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "models/closed_loop.h"
#include "models/driver.h"
#include "models/truck.h"

namespace longhaul::prediction {

enum class LoopMode { kFree, kHigh, kLow, kSlideHigh, kSlideLow };

// The closed loop's constants, computed once per prediction.
struct FastLoopConstants {
  models::DriverModel model = models::DriverModel::kModel1;
  double inverse_mass = 0.0;  // 1/(m + J_wheel/r_wheel²) [1/kg]
  double air = 0.0;           // k = ½ CdAf ρ_a [kg/m]
  double wind = 0.0;          // W [m/s]
  double Kp = 0.0;
  double Ki = 0.0;
  double inverse_Kb = 0.0;  // 1/K_b [1/s] (driver #2)
  double pmax = 0.0;        // [W]
  double r_wheel = 0.0;     // [m]
  double power_I = 0.0;     // ∂p/∂I: K_i (#1) or 1 (#2)

  static FastLoopConstants From(const models::TruckParams& truck,
                                const models::DriverParams& driver, models::DriverModel model) {
    FastLoopConstants c;
    c.model = model;
    c.inverse_mass = 1.0 / models::EquivalentMass(truck);
    c.air = 0.5 * truck.CdAf * truck.rho_a;
    c.wind = truck.W;
    c.Kp = driver.Kp;
    c.Ki = driver.Ki;
    c.inverse_Kb = 1.0 / driver.Kb;
    c.pmax = driver.pmax;
    c.r_wheel = truck.r_wheel;
    c.power_I = model == models::DriverModel::kModel1 ? driver.Ki : 1.0;
    return c;
  }
};

// One piece of road as the loop sees it.
struct FastPieceTerms {
  double vlim = 0.0;         // [m/s]
  double grade_force = 0.0;  // F_θ = C_roll m g cos θ + m g sin θ [N]

  static FastPieceTerms From(const models::TruckParams& truck, double vlim, double cos_theta,
                             double sin_theta) {
    return {vlim, truck.m * truck.g * (truck.C_roll * cos_theta + sin_theta)};
  }
};

inline bool IsSlidingMode(LoopMode mode) {
  return mode == LoopMode::kSlideHigh || mode == LoopMode::kSlideLow;
}
// +1 for the upper limit's modes, −1 for the lower limit's, 0 for kFree.
inline double ModeSign(LoopMode mode) {
  if (mode == LoopMode::kHigh || mode == LoopMode::kSlideHigh) return 1.0;
  if (mode == LoopMode::kLow || mode == LoopMode::kSlideLow) return -1.0;
  return 0.0;
}

// The unsaturated power p of (5.5) or (5.8).
inline double LoopPower(const FastLoopConstants& c, const FastPieceTerms& piece, double v,
                        double I) {
  return c.Kp * (piece.vlim - v) + c.power_I * I;
}

// A mode on a piece (the header comment's affine form).
struct ModeCoefficients {
  double power0 = 0.0, power_v = 0.0, power_I = 0.0;  // P = P_0 + P_v v + P_I I [W]
  double rate0 = 0.0, rate_v = 0.0, rate_I = 0.0;     // q_0 + q_v v + q_I I
  double rate_slope = 0.0;                            // q_f
  double grade_force = 0.0;                           // F_θ [N]
};

inline ModeCoefficients Coefficients(const FastLoopConstants& c, const FastPieceTerms& piece,
                                     LoopMode mode) {
  ModeCoefficients m;
  m.grade_force = piece.grade_force;
  const double sign = ModeSign(mode);
  if (mode == LoopMode::kFree) {
    m.power0 = c.Kp * piece.vlim;
    m.power_v = -c.Kp;
    m.power_I = c.power_I;
  } else {
    m.power0 = sign * c.pmax;
  }
  if (c.model == models::DriverModel::kModel1) {
    if (mode == LoopMode::kFree) {
      m.rate0 = piece.vlim;  // e
      m.rate_v = -1.0;
    } else if (IsSlidingMode(mode)) {
      m.rate_slope = c.Kp / c.Ki;
    }
  } else if (mode == LoopMode::kFree) {
    m.rate0 = c.Ki * piece.vlim;  // K_i e
    m.rate_v = -c.Ki;
  } else {
    // K_i e + (±p_max − K_p e − I)/K_b
    m.rate0 = c.Ki * piece.vlim + (sign * c.pmax - c.Kp * piece.vlim) * c.inverse_Kb;
    m.rate_v = -c.Ki + c.Kp * c.inverse_Kb;
    m.rate_I = -c.inverse_Kb;
  }
  return m;
}

// d/ds of (v, I, t) in a mode (the table in the header comment), as three scalars.
template <typename T>
struct ModeRates {
  T v;  // f_v = dv/ds [1/s]
  T I;  // f_I = dI/ds
  T t;  // f_t = dt/ds = 1/v [s/m]
};
// With 1/v given (known from an earlier evaluation at the same speed): no division. Written so
// that the chain of dependent operations from v to the next stage is short (RK4's stages are
// serial): the resisting force and 1/(M v) are formed beside the division, and dI/ds takes
// f_v only in the sliding modes (q_f ≠ 0).
template <typename T>
inline ModeRates<T> ModeRatesAt(const FastLoopConstants& c, const ModeCoefficients& m, const T& v,
                                const T& I, const T& inverse_speed) {
  const T power = T(m.power0) + T(m.power_v) * v + T(m.power_I) * I;
  const T relative_air_speed = v - T(c.wind);
  const T resistance = T(m.grade_force) + T(c.air) * relative_air_speed * relative_air_speed;
  const T scale = T(c.inverse_mass) * inverse_speed;
  const T f_v = (power * inverse_speed - resistance) * scale;
  const T rate = (T(m.rate0) + T(m.rate_v) * v + T(m.rate_I) * I) * inverse_speed;
  const T f_I = m.rate_slope != 0.0 ? rate + T(m.rate_slope) * f_v : rate;
  return {f_v, f_I, inverse_speed};
}
template <typename T>
inline ModeRates<T> ModeRatesAt(const FastLoopConstants& c, const ModeCoefficients& m, const T& v,
                                const T& I) {
  return ModeRatesAt(c, m, v, I, T(T(1.0) / v));
}

// The same as a vector (v, I, t).
template <typename T>
Eigen::Matrix<T, 3, 1> ModeDynamics(const FastLoopConstants& c, const ModeCoefficients& m,
                                    const T& v, const T& I) {
  const ModeRates<T> rates = ModeRatesAt(c, m, v, I);
  Eigen::Matrix<T, 3, 1> out;
  out << rates.v, rates.I, rates.t;
  return out;
}

// ∂(f_v, f_I)/∂(v, I) of ModeDynamics, derived by hand (tests/prediction checks it against
// autodiff); `f` = ModeDynamics(v, I), whose 1/v spares every division. With u = v − W:
//   ∂f_v/∂v = (P_v/v − P/v² − 2 k u)/(M v) − f_v/v,       ∂f_v/∂I = P_I/(M v²)
//   ∂f_I/∂v = q_v/v − (f_I − q_f f_v)/v + q_f ∂f_v/∂v,    ∂f_I/∂I = q_I/v + q_f ∂f_v/∂I
inline Eigen::Matrix2d ModeJacobian(const FastLoopConstants& c, const ModeCoefficients& m, double v,
                                    double I, const Eigen::Vector3d& f) {
  const double f_v = f(0);
  const double f_I = f(1);
  const double inverse_speed = f(2);
  const double power = m.power0 + m.power_v * v + m.power_I * I;
  const double u = v - c.wind;
  Eigen::Matrix2d J;
  J(0, 0) = (m.power_v * inverse_speed - power * inverse_speed * inverse_speed - 2.0 * c.air * u) *
                c.inverse_mass * inverse_speed -
            f_v * inverse_speed;
  J(0, 1) = m.power_I * c.inverse_mass * inverse_speed * inverse_speed;
  J(1, 0) = m.rate_v * inverse_speed - (f_I - m.rate_slope * f_v) * inverse_speed +
            m.rate_slope * J(0, 0);
  J(1, 1) = m.rate_I * inverse_speed + m.rate_slope * J(0, 1);
  return J;
}

// The largest |eigenvalue| of a 2 × 2 matrix [1/m]: the fastest rate of the loop in space.
inline double SpectralRadius(const Eigen::Matrix2d& J) {
  const double half_trace = 0.5 * (J(0, 0) + J(1, 1));
  const double determinant = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
  const double discriminant = half_trace * half_trace - determinant;
  if (discriminant >= 0.0) return std::abs(half_trace) + std::sqrt(discriminant);
  return std::sqrt(determinant);  // complex pair: |λ|² = det
}

// The switching function of `mode` (positive while the mode holds; header comment); `f` is
// ModeDynamics of the mode at (v, I) (the sliding modes need its f_v and 1/v).
inline double SwitchingFunction(const FastLoopConstants& c, const FastPieceTerms& piece,
                                LoopMode mode, double v, double I, const Eigen::Vector3d& f) {
  switch (mode) {
    case LoopMode::kFree:
      return c.pmax - std::abs(LoopPower(c, piece, v, I));
    case LoopMode::kHigh:
      return LoopPower(c, piece, v, I) - c.pmax;
    case LoopMode::kLow:
      return -c.pmax - LoopPower(c, piece, v, I);
    case LoopMode::kSlideHigh:
    case LoopMode::kSlideLow: {
      const double sign = ModeSign(mode);
      const double push = c.Kp * f(0);
      const double integrate = c.Ki * (piece.vlim - v) * f(2);
      return std::min(sign * push, sign * (integrate - push));
    }
  }
  return 0.0;
}

// The mode on the surface |p| = p_max with sign `sign`, from the two fields there:
//   saturated field leaves the surface outwards:  sign·dp/ds|sat  = −sign K_p f_v > 0
//   free field leaves it inwards:                 sign·dp/ds|free = sign (−K_p f_v + e_I) < 0
// with e_I = K_i e/v (the rate of the integral term, both drivers) and f_v the saturated one.
// Driver #2's field is continuous across the surface, so the sign of its dp/ds decides. For
// driver #1: saturated if only the saturated field leaves, free if only the free field leaves,
// sliding if neither does (both push towards the surface; impossible with K_i = 0), and
// `previous` (or saturated) if both leave (a repelling surface, where either continuation is a
// solution).
inline LoopMode SurfaceMode(const FastLoopConstants& c, const FastPieceTerms& piece, double sign,
                            double v, double I, LoopMode previous) {
  const LoopMode saturated = sign > 0.0 ? LoopMode::kHigh : LoopMode::kLow;
  const LoopMode sliding = sign > 0.0 ? LoopMode::kSlideHigh : LoopMode::kSlideLow;
  const Eigen::Vector3d f = ModeDynamics(c, Coefficients(c, piece, saturated), v, I);
  const double push = c.Kp * f(0);
  const double integrate = c.Ki * (piece.vlim - v) * f(2);
  if (c.model == models::DriverModel::kModel2) {
    return sign * (integrate - push) > 0.0 ? saturated : LoopMode::kFree;
  }
  const bool saturated_leaves = -sign * push > 0.0;
  const bool free_leaves = sign * (integrate - push) < 0.0;
  if (saturated_leaves && free_leaves) {
    return previous == LoopMode::kFree ? LoopMode::kFree : saturated;
  }
  if (saturated_leaves) return saturated;
  if (free_leaves || c.Ki == 0.0) return LoopMode::kFree;
  return sliding;
}

// A state counts as on the surface |p| = p_max when within this fraction of p_max of it (the
// switch location leaves it within ~1e-12 p_max; a sliding state drifts by rounding only).
inline constexpr double kSurfaceBand = 1e-9;

// The mode of a state (at the start, or on a new piece of road where p may have jumped).
inline LoopMode ClassifyMode(const FastLoopConstants& c, const FastPieceTerms& piece, double v,
                             double I, LoopMode previous) {
  const double p = LoopPower(c, piece, v, I);
  const double band = kSurfaceBand * c.pmax;
  if (p > c.pmax + band) return LoopMode::kHigh;
  if (p < -c.pmax - band) return LoopMode::kLow;
  if (std::abs(p) < c.pmax - band) return LoopMode::kFree;
  return SurfaceMode(c, piece, p > 0.0 ? 1.0 : -1.0, v, I, previous);
}

// The mode after `mode`'s switching function reached zero at (v, I).
inline LoopMode ModeAfterSwitch(const FastLoopConstants& c, const FastPieceTerms& piece,
                                LoopMode mode, double v, double I) {
  if (IsSlidingMode(mode)) {
    // Which of the two conditions ended the sliding: K_p f_v → 0 (the saturated field now
    // leaves: saturated) or K_i e/v − K_p f_v → 0 (the free field now leaves: free).
    const double sign = ModeSign(mode);
    const Eigen::Vector3d f = ModeDynamics(c, Coefficients(c, piece, mode), v, I);
    const double push = c.Kp * f(0);
    const double integrate = c.Ki * (piece.vlim - v) * f(2);
    if (sign * push <= sign * (integrate - push)) {
      return sign > 0.0 ? LoopMode::kHigh : LoopMode::kLow;
    }
    return LoopMode::kFree;
  }
  const double p = LoopPower(c, piece, v, I);
  const double sign = mode == LoopMode::kFree ? (p > 0.0 ? 1.0 : -1.0) : ModeSign(mode);
  const LoopMode next = SurfaceMode(c, piece, sign, v, I, mode);
  // The field that brought the state here cannot take it back: free reached the surface, so the
  // next mode is saturated or sliding; a saturated mode fell back to it, so free or sliding.
  if (next == mode) {
    if (mode == LoopMode::kFree) return sign > 0.0 ? LoopMode::kHigh : LoopMode::kLow;
    return LoopMode::kFree;
  }
  return next;
}

}  // namespace longhaul::prediction
