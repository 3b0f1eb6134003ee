// Saturation of the driver's wheel power.
//
//   (4.5)   sat(x) = p_max if x > p_max;  x if −p_max ≤ x ≤ p_max;  −p_max if x < −p_max
//   (4.17)  sat_a(p) ≈ (p + p_max)·atan(a (p + p_max))/π − (p − p_max)·atan(a (p − p_max))/π
//
// The smooth form (4.17) is differentiable everywhere and tends to (4.5) as a → ∞; the thesis
// uses a = 5·10⁻⁶ 1/W (Fig. 4.6). It is used where a solver or a linearization needs derivatives
// (closed-loop driver MHE, first-order uncertainty propagation).
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

namespace longhaul::models {

// How a closed loop saturates the driver's power.
enum class Saturation {
  kHard,    // (4.5)
  kSmooth,  // (4.17) with the driver's smoothness a
};

// (4.5), with limits ±p_max [W].
template <typename T>
T HardSaturation(const T& power, const T& p_max) {
  if (power > p_max) return p_max;
  if (power < -p_max) return -p_max;
  return power;
}

// (4.17), with smoothness a [1/W].
template <typename T>
T SmoothSaturation(const T& power, const T& p_max, const T& a) {
  using std::atan;
  const T inv_pi(1.0 / std::numbers::pi);
  const T upper = power + p_max;
  const T lower = power - p_max;
  return upper * atan(a * upper) * inv_pi - lower * atan(a * lower) * inv_pi;
}

// (4.17) with its slope, for linearizations that need both (the driver MHE, issue 14):
//   dsat_a/dp = [atan(a(p + p_max)) − atan(a(p − p_max))
//                + a(p + p_max)/(1 + a²(p + p_max)²) − a(p − p_max)/(1 + a²(p − p_max)²)] / π.
// The value is SmoothSaturation's, the same operations in the same order.
template <typename T>
struct SaturationWithSlope {
  T value;  // sat_a(p) [W]
  T slope;  // dsat_a/dp [-], in (0, 1]
};

template <typename T>
SaturationWithSlope<T> SmoothSaturationWithSlope(const T& power, const T& p_max, const T& a) {
  using std::atan;
  const T inv_pi(1.0 / std::numbers::pi);
  const T upper = power + p_max;
  const T lower = power - p_max;
  const T scaled_upper = a * upper;
  const T scaled_lower = a * lower;
  const T atan_upper = atan(scaled_upper);
  const T atan_lower = atan(scaled_lower);
  SaturationWithSlope<T> out;
  out.value = upper * atan_upper * inv_pi - lower * atan_lower * inv_pi;
  out.slope = (atan_upper - atan_lower + scaled_upper / (T(1.0) + scaled_upper * scaled_upper) -
               scaled_lower / (T(1.0) + scaled_lower * scaled_lower)) *
              inv_pi;
  return out;
}

// The inverse of (4.17) on doubles: the p with sat_a(p) = y, for |y| < p_max (sat_a maps the
// real line onto (−p_max, p_max), increasing). Newton's method from p = y; y at or beyond the
// limits is first moved 1/(π a)·1e-3 inside them. Used to start a smooth-saturated loop from a
// measured power by (5.9).
inline double SmoothSaturationInverse(double y, double p_max, double a) {
  const double inside = 1e-3 / (std::numbers::pi * a);
  y = std::clamp(y, -p_max + inside, p_max - inside);
  double p = y;
  for (int i = 0; i < 100; ++i) {
    const double upper = a * (p + p_max), lower = a * (p - p_max);
    const double slope =
        (std::atan(upper) - std::atan(lower)) / std::numbers::pi +
        (upper / (1.0 + upper * upper) - lower / (1.0 + lower * lower)) / std::numbers::pi;
    const double step = (SmoothSaturation(p, p_max, a) - y) / slope;
    p -= step;
    if (std::abs(step) <= 1e-9 * (1.0 + std::abs(p))) break;
  }
  return p;
}

}  // namespace longhaul::models
