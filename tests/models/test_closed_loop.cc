// The closed loops of models/closed_loop.h: Jacobians of (4.18) and (5.3)/(5.6) through the
// shared checker, the space form equals the time form divided by v, and integrating in time
// and in space gives the same speed at the same positions, ever closer as the steps shrink.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "models/closed_loop.h"
#include "models/integrators.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using models::BasicDriverParams;
using models::BasicTruckParams;
using models::ClosedLoopSpaceDynamics;
using models::ClosedLoopTimeDynamics;
using models::Driver1IntegratorFromPower;
using models::Driver1Power;
using models::Driver2IntegratorFromPower;
using models::Driver2Power;
using models::DriverModel;
using models::DriverParams;
using models::EvaluateDriver;
using models::Rk4Step;
using models::Saturation;
using models::SpaceLoopState;
using models::SteadyStateTorque;
using models::TimeLoopState;
using models::TruckParams;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using test_support::JacobianCheckResult;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kPowerScale = 1e5;  // typical |p| and |I| of driver #2 [W]

// The Table 6.1 truck with the estimated parameters (C_roll, CdAf, W) from x(first..first+2).
template <typename T, int N>
BasicTruckParams<T> TruckWithEstimated(const Eigen::Matrix<T, N, 1>& x, int first) {
  BasicTruckParams<T> p = TruckParams{}.Cast<T>();
  p.C_roll = x(first);
  p.CdAf = x(first + 1);
  p.W = x(first + 2);
  return p;
}

// The integrator state that gives power p at speed error e for the chosen driver (5.9).
double IntegratorForPower(DriverModel model, double power, double error) {
  const DriverParams d;
  return model == DriverModel::kModel1 ? Driver1IntegratorFromPower(d, power, error)
                                       : Driver2IntegratorFromPower(d, power, error);
}

// x = (s, v, I, v_ref, θ, C_roll, CdAf, W) → (ṡ, v̇, İ) of (4.18).
struct TimeLoopFunctor {
  DriverModel model;
  Saturation saturation;

  template <typename T>
  Eigen::Matrix<T, 3, 1> operator()(const Eigen::Matrix<T, 8, 1>& x) const {
    return ClosedLoopTimeDynamics(TruckWithEstimated(x, 5), DriverParams{}.Cast<T>(), model,
                                  saturation, TimeLoopState<T>(x.template head<3>()), x(3), x(4));
  }
};

// y = (v, I, t, v_lim, θ, C_roll, CdAf, W) → (dv/ds, dI/ds, dt/ds) of (5.3)/(5.6).
struct SpaceLoopFunctor {
  DriverModel model;
  Saturation saturation;

  template <typename T>
  Eigen::Matrix<T, 3, 1> operator()(const Eigen::Matrix<T, 8, 1>& y) const {
    return ClosedLoopSpaceDynamics(TruckWithEstimated(y, 5), DriverParams{}.Cast<T>(), model,
                                   saturation, SpaceLoopState<T>(y.template head<3>()), y(3), y(4));
  }
};

// A realistic closed-loop point: 22 m/s, a 2 % slope, the driver asking for power p at a speed
// error of 0.05 m/s.
constexpr double kSpeed = 22.0;
constexpr double kSpeedReference = 22.05;
constexpr double kSlope = 0.02;

// Column names: the state's, then (v_ref, θ, C_roll, CdAf, W). Driver #2's I is a power, so
// its column (at integrator_index) is stepped on kPowerScale and its rate row scaled by
// rate_scale (see jacobian_check.h); driver #1's I [m] and rate [m/s] are O(1) and need neither.
JacobianCheckOptions LoopOptions(const char* name, DriverModel model, std::vector<std::string> rows,
                                 std::vector<std::string> state_names, int integrator_index,
                                 double rate_scale) {
  JacobianCheckOptions options;
  options.name = name;
  options.row_names = std::move(rows);
  options.col_names = std::move(state_names);
  options.col_names.insert(options.col_names.end(), {"v_ref", "theta", "C_roll", "CdAf", "W"});
  if (model == DriverModel::kModel2) {
    options.variable_scales.assign(options.col_names.size(), 1.0);
    options.variable_scales[integrator_index] = kPowerScale;
    options.output_scales.assign(options.row_names.size(), 1.0);
    options.output_scales[integrator_index] = rate_scale;
  }
  return options;
}

