// The PI driver models of Chapter 4 (models/driver.h) and the saturations (models/saturation.h):
// Jacobians of (4.3), (4.15)–(4.17) through the shared checker, the anti-windup of both
// drivers, the inverses (5.9), and the convergence of the smooth saturation to the hard one.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "models/driver.h"
#include "models/integrators.h"
#include "models/saturation.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using models::BasicDriverParams;
using models::Driver1IntegratorFromPower;
using models::Driver1IntegratorRate;
using models::Driver1Power;
using models::Driver2IntegratorFromPower;
using models::Driver2IntegratorRate;
using models::Driver2Power;
using models::DriverParams;
using models::HardSaturation;
using models::Rk4Step;
using models::SaturatePower;
using models::Saturation;
using models::SmoothSaturation;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using test_support::JacobianCheckResult;

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Powers are ~1e5 W: the typical magnitude for the checker's steps and tolerances, so that a
// power near 0 W is still stepped on the scale of the saturation (see jacobian_check.h).
constexpr double kPowerScale = 1e5;

// (4.17) with respect to x = (p, p_max, a).
TEST(SaturationJacobian, SmoothSaturation) {
  const auto functor = []<typename T>(const Eigen::Matrix<T, 3, 1>& x) -> T {
    return SmoothSaturation(x(0), x(1), x(2));
  };
  JacobianCheckOptions options;
  options.name = "SmoothSaturation (4.17)";
  options.row_names = {"p_sat"};
  options.col_names = {"p", "p_max", "a"};
  // a ≈ 5e-6 1/W is stepped on its own scale, not on 1 (see jacobian_check.h).
  options.variable_scales = {kPowerScale, kPowerScale, 1e-6};
  options.output_scales = {kPowerScale};
  const DriverParams d;
  for (const double power : {-5e5, -3.5e5, -1e5, 0.0, 1e5, 3.4e5, 3.5e5, 6e5}) {
    const Eigen::Vector3d x(power, d.pmax, d.smoothness);
    const JacobianCheckResult result = CheckJacobian(functor, x, options);
    EXPECT_TRUE(result.ok) << "p = " << power << ": " << result.report;
  }
}

// Driver #1 (4.3)–(4.4) at an unsaturated point, x = (v, I, K_p, K_i), v_ref fixed:
// outputs p, p_sat (smooth (4.17)) and İ.
TEST(DriverJacobian, Driver1PowerAndIntegratorRate) {
  constexpr double kSpeedReference = 22.05;
  const auto functor = [&]<typename T>(const Eigen::Matrix<T, 4, 1>& x) -> Eigen::Matrix<T, 3, 1> {
    BasicDriverParams<T> d = DriverParams{}.Cast<T>();
    d.Kp = x(2);
    d.Ki = x(3);
    const T error = T(kSpeedReference) - x(0);
    const T power = Driver1Power(d, error, x(1));
    Eigen::Matrix<T, 3, 1> out;
    out << power, SaturatePower(d, power, Saturation::kSmooth),
        Driver1IntegratorRate(d, power, error);
    return out;
  };
  const DriverParams d;
  const double speed = 22.0;
  // I of (5.9) for p = 1e5 W at e = 0.05 m/s: well inside ±p_max, so (4.4) is smooth here.
  const double integral = Driver1IntegratorFromPower(d, 1e5, kSpeedReference - speed);
  Eigen::Vector4d x(speed, integral, d.Kp, d.Ki);
  JacobianCheckOptions options;
  options.name = "Driver #1 (4.3)-(4.4)";
  options.row_names = {"p", "p_sat", "Idot"};
  options.col_names = {"v", "I", "Kp", "Ki"};
  const JacobianCheckResult result = CheckJacobian(functor, x, options);
  EXPECT_TRUE(result.ok) << result.report;
}

// Driver #2 (4.15)–(4.16) with the smooth saturation (4.17), x = (v, I, K_p, K_i, K_b):
// outputs p, p_sat and İ, unsaturated, saturated above and below.
TEST(DriverJacobian, Driver2PowerAndIntegratorRateWithSmoothSaturation) {
  constexpr double kSpeedReference = 22.05;
  const auto functor = [&]<typename T>(const Eigen::Matrix<T, 5, 1>& x) -> Eigen::Matrix<T, 3, 1> {
    BasicDriverParams<T> d = DriverParams{}.Cast<T>();
    d.Kp = x(2);
    d.Ki = x(3);
    d.Kb = x(4);
    const T error = T(kSpeedReference) - x(0);
    const T power = Driver2Power(d, error, x(1));
    const T saturated = SaturatePower(d, power, Saturation::kSmooth);
    Eigen::Matrix<T, 3, 1> out;
    out << power, saturated, Driver2IntegratorRate(d, error, power, saturated);
    return out;
  };
  JacobianCheckOptions options;
  options.name = "Driver #2 (4.15)-(4.17)";
  options.row_names = {"p", "p_sat", "Idot"};
  options.col_names = {"v", "I", "Kp", "Ki", "Kb"};
  options.variable_scales = {1.0, kPowerScale, 1.0, 1.0, 1.0};
  options.output_scales = {kPowerScale, kPowerScale, kPowerScale};
  const DriverParams d;
  const double speed = 22.0;
  for (const double power : {1e5, 4.5e5, -4e5}) {
    const double integral = Driver2IntegratorFromPower(d, power, kSpeedReference - speed);
    Eigen::Matrix<double, 5, 1> x;
    x << speed, integral, d.Kp, d.Ki, d.Kb;
    const JacobianCheckResult result = CheckJacobian(functor, x, options);
    EXPECT_TRUE(result.ok) << "p = " << power << ": " << result.report;
  }
}

