// Saturation of the driver's wheel power.
//
//   (4.5)   sat(x) = p_max if x > p_max;  x if −p_max ≤ x ≤ p_max;  −p_max if x < −p_max
//   (4.17)  sat_a(p) ≈ (p + p_max)·atan(a (p + p_max))/π − (p − p_max)·atan(a (p − p_max))/π
//
// The smooth form (4.17) is differentiable everywhere and tends to (4.5) as a → ∞; the thesis
// uses a = 5·10⁻⁶ 1/W (Fig. 4.6). It is used where a solver or a linearization needs derivatives
// (closed-loop driver MHE, first-order uncertainty propagation).
#pragma once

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

}  // namespace longhaul::models