// (4.18), driver #2 with the smooth saturation, unsaturated and saturated above and below.
TEST(ClosedLoopJacobian, TimeDynamicsDriver2Smooth) {
  const TruckParams p;
  const JacobianCheckOptions options =
      LoopOptions("ClosedLoopTimeDynamics (4.18) #2 smooth", DriverModel::kModel2,
                  {"sdot", "vdot", "Idot"}, {"s", "v", "I"}, 2, kPowerScale);
  for (const double power : {1e5, 4.5e5, -4e5}) {
    Eigen::Matrix<double, 8, 1> x;
    x << 1200.0, kSpeed, IntegratorForPower(DriverModel::kModel2, power, kSpeedReference - kSpeed),
        kSpeedReference, kSlope, p.C_roll, p.CdAf, p.W;
    const JacobianCheckResult result =
        CheckJacobian(TimeLoopFunctor{DriverModel::kModel2, Saturation::kSmooth}, x, options);
    EXPECT_TRUE(result.ok) << "p = " << power << ": " << result.report;
  }
}

// Driver #1 with the hard saturation is smooth only away from ±p_max; at p = 1e5 W every
// central-difference step (Δv ≈ 1.3e-4 m/s, so Δp ≈ 100 W) stays far inside the limits.
TEST(ClosedLoopJacobian, TimeDynamicsDriver1Unsaturated) {
  const TruckParams p;
  const JacobianCheckOptions options =
      LoopOptions("ClosedLoopTimeDynamics (4.18) #1 hard, unsaturated", DriverModel::kModel1,
                  {"sdot", "vdot", "Idot"}, {"s", "v", "I"}, 2, 1.0);
  for (const Saturation saturation : {Saturation::kHard, Saturation::kSmooth}) {
    Eigen::Matrix<double, 8, 1> x;
    x << 1200.0, kSpeed, IntegratorForPower(DriverModel::kModel1, 1e5, kSpeedReference - kSpeed),
        kSpeedReference, kSlope, p.C_roll, p.CdAf, p.W;
    const JacobianCheckResult result =
        CheckJacobian(TimeLoopFunctor{DriverModel::kModel1, saturation}, x, options);
    EXPECT_TRUE(result.ok) << result.report;
  }
}

// (5.3): driver #1 at an unsaturated point.
TEST(ClosedLoopJacobian, SpaceDynamicsDriver1Unsaturated) {
  const TruckParams p;
  const JacobianCheckOptions options =
      LoopOptions("ClosedLoopSpaceDynamics (5.3) #1 hard, unsaturated", DriverModel::kModel1,
                  {"dv/ds", "dI/ds", "dt/ds"}, {"v", "I", "t"}, 1, 1.0);
  Eigen::Matrix<double, 8, 1> y;
  y << kSpeed, IntegratorForPower(DriverModel::kModel1, 1e5, kSpeedReference - kSpeed), 55.0,
      kSpeedReference, kSlope, p.C_roll, p.CdAf, p.W;
  const JacobianCheckResult result =
      CheckJacobian(SpaceLoopFunctor{DriverModel::kModel1, Saturation::kHard}, y, options);
  EXPECT_TRUE(result.ok) << result.report;
}

// (5.6): driver #2 with the smooth saturation, unsaturated and saturated.
TEST(ClosedLoopJacobian, SpaceDynamicsDriver2Smooth) {
  const TruckParams p;
  const JacobianCheckOptions options =
      LoopOptions("ClosedLoopSpaceDynamics (5.6) #2 smooth", DriverModel::kModel2,
                  {"dv/ds", "dI/ds", "dt/ds"}, {"v", "I", "t"}, 1, kPowerScale / kSpeed);
  for (const double power : {1e5, 4.5e5, -4e5}) {
    Eigen::Matrix<double, 8, 1> y;
    y << kSpeed, IntegratorForPower(DriverModel::kModel2, power, kSpeedReference - kSpeed), 55.0,
        kSpeedReference, kSlope, p.C_roll, p.CdAf, p.W;
    const JacobianCheckResult result =
        CheckJacobian(SpaceLoopFunctor{DriverModel::kModel2, Saturation::kSmooth}, y, options);
    EXPECT_TRUE(result.ok) << "p = " << power << ": " << result.report;
  }
}

