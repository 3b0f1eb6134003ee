// The truck model of Chapter 2 (models/truck.h): Jacobians of (2.4), (4.2), (5.2) through the
// shared checker with respect to state, inputs and the estimated parameters; parameter
// derivatives against their closed forms; the steady state computed analytically.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "models/truck.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using models::BasicTruckParams;
using models::EquivalentMass;
using models::ResistanceForce;
using models::SteadyStateTorque;
using models::TorqueFromPower;
using models::TruckAcceleration;
using models::TruckAccelerationFromPower;
using models::TruckDynamics;
using models::TruckParams;
using models::TruckSpeedSlope;
using models::TruckState;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using test_support::JacobianCheckResult;

constexpr double kEps = std::numeric_limits<double>::epsilon();

// The parameters estimated by the MHE (Section 2.2), in the order of the Jacobian columns.
const std::vector<std::string> kParameterNames = {"C_roll", "CdAf", "W", "m"};

// Table 6.1 parameters in scalar T, with the estimated ones taken from x(first..first+3).
template <typename T, int N>
BasicTruckParams<T> ParamsWithEstimated(const Eigen::Matrix<T, N, 1>& x, int first) {
  BasicTruckParams<T> p = TruckParams{}.Cast<T>();
  p.C_roll = x(first);
  p.CdAf = x(first + 1);
  p.W = x(first + 2);
  p.m = x(first + 3);
  return p;
}

// x = (s, v, τ, θ, C_roll, CdAf, W, m) → (ṡ, v̇) of (2.4).
struct TruckDynamicsFunctor {
  template <typename T>
  Eigen::Matrix<T, 2, 1> operator()(const Eigen::Matrix<T, 8, 1>& x) const {
    return TruckDynamics(ParamsWithEstimated(x, 4), TruckState<T>(x.template head<2>()), x(2),
                         x(3));
  }
};

// x = (v, p, θ, C_roll, CdAf, W, m) → v̇ of (4.2).
struct AccelerationFromPowerFunctor {
  template <typename T>
  T operator()(const Eigen::Matrix<T, 7, 1>& x) const {
    return TruckAccelerationFromPower(ParamsWithEstimated(x, 3), x(0), x(1), x(2));
  }
};

// x = (v, p, θ, C_roll, CdAf, W, m) → dv/ds of (5.2).
struct SpeedSlopeFunctor {
  template <typename T>
  T operator()(const Eigen::Matrix<T, 7, 1>& x) const {
    return TruckSpeedSlope(ParamsWithEstimated(x, 3), x(0), x(1), x(2));
  }
};

TruckParams Table61() { return TruckParams{}; }

// Realistic points: (v [m/s], τ [Nm], θ [rad]) around cruise, uphill, downhill and slow.
struct OperatingPoint {
  double v, tau, theta;
};
const std::vector<OperatingPoint> kTorquePoints = {
    {22.0, 3000.0, 0.02}, {25.0, 500.0, -0.03}, {12.0, 8000.0, 0.04}};
// (v [m/s], p [W], θ [rad]).
const std::vector<OperatingPoint> kPowerPoints = {
    {22.0, 1e5, 0.02}, {25.0, 2e4, -0.03}, {12.0, 3e5, 0.04}};

JacobianCheckOptions Options(const char* name, std::vector<std::string> row_names,
                             std::vector<std::string> col_names) {
  JacobianCheckOptions options;
  options.name = name;
  options.row_names = std::move(row_names);
  options.col_names = std::move(col_names);
  options.col_names.insert(options.col_names.end(), kParameterNames.begin(), kParameterNames.end());
  return options;
}

TEST(TruckJacobian, TruckDynamicsWithRespectToStateInputsAndParameters) {
  const TruckParams p = Table61();
  const JacobianCheckOptions options =
      Options("TruckDynamics (2.4)", {"sdot", "vdot"}, {"s", "v", "tau", "theta"});
  for (const OperatingPoint& point : kTorquePoints) {
    Eigen::Matrix<double, 8, 1> x;
    x << 850.0, point.v, point.tau, point.theta, p.C_roll, p.CdAf, p.W, p.m;
    const JacobianCheckResult result = CheckJacobian(TruckDynamicsFunctor{}, x, options);
    EXPECT_TRUE(result.ok) << result.report;
  }
}

// TruckAcceleration is the v̇ row of TruckDynamics; its scalar form is checked on its own.
TEST(TruckJacobian, TruckAcceleration) {
  const auto functor = []<typename T>(const Eigen::Matrix<T, 3, 1>& x) -> T {
    return TruckAcceleration(TruckParams{}.Cast<T>(), x(0), x(1), x(2));
  };
  JacobianCheckOptions options;
  options.name = "TruckAcceleration (2.4)";
  options.row_names = {"vdot"};
  options.col_names = {"v", "tau", "theta"};
  for (const OperatingPoint& point : kTorquePoints) {
    const Eigen::Vector3d x(point.v, point.tau, point.theta);
    const JacobianCheckResult result = CheckJacobian(functor, x, options);
    EXPECT_TRUE(result.ok) << result.report;
  }
}