// (4.4): İ is exactly e while |p| < p_max and exactly 0 while saturated (the function returns
// its argument or the literal 0, so exact comparisons are meant).
TEST(Driver1, IntegratorStopsWhileSaturated) {
  const DriverParams d;
  const double error = 0.3;
  EXPECT_EQ(Driver1IntegratorRate(d, 1e5, error), error);
  EXPECT_EQ(Driver1IntegratorRate(d, -1e5, error), error);
  EXPECT_EQ(Driver1IntegratorRate(d, d.pmax * 1.01, error), 0.0);
  EXPECT_EQ(Driver1IntegratorRate(d, -d.pmax * 1.01, -error), 0.0);
  // A saturated driver: p from the speed error alone already exceeds p_max.
  const double large_error = 1.0;
  const double power = Driver1Power(d, large_error, 0.0);
  ASSERT_GT(power, d.pmax);
  EXPECT_EQ(Driver1IntegratorRate(d, power, large_error), 0.0);
  EXPECT_EQ(HardSaturation(power, d.pmax), d.pmax);
}

// (5.9) and its driver #2 form reproduce the measured power: p − (K_p e + K_i I(p, e)) is the
// rounding of three operations on terms of size |p| + |K_p e|, so 8 ulps of that scale.
constexpr double kInverseUlps = 8.0;

TEST(DriverInverse, IntegratorFromPowerReproducesThePower) {
  const DriverParams d;
  for (const double power : {-2e5, 0.0, 1e5, 3e5}) {
    for (const double error : {-0.3, 0.0, 0.05, 0.4}) {
      const double tolerance = kInverseUlps * kEps * (std::abs(power) + std::abs(d.Kp * error));
      EXPECT_NEAR(Driver1Power(d, error, Driver1IntegratorFromPower(d, power, error)), power,
                  tolerance);
      EXPECT_NEAR(Driver2Power(d, error, Driver2IntegratorFromPower(d, power, error)), power,
                  tolerance);
    }
  }
}

// Unsaturated, the back-calculation term of (4.15) vanishes: with the hard saturation p_sat is
// p itself, so İ = K_i e exactly.
TEST(Driver2, UnsaturatedBackCalculationVanishes) {
  const DriverParams d;
  const double error = 0.05;
  const double power = Driver2Power(d, error, 5e4);
  ASSERT_LT(std::abs(power), d.pmax);
  const double saturated = SaturatePower(d, power, Saturation::kHard);
  EXPECT_EQ(saturated, power);
  EXPECT_EQ(Driver2IntegratorRate(d, error, power, saturated), d.Ki * error);
}

// Saturated above with a constant speed error e > 0 and the hard saturation, (4.15) is linear:
//   İ = K_i e + (p_max − K_p e − I) / K_b,
// so I(t) = I* + (I(0) − I*) exp(−t/K_b) with I* = p_max − K_p e + K_b K_i e: the power settles
// at p* = p_max + K_b K_i e. Back-calculation pulls I back: a small K_b (a short time constant)
// keeps the wind-up excess p − p_max small, a large K_b lets it grow like K_i e t.
TEST(Driver2, BackCalculationPullsTheIntegratorBackWhileSaturated) {
  const double error = 0.5;  // K_p e ≈ 3.8e5 W > p_max: saturated from the start
  const double duration = 2.0;
  const double step = 1e-3;  // RK4 with h/K_b ≤ 0.01: relative error ~ (h/K_b)⁴/120 ≈ 1e-10
  // The RK4 solution matches the exponential to 1e-8 of the excess' scale K_i e K_b (well above
  // the ~1e-10 truncation and the ~1e-12 relative roundoff of 2000 steps).
  constexpr double kSolutionRelativeTolerance = 1e-8;
  std::vector<double> excess;
  for (const double kb : {0.1, 10.0}) {
    DriverParams d;
    d.Kb = kb;
    const auto rate = [&](double, const Eigen::Matrix<double, 1, 1>& integral) {
      const double power = Driver2Power(d, error, integral(0));
      return Eigen::Matrix<double, 1, 1>(
          Driver2IntegratorRate(d, error, power, SaturatePower(d, power, Saturation::kHard)));
    };
    Eigen::Matrix<double, 1, 1> integral(0.0);
    for (int k = 0; k < static_cast<int>(std::lround(duration / step)); ++k) {
      ASSERT_GT(Driver2Power(d, error, integral(0)), d.pmax) << "left saturation";
      integral = Rk4Step(rate, integral, step);
    }
    const double settled = d.pmax - d.Kp * error + kb * d.Ki * error;  // I*
    const double analytic = settled + (0.0 - settled) * std::exp(-duration / kb);
    EXPECT_NEAR(integral(0), analytic, kSolutionRelativeTolerance * d.Ki * error * kb);
    excess.push_back(Driver2Power(d, error, integral(0)) - d.pmax);
  }
  // K_b = 0.1 s: settled, excess = K_b K_i e ≈ 1.3e4 W. K_b = 10 s: still winding up,
  // excess ≈ 2.4e5 W. The small back-calculation gain holds the wind-up ten times lower.
  const DriverParams d;
  EXPECT_NEAR(excess[0], 0.1 * d.Ki * error, 1e-3 * 0.1 * d.Ki * error);
  EXPECT_LT(10.0 * excess[0], excess[1]);
}