// ClosedLoopTimeDynamicsWithPartials (the driver MHE's linearization, issue 14) against automatic
// differentiation of ClosedLoopTimeDynamics (#2, smooth) in every argument it differentiates, at
// the three operating points above (unsaturated, saturated above and below p_max). Each closed-form
// entry and its Jet counterpart are ≤ 10 rounded operations on the same terms, in another order:
// they agree to 64 eps of the entry's term scale (the sum of its terms' magnitudes, written out
// below where an entry sums terms of either sign; the entry itself where it is a product). The
// value is the same operations as ClosedLoopTimeDynamics: 4 eps of its terms.
constexpr double kPartialUlps = 64.0;

TEST(ClosedLoopPartials, MatchAutomaticDifferentiation) {
  using Jet = ceres::Jet<double, 8>;  // (s, v, I, v_ref, θ, K_p, K_i, K_b)
  const TruckParams truck;
  const DriverParams driver;
  const double mass = models::EquivalentMass(truck);
  for (const double power : {1e5, 4.5e5, -4e5}) {
    const double integral =
        IntegratorForPower(DriverModel::kModel2, power, kSpeedReference - kSpeed);
    const TimeLoopState<double> x(1200.0, kSpeed, integral);
    const models::ClosedLoopTimePartials<double> closed =
        models::ClosedLoopTimeDynamicsWithPartials(truck, driver, x, kSpeedReference, kSlope);

    BasicDriverParams<Jet> jet_driver = driver.Cast<Jet>();
    jet_driver.Kp.v[5] = 1.0;
    jet_driver.Ki.v[6] = 1.0;
    jet_driver.Kb.v[7] = 1.0;
    const TimeLoopState<Jet> jet_x(Jet(x(0), 0), Jet(x(1), 1), Jet(x(2), 2));
    models::DriverOutput<Jet> jet_drive;
    const TimeLoopState<Jet> reference = ClosedLoopTimeDynamics(
        truck.Cast<Jet>(), jet_driver, DriverModel::kModel2, Saturation::kSmooth, jet_x,
        Jet(kSpeedReference, 3), Jet(kSlope, 4), &jet_drive);

    // The term scales of the entries that sum terms of either sign.
    const double error = kSpeedReference - kSpeed;
    const double slope = closed.d_saturated_power(1);
    const double p_sat = std::abs(closed.drive.saturated_power);
    const double windup_scale = (slope + 1.0) / driver.Kb;
    Eigen::Matrix<double, 3, 8> scale;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 8; ++j) scale(i, j) = std::abs(reference(i).v[j]);
    }
    scale(1, 1) = (slope * driver.Kp / kSpeed + p_sat / (kSpeed * kSpeed) +
                   truck.CdAf * truck.rho_a * std::abs(kSpeed - truck.W)) /
                  mass;
    scale(1, 4) =
        truck.m * truck.g * (truck.C_roll * std::abs(std::sin(kSlope)) + std::cos(kSlope)) / mass;
    scale(2, 1) = scale(2, 3) = driver.Ki + driver.Kp * windup_scale;
    scale(2, 2) = windup_scale;
    scale(2, 5) = std::abs(error) * windup_scale;
    scale(2, 7) = (p_sat + std::abs(closed.drive.power)) / (driver.Kb * driver.Kb);

    Eigen::Matrix<double, 3, 8> partials;
    partials << closed.d_state, closed.d_input, closed.d_driver;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 8; ++j) {
        EXPECT_NEAR(partials(i, j), reference(i).v[j], kPartialUlps * kEps * scale(i, j))
            << "row " << i << " column " << j << " at p = " << power;
      }
    }
    const double rate_scale[3] = {
        kSpeed,
        (p_sat / kSpeed + truck.C_roll * truck.m * truck.g +
         0.5 * truck.CdAf * truck.rho_a * (kSpeed - truck.W) * (kSpeed - truck.W) +
         truck.m * truck.g * std::abs(std::sin(kSlope))) /
            mass,
        driver.Ki * std::abs(error) + (p_sat + std::abs(closed.drive.power)) / driver.Kb};
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(closed.rate(i), reference(i).a, 4 * kEps * rate_scale[i]) << "rate " << i;
    }
    // p_sat and its partials in (v, I, v_ref, K_p): the power residual's row.
    EXPECT_NEAR(closed.drive.saturated_power, jet_drive.saturated_power.a, 4 * kEps * p_sat);
    const int columns[4] = {1, 2, 3, 5};
    for (int c = 0; c < 4; ++c) {
      const double expected = jet_drive.saturated_power.v[columns[c]];
      EXPECT_NEAR(closed.d_saturated_power(c), expected, kPartialUlps * kEps * std::abs(expected))
          << "d p_sat column " << columns[c] << " at p = " << power;
    }
  }
}