TEST(TruckJacobian, TruckAccelerationFromPower) {
  const TruckParams p = Table61();
  const JacobianCheckOptions options =
      Options("TruckAccelerationFromPower (4.2)", {"vdot"}, {"v", "p", "theta"});
  for (const OperatingPoint& point : kPowerPoints) {
    Eigen::Matrix<double, 7, 1> x;
    x << point.v, point.tau, point.theta, p.C_roll, p.CdAf, p.W, p.m;
    const JacobianCheckResult result = CheckJacobian(AccelerationFromPowerFunctor{}, x, options);
    EXPECT_TRUE(result.ok) << result.report;
  }
}

TEST(TruckJacobian, TruckSpeedSlope) {
  const TruckParams p = Table61();
  const JacobianCheckOptions options =
      Options("TruckSpeedSlope (5.2)", {"dv/ds"}, {"v", "p", "theta"});
  for (const OperatingPoint& point : kPowerPoints) {
    Eigen::Matrix<double, 7, 1> x;
    x << point.v, point.tau, point.theta, p.C_roll, p.CdAf, p.W, p.m;
    const JacobianCheckResult result = CheckJacobian(SpeedSlopeFunctor{}, x, options);
    EXPECT_TRUE(result.ok) << result.report;
  }
}

TEST(TruckJacobian, TorqueFromPowerAndSteadyStateTorque) {
  const auto torque = []<typename T>(const Eigen::Matrix<T, 2, 1>& x) -> T {
    return TorqueFromPower(TruckParams{}.Cast<T>(), x(0), x(1));
  };
  const auto steady = []<typename T>(const Eigen::Matrix<T, 2, 1>& x) -> T {
    return SteadyStateTorque(TruckParams{}.Cast<T>(), x(0), x(1));
  };
  const JacobianCheckResult torque_result = CheckJacobian(torque, Eigen::Vector2d(22.0, 1e5));
  EXPECT_TRUE(torque_result.ok) << torque_result.report;
  const JacobianCheckResult steady_result = CheckJacobian(steady, Eigen::Vector2d(22.0, 0.02));
  EXPECT_TRUE(steady_result.ok) << steady_result.report;
}

// Autodiff and the closed forms below differ only by the rounding of some twenty operations,
// each ≤ eps relative, amplified by at most the cancellation in ∂v̇/∂m (terms of 0.2 m/s² giving
// a result of 0.15 m/s², a factor < 10): 1e-12 relative leaves a margin of ~10, while a wrong
// factor (a missing cos θ, a ½, a sign) is off by ≥ 2e-4.
constexpr double kClosedFormRelativeTolerance = 1e-12;

// Seeds the derivative with respect to one parameter (style item 2) and compares with
//   ∂v̇/∂C_roll = −m g cos θ / M,
//   ∂v̇/∂CdAf   = −½ ρ_a (v − W)² / M,
//   ∂v̇/∂W      =  ρ_a CdAf (v − W) / M,
//   ∂v̇/∂m      = −(C_roll g cos θ + g sin θ + v̇) / M        (∂M/∂m = 1),
// with M = m + J_wheel / r_wheel², v̇ of (2.4).
TEST(TruckParameterDerivative, MatchesTheClosedForms) {
  using Jet = ceres::Jet<double, 1>;
  const TruckParams p = Table61();
  const double mass = EquivalentMass(p);
  for (const OperatingPoint& point : kTorquePoints) {
    const double v = point.v;
    const double theta = point.theta;
    const double vdot = TruckAcceleration(p, v, point.tau, theta);
    const auto seeded_derivative = [&](auto seed) {
      BasicTruckParams<Jet> jet_params = p.Cast<Jet>();
      seed(jet_params).v[0] = 1.0;
      return TruckAcceleration(jet_params, Jet(v), Jet(point.tau), Jet(theta)).v[0];
    };
    const double d_c_roll = seeded_derivative([](auto& q) -> Jet& { return q.C_roll; });
    const double d_cdaf = seeded_derivative([](auto& q) -> Jet& { return q.CdAf; });
    const double d_wind = seeded_derivative([](auto& q) -> Jet& { return q.W; });
    const double d_mass = seeded_derivative([](auto& q) -> Jet& { return q.m; });

    const double closed_c_roll = -p.m * p.g * std::cos(theta) / mass;
    const double closed_cdaf = -0.5 * p.rho_a * (v - p.W) * (v - p.W) / mass;
    const double closed_wind = p.rho_a * p.CdAf * (v - p.W) / mass;
    const double closed_mass =
        -(p.C_roll * p.g * std::cos(theta) + p.g * std::sin(theta) + vdot) / mass;
    EXPECT_NEAR(d_c_roll, closed_c_roll, kClosedFormRelativeTolerance * std::abs(closed_c_roll));
    EXPECT_NEAR(d_cdaf, closed_cdaf, kClosedFormRelativeTolerance * std::abs(closed_cdaf));
    EXPECT_NEAR(d_wind, closed_wind, kClosedFormRelativeTolerance * std::abs(closed_wind));
    EXPECT_NEAR(d_mass, closed_mass, kClosedFormRelativeTolerance * std::abs(closed_mass));
  }
}