// max over p ∈ [−2 p_max, 2 p_max] of |sat_a(p) − sat(p)|.
double MaxSaturationError(double a, double pmax) {
  constexpr int kIntervals = 4000;  // step p_max/1000, so ±p_max (the kinks) are grid points
  double worst = 0.0;
  for (int k = 0; k <= kIntervals; ++k) {
    const double power = -2.0 * pmax + k * (4.0 * pmax / kIntervals);
    worst =
        std::max(worst, std::abs(SmoothSaturation(power, pmax, a) - HardSaturation(power, pmax)));
  }
  return worst;
}

// The bound: with g(q) = q atan(a q)/π − |q|/2 = −(1/(π a))·z atan(1/z), z = a|q|, and
// z atan(1/z) ∈ [0, 1), every g lies in (−1/(π a), 0]. Since sat(p) = (|p + p_max| − |p −
// p_max|)/2,
//   sat_a(p) − sat(p) = g(p + p_max) − g(p − p_max),   so |sat_a − sat| < 1/(π a).
// The bound is attained at the kinks p = ±p_max as a p_max → ∞ (g(0) = 0, g(2 p_max) → −1/(π a)).
TEST(SmoothSaturation, TendsToTheHardSaturationAsOneOverA) {
  const DriverParams d;
  const std::vector<double> smoothness = {1e-6, 1e-5, 1e-4, 1e-3};
  // Roundoff of (4.17): two products of size ~p_max whose difference is taken, ~1e-10 W.
  const double roundoff = 16.0 * kEps * 2.0 * d.pmax;
  double previous = std::numeric_limits<double>::infinity();
  for (const double a : smoothness) {
    const double error = MaxSaturationError(a, d.pmax);
    EXPECT_LT(error, previous) << "a = " << a;
    EXPECT_LE(error * a, 1.0 / std::numbers::pi + roundoff * a) << "a = " << a;
    previous = error;
  }
  // At a = 1e-3, a p_max = 350: the bound is tight, the error is 1/(π a) ≈ 318 W to within
  // z atan(1/z) at z = 700 (1 − 1/(3 z²) ≈ 1 − 7e-7), i.e. 0.1 % is ample.
  constexpr double kTightness = 1e-3;
  const double a = smoothness.back();
  EXPECT_NEAR(MaxSaturationError(a, d.pmax) * a, 1.0 / std::numbers::pi,
              kTightness / std::numbers::pi);
  // sat_a(0) = 0 and sat_a is odd: (4.17) is antisymmetric in p by construction.
  EXPECT_NEAR(SmoothSaturation(0.0, d.pmax, d.smoothness), 0.0, roundoff);
  EXPECT_NEAR(SmoothSaturation(-2e5, d.pmax, d.smoothness),
              -SmoothSaturation(2e5, d.pmax, d.smoothness), roundoff);
}

// The inverse of (4.17) gives back p: sat_a(inverse(sat_a(p))) = sat_a(p) to 1e-6 W, and p itself
// to 1e-6 relative where sat_a is not flat (|p| ≤ 2 p_max; beyond, sat_a's slope ~1e-2 turns
// the 1e-9 W rounding into larger changes of p, which then no longer matter).
TEST(SmoothSaturation, InverseGivesThePowerBack) {
  const DriverParams d;
  for (double p = -2.0 * d.pmax; p <= 2.0 * d.pmax; p += 0.05 * d.pmax) {
    const double y = SmoothSaturation(p, d.pmax, d.smoothness);
    const double back = models::SmoothSaturationInverse(y, d.pmax, d.smoothness);
    EXPECT_NEAR(back, p, 1e-6 * d.pmax) << p;
    EXPECT_NEAR(SmoothSaturation(back, d.pmax, d.smoothness), y, 1e-6) << p;
  }
  // At and beyond the limits the answer is finite and maps just inside them.
  const double top = models::SmoothSaturationInverse(d.pmax, d.pmax, d.smoothness);
  EXPECT_TRUE(std::isfinite(top));
  EXPECT_LT(SmoothSaturation(top, d.pmax, d.smoothness), d.pmax);
  EXPECT_GT(SmoothSaturation(top, d.pmax, d.smoothness), 0.99 * d.pmax);
}

}  // namespace
}  // namespace longhaul