// (5.1) applied to the loop: d/ds = (d/dt)/v for v and I, and dt/ds = 1/v. Both sides are the
// same operations up to one division, so a few ulps of each component's scale.
constexpr double kChainRuleUlps = 8.0;

TEST(ClosedLoop, SpaceFormIsTheTimeFormOverSpeed) {
  const TruckParams truck;
  const DriverParams driver;
  for (const DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    for (const Saturation saturation : {Saturation::kHard, Saturation::kSmooth}) {
      for (const double power : {1e5, 4.5e5, -4e5}) {
        const double integral = IntegratorForPower(model, power, kSpeedReference - kSpeed);
        const TimeLoopState<double> x(0.0, kSpeed, integral);
        const SpaceLoopState<double> y(kSpeed, integral, 0.0);
        const TimeLoopState<double> xdot =
            ClosedLoopTimeDynamics(truck, driver, model, saturation, x, kSpeedReference, kSlope);
        const SpaceLoopState<double> yprime =
            ClosedLoopSpaceDynamics(truck, driver, model, saturation, y, kSpeedReference, kSlope);
        EXPECT_NEAR(yprime(0), xdot(1) / kSpeed, kChainRuleUlps * kEps * std::abs(xdot(1)));
        EXPECT_NEAR(yprime(1), xdot(2) / kSpeed, kChainRuleUlps * kEps * std::abs(xdot(2)));
        EXPECT_NEAR(yprime(2), 1.0 / kSpeed, kChainRuleUlps * kEps / kSpeed);
        EXPECT_EQ(xdot(0), kSpeed);
      }
    }
  }
}

// While saturated, driver #1's integrator is frozen along the closed loop. Cruising at
// 25 m/s on the flat, the truck meets a 6 % climb at s = 0 that needs more than p_max at the
// reference: it slows down, I integrates the growing error until p reaches p_max, and from
// then on (p keeps rising as the truck slows) I stays exactly where it was.
TEST(ClosedLoop, Driver1IntegratorFrozenWhileClimbingSaturated) {
  const TruckParams truck;
  const DriverParams driver;
  const double climb = 0.06;
  const double reference = 25.0;
  ASSERT_GT(reference * SteadyStateTorque(truck, reference, climb) / truck.r_wheel, driver.pmax);
  const double cruise_power = reference * SteadyStateTorque(truck, reference, 0.0) / truck.r_wheel;
  ASSERT_LT(cruise_power, driver.pmax);
  const TimeLoopState<double> start(0.0, reference,
                                    Driver1IntegratorFromPower(driver, cruise_power, 0.0));
  TimeLoopState<double> x = start;
  const auto f = [&](double, const TimeLoopState<double>& state) {
    return ClosedLoopTimeDynamics(truck, driver, DriverModel::kModel1, Saturation::kHard, state,
                                  reference, climb);
  };
  int saturated_steps = 0;
  double integral_at_saturation = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 400; ++k) {
    const double power = Driver1Power(driver, reference - x(1), x(2));
    const TimeLoopState<double> next = Rk4Step(f, x, 0.05);
    if (power > driver.pmax && Driver1Power(driver, reference - next(1), next(2)) > driver.pmax) {
      // Every RK4 stage saw p > p_max, so every stage had İ = 0 exactly and I is unchanged.
      EXPECT_EQ(next(2), x(2));
      if (saturated_steps == 0) integral_at_saturation = x(2);
      ++saturated_steps;
    }
    x = next;
  }
  EXPECT_GT(saturated_steps, 200);              // most of the 20 s are spent saturated
  EXPECT_GT(integral_at_saturation, start(2));  // I integrated the error before saturating
  EXPECT_EQ(x(2), integral_at_saturation);      // and has not moved since
  EXPECT_LT(x(1), reference - 1.0);             // the truck lost speed on the climb
}