// TruckAccelerationWithPartials (the MHE's linearization, issue 14) against automatic
// differentiation of TruckAcceleration in every argument it differentiates: the same bound as
// above (some twenty rounded operations on either side, no cancellation beyond a factor of 10);
// the value is the same operations as TruckAcceleration, so it agrees to the rounding of the
// force balance, 4 eps of its largest term over the mass.
TEST(TruckAccelerationPartials, MatchAutomaticDifferentiation) {
  using Jet = ceres::Jet<double, 7>;
  const TruckParams p = Table61();
  for (const OperatingPoint& point : kTorquePoints) {
    BasicTruckParams<Jet> jet_params = p.Cast<Jet>();
    jet_params.C_roll.v[3] = 1.0;
    jet_params.CdAf.v[4] = 1.0;
    jet_params.W.v[5] = 1.0;
    jet_params.m.v[6] = 1.0;
    const Jet reference =
        TruckAcceleration(jet_params, Jet(point.v, 0), Jet(point.tau, 1), Jet(point.theta, 2));
    const models::TruckAccelerationPartials<double> partials =
        models::TruckAccelerationWithPartials(p, point.v, point.tau, point.theta);
    const double relative = point.v - p.W;
    const double force_scale = std::abs(point.tau) / p.r_wheel + p.C_roll * p.m * p.g +
                               0.5 * p.CdAf * p.rho_a * relative * relative +
                               p.m * p.g * std::abs(std::sin(point.theta));
    EXPECT_NEAR(partials.value, reference.a, 4 * kEps * force_scale / EquivalentMass(p));
    const double derivatives[7] = {partials.d_v,      partials.d_tau,  partials.d_theta,
                                   partials.d_C_roll, partials.d_CdAf, partials.d_W,
                                   partials.d_m};
    for (int i = 0; i < 7; ++i) {
      EXPECT_NEAR(derivatives[i], reference.v[i],
                  kClosedFormRelativeTolerance * std::abs(reference.v[i]))
          << "derivative " << i << " at v = " << point.v;
    }
  }
}

// The closed-form partials, the mass's among them (issue 21: ∂v̇/∂m = −(g (C_roll cos θ + sin θ)
// + v̇)/M, from m in M and in the gravity and rolling terms), as a given Jacobian through the
// suite's checker: against central differences of TruckAcceleration in (v, τ, θ, C_roll, CdAf,
// W, m), under the checker's own tolerances (tests/support/jacobian_check.h), with m's step
// scaled by its magnitude (s_j = |m| ≈ 3.6e4 kg). And the same checker's autodiff Jacobian of the
// same function, so that both derivations are seen to agree with one finite-difference reference.
TEST(TruckAccelerationPartials, MassDerivativePassesTheJacobianChecker) {
  const auto functor = []<typename T>(const Eigen::Matrix<T, 7, 1>& x) -> T {
    BasicTruckParams<T> p = TruckParams{}.Cast<T>();
    p.C_roll = x(3);
    p.CdAf = x(4);
    p.W = x(5);
    p.m = x(6);
    return TruckAcceleration(p, x(0), x(1), x(2));
  };
  JacobianCheckOptions options;
  options.name = "TruckAccelerationWithPartials (2.4)";
  options.row_names = {"vdot"};
  options.col_names = {"v", "tau", "theta", "C_roll", "CdAf", "W", "m"};
  for (const double mass : {14600.0, 33900.0, 40000.0}) {
    TruckParams p = Table61();
    p.m = mass;
    for (const OperatingPoint& point : kTorquePoints) {
      const models::TruckAccelerationPartials<double> a =
          models::TruckAccelerationWithPartials(p, point.v, point.tau, point.theta);
      Eigen::Matrix<double, 1, 7> analytic;
      analytic << a.d_v, a.d_tau, a.d_theta, a.d_C_roll, a.d_CdAf, a.d_W, a.d_m;
      Eigen::Matrix<double, 7, 1> x;
      x << point.v, point.tau, point.theta, p.C_roll, p.CdAf, p.W, p.m;
      const JacobianCheckResult given = CheckJacobian(functor, x, analytic, options);
      EXPECT_TRUE(given.ok) << given.report;
      const JacobianCheckResult autodiff = CheckJacobian(functor, x, options);
      EXPECT_TRUE(autodiff.ok) << autodiff.report;
      // The two derivations of ∂v̇/∂m, each against the other: the closed form is ≈ 10 rounded
      // operations, autodiff ≈ 20; kClosedFormRelativeTolerance as above.
      EXPECT_NEAR(a.d_m, autodiff.jacobian(0, 6),
                  kClosedFormRelativeTolerance * std::abs(autodiff.jacobian(0, 6)))
          << "m = " << mass << ", v = " << point.v;
    }
  }
}