// Oracle: unsaturated, the two drivers are the same linear PI. With I₂ = K_i I₁, (4.16) gives
// p₂ = K_p e + K_i I₁ = p₁ of (4.3), and (4.15) with p_sat = p gives İ₂ = K_i e = K_i İ₁ of
// (4.4). So the closed loops started from I₂(0) = K_i I₁(0) follow the same speed. The two
// differ only by the rounding of K_i I₁ versus the accumulated I₂ (~1e-15 relative per step);
// the loop is stable, so over 100 steps ≲ 100·1e-15·22 m/s ≈ 2e-12 m/s; 1e-10 m/s is the bound.
TEST(ClosedLoop, DriversAgreeWhileUnsaturated) {
  constexpr double kSpeedAgreement = 1e-10;  // [m/s]
  const TruckParams truck;
  const DriverParams driver;
  const double cruise_power = 22.0 * SteadyStateTorque(truck, 22.0, 0.005) / truck.r_wheel;
  TimeLoopState<double> x1(0.0, 22.0, Driver1IntegratorFromPower(driver, cruise_power, 0.0));
  TimeLoopState<double> x2(0.0, 22.0, Driver2IntegratorFromPower(driver, cruise_power, 0.0));
  const auto rhs = [&](DriverModel model) {
    return [&, model](double, const TimeLoopState<double>& x) {
      return ClosedLoopTimeDynamics(truck, driver, model, Saturation::kHard, x, 22.2, 0.005);
    };
  };
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    ASSERT_LT(std::abs(Driver1Power(driver, 22.2 - x1(1), x1(2))), driver.pmax);
    x1 = Rk4Step(rhs(DriverModel::kModel1), x1, 0.1);
    x2 = Rk4Step(rhs(DriverModel::kModel2), x2, 0.1);
    worst = std::max(worst, std::abs(x1(1) - x2(1)));
  }
  EXPECT_LT(worst, kSpeedAgreement);
  EXPECT_GT(x1(1), 22.1);  // the step response happened
  // The same rounding argument for I₂ against K_i I₁, relative to |I₂| ≈ 1e5 W.
  constexpr double kIntegratorRelativeAgreement = 1e-10;
  EXPECT_NEAR(x2(2), driver.Ki * x1(2), kIntegratorRelativeAgreement * std::abs(x2(2)));
}

// --- Time and space integration of the same loop -------------------------------------------

// The scenario: cruising at 22 m/s on a gentle 0.5 % slope, the speed reference steps to
// 22.2 m/s at s = 0. K_p e = 7.6e5·0.2 ≈ 1.5e5 W on top of the ≈ 9.4e4 W cruise power keeps
// |p| < p_max throughout, so the hard saturation is inactive and the loop is smooth.
constexpr double kGentleSlope = 0.005;
constexpr double kInitialSpeed = 22.0;
constexpr double kSteppedReference = 22.2;
constexpr double kDistance = 440.0;  // [m], about 20 s and ten of the loop's ~2 s time constants

struct Comparison {
  double max_difference;  // max over the space grid of |v_space(s_k) − v_time(s_k)| [m/s]
  double max_abs_power;   // max |p| seen along the time solution [W]
};