// A few ulps of each force term: sums and products of ≤ 10 operations, and the error of the
// analytic cruise speed, δv ≈ eps·v, times ∂F/∂v = ρ CdAf (v − W).
constexpr double kForceRoundoffUlps = 64.0;

// The scale of the forces balanced at (v, τ, θ) [N], for the roundoff tolerance.
double ForceScale(const TruckParams& p, double v, double tau, double theta) {
  const double relative = std::abs(v - p.W);
  return std::abs(tau) / p.r_wheel + p.C_roll * p.m * p.g + p.m * p.g * std::abs(std::sin(theta)) +
         0.5 * p.CdAf * p.rho_a * relative * relative + p.rho_a * p.CdAf * relative * v;
}

// On a constant slope with a constant torque, v̇ = 0 in (2.4) gives the cruise speed
//   ½ CdAf ρ_a (v − W)² = τ/r − C_roll m g cos θ − m g sin θ
//   v = W + sqrt((τ/r − C_roll m g cos θ − m g sin θ) / (½ CdAf ρ_a)),
// the root above the wind speed (the other root, below W, means a tail wind faster than the truck).
TEST(TruckSteadyState, AnalyticCruiseSpeedHasZeroAccelerationAndInvertsTheTorque) {
  const TruckParams p = Table61();
  struct SlopeAndTorque {
    double theta, tau;
  };
  for (const SlopeAndTorque& c :
       std::vector<SlopeAndTorque>{{0.01, 3000.0}, {0.0, 1500.0}, {-0.01, 0.0}, {0.02, 5000.0}}) {
    const double driving = c.tau / p.r_wheel - p.C_roll * p.m * p.g * std::cos(c.theta) -
                           p.m * p.g * std::sin(c.theta);
    ASSERT_GT(driving, 0.0) << "no cruise speed above W for this slope and torque";
    const double cruise = p.W + std::sqrt(driving / (0.5 * p.CdAf * p.rho_a));
    EXPECT_GT(cruise, 15.0);  // a long-haul speed, so the case is realistic
    EXPECT_LT(cruise, 35.0);

    const double force_tolerance =
        kForceRoundoffUlps * kEps * ForceScale(p, cruise, c.tau, c.theta);
    EXPECT_NEAR(TruckAcceleration(p, cruise, c.tau, c.theta), 0.0,
                force_tolerance / EquivalentMass(p));
    EXPECT_NEAR(SteadyStateTorque(p, cruise, c.theta), c.tau, force_tolerance * p.r_wheel);
    // Slightly faster decelerates and slightly slower accelerates: the cruise speed is stable.
    EXPECT_LT(TruckAcceleration(p, cruise + 0.1, c.tau, c.theta), 0.0);
    EXPECT_GT(TruckAcceleration(p, cruise - 0.1, c.tau, c.theta), 0.0);
  }
}

// (4.2) is (2.4) with τ = p r/v of (4.1), and (5.2) is (4.2)/v of (5.1); the only difference is
// rounding of the torque (a few ulps) on the force scale.
TEST(TruckModelForms, PowerAndSpaceFormsAgreeWithTheTorqueForm) {
  const TruckParams p = Table61();
  for (const OperatingPoint& point : kPowerPoints) {
    const double tau = TorqueFromPower(p, point.v, point.tau);
    const double from_power = TruckAccelerationFromPower(p, point.v, point.tau, point.theta);
    const double tolerance =
        kForceRoundoffUlps * kEps * ForceScale(p, point.v, tau, point.theta) / EquivalentMass(p);
    EXPECT_NEAR(from_power, TruckAcceleration(p, point.v, tau, point.theta), tolerance);
    EXPECT_NEAR(TruckSpeedSlope(p, point.v, point.tau, point.theta), from_power / point.v,
                tolerance / point.v);
    EXPECT_NEAR(SteadyStateTorque(p, point.v, point.theta) / p.r_wheel,
                ResistanceForce(p, point.v, point.theta),
                kForceRoundoffUlps * kEps * ForceScale(p, point.v, tau, point.theta));
  }
}

}  // namespace
}  // namespace longhaul