// Integrates (4.18) in time with RK4 step dt and (5.3)/(5.6) in space with RK4 step ds, and
// compares v at the positions s_k = k ds. The time solution is interpolated to s_k by the cubic
// Hermite interpolant of v as a function of s, whose nodes are the RK4 samples (s_i, v_i) with
// slopes dv/ds = v̇_i / v_i: its error is O(Δs⁴), the same order as RK4's, so it does not mask
// the integrators' convergence.
Comparison CompareTimeAndSpace(DriverModel model, double dt, double ds) {
  const TruckParams truck;
  const DriverParams driver;
  const double cruise_power =
      kInitialSpeed * SteadyStateTorque(truck, kInitialSpeed, kGentleSlope) / truck.r_wheel;
  const double integral = IntegratorForPower(model, cruise_power, 0.0);
  Comparison comparison{0.0, 0.0};

  const auto time_rhs = [&](double, const TimeLoopState<double>& x) {
    return ClosedLoopTimeDynamics(truck, driver, model, Saturation::kHard, x, kSteppedReference,
                                  kGentleSlope);
  };
  std::vector<double> positions, speeds, slopes;
  TimeLoopState<double> x(0.0, kInitialSpeed, integral);
  while (true) {
    const TimeLoopState<double> xdot = time_rhs(0.0, x);
    positions.push_back(x(0));
    speeds.push_back(x(1));
    slopes.push_back(xdot(1) / x(1));
    comparison.max_abs_power = std::max(
        comparison.max_abs_power,
        std::abs(EvaluateDriver(driver, model, Saturation::kHard, kSteppedReference - x(1), x(2))
                     .power));
    if (x(0) > kDistance) break;
    x = Rk4Step(time_rhs, x, dt);
  }

  const auto space_rhs = [&](double, const SpaceLoopState<double>& y) {
    return ClosedLoopSpaceDynamics(truck, driver, model, Saturation::kHard, y, kSteppedReference,
                                   kGentleSlope);
  };
  SpaceLoopState<double> y(kInitialSpeed, integral, 0.0);
  const int steps = static_cast<int>(std::lround(kDistance / ds));
  std::size_t interval = 0;
  for (int k = 0; k <= steps; ++k) {
    const double s = k * ds;
    while (positions[interval + 1] < s) ++interval;
    const double s0 = positions[interval];
    const double width = positions[interval + 1] - s0;
    const double u = (s - s0) / width;
    // Cubic Hermite basis on [s0, s0 + width].
    const double h00 = (1.0 + 2.0 * u) * (1.0 - u) * (1.0 - u);
    const double h10 = u * (1.0 - u) * (1.0 - u);
    const double h01 = u * u * (3.0 - 2.0 * u);
    const double h11 = u * u * (u - 1.0);
    const double v_time = h00 * speeds[interval] + h10 * width * slopes[interval] +
                          h01 * speeds[interval + 1] + h11 * width * slopes[interval + 1];
    comparison.max_difference = std::max(comparison.max_difference, std::abs(y(0) - v_time));
    if (k < steps) y = Rk4Step(space_rhs, y, ds);
  }
  return comparison;
}

class TimeVersusSpace : public ::testing::TestWithParam<DriverModel> {};

// The speed difference at equal positions must fall on each halving of (dt, ds). The steps are
// deliberately mismatched, ds = v dt / 8: with ds = v dt the two RK4 discretizations make
// almost the same error (measured: both 1.5e-7 m/s at dt = 0.2 s, differing by 3 %), which
// cancels in the difference and hides the convergence. Mismatched, the time integration's
// error dominates (the space one is 8⁴ ≈ 4000 times smaller), and it and the Hermite
// interpolation are fourth order, so the difference falls by ~16 per halving; 8 is demanded,
// leaving room for the balance of the error sources. At the finest steps (dt = 0.1 s,
// ds = 0.275 m) the difference must be below 1e-7 m/s, five orders below the ~0.01 m/s
// resolution of a speed sensor: the two formulations are the same model. (Unsaturated, the two
// drivers are the same PI, see DriversAgreeWhileUnsaturated, so their figures coincide; the
// test still runs both code paths of (5.3) and (5.6).)
TEST_P(TimeVersusSpace, SameSpeedAtSamePositionsAndConvergent) {
  constexpr double kMinimumRatio = 8.0;
  constexpr double kFinestBound = 1e-7;  // [m/s]
  const DriverParams driver;
  std::vector<double> differences;
  for (const double refinement : {1.0, 2.0, 4.0}) {
    const Comparison c = CompareTimeAndSpace(GetParam(), 0.4 / refinement, 1.1 / refinement);
    ASSERT_LT(c.max_abs_power, driver.pmax) << "the case must stay unsaturated";
    differences.push_back(c.max_difference);
  }
  std::printf("time vs space, driver #%d: max |dv| = %.3e, %.3e, %.3e m/s\n",
              GetParam() == DriverModel::kModel1 ? 1 : 2, differences[0], differences[1],
              differences[2]);
  for (std::size_t k = 1; k < differences.size(); ++k) {
    EXPECT_GT(differences[k - 1], kMinimumRatio * differences[k]) << "refinement " << k;
  }
  EXPECT_LT(differences.back(), kFinestBound);
}

INSTANTIATE_TEST_SUITE_P(BothDrivers, TimeVersusSpace,
                         ::testing::Values(DriverModel::kModel1, DriverModel::kModel2),
                         [](const ::testing::TestParamInfo<DriverModel>& info) {
                           return info.param == DriverModel::kModel1 ? "Driver1" : "Driver2";
                         });

}  // namespace
}  // namespace longhaul
