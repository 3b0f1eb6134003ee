// The one-step integrators of models/integrators.h: Jacobians of an RK4 and an Euler step of the
// truck model (2.4) through the shared checker (the Euler one also against its closed form),
// where RK4 evaluates time-varying inputs, and the observed orders of convergence, 1 for Euler
// (2.5) and 4 for RK4, on the truck model and on a closed loop.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <vector>

#include "models/closed_loop.h"
#include "models/integrators.h"
#include "models/truck.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using models::ClosedLoopTimeDynamics;
using models::Driver2IntegratorFromPower;
using models::DriverModel;
using models::DriverParams;
using models::EquivalentMass;
using models::EulerStep;
using models::Integrator;
using models::Rk4Step;
using models::Saturation;
using models::SteadyStateTorque;
using models::Step;
using models::TimeLoopState;
using models::TruckAcceleration;
using models::TruckDynamics;
using models::TruckParams;
using models::TruckState;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using test_support::JacobianCheckResult;

constexpr double kEps = std::numeric_limits<double>::epsilon();

// One step of (2.4) of length h from x = (s, v, τ, θ), inputs held over the step → (s⁺, v⁺).
struct TruckStepFunctor {
  Integrator method;
  double h;

  template <typename T>
  Eigen::Matrix<T, 2, 1> operator()(const Eigen::Matrix<T, 4, 1>& x) const {
    const models::BasicTruckParams<T> params = TruckParams{}.Cast<T>();
    const auto f = [&](double, const TruckState<T>& state) {
      return TruckDynamics(params, state, x(2), x(3));
    };
    return Step(method, f, TruckState<T>(x.template head<2>()), h);
  }
};

JacobianCheckOptions StepOptions(const char* name) {
  JacobianCheckOptions options;
  options.name = name;
  options.row_names = {"s+", "v+"};
  options.col_names = {"s", "v", "tau", "theta"};
  return options;
}

// 22 m/s on a 2 % slope with 3000 Nm; a 0.5 s step.
const Eigen::Vector4d kPoint(500.0, 22.0, 3000.0, 0.02);
constexpr double kStep = 0.5;

TEST(IntegratorJacobian, Rk4StepOfTheTruckModel) {
  const JacobianCheckResult result = CheckJacobian(TruckStepFunctor{Integrator::kRk4, kStep},
                                                   kPoint, StepOptions("Rk4Step of (2.4)"));
  EXPECT_TRUE(result.ok) << result.report;
}

TEST(IntegratorJacobian, EulerStepOfTheTruckModel) {
  const TruckStepFunctor functor{Integrator::kEuler, kStep};
  const JacobianCheckResult autodiff =
      CheckJacobian(functor, kPoint, StepOptions("EulerStep of (2.4)"));
  EXPECT_TRUE(autodiff.ok) << autodiff.report;
  // (2.5): x⁺ = x + h f(x), so ∂x⁺/∂(s, v, τ, θ) = [I 0] + h ∂f/∂(s, v, τ, θ):
  //   ∂s⁺/∂v = h,   ∂v⁺/∂v = 1 − h ρ_a CdAf (v − W)/M,   ∂v⁺/∂τ = h/(r_wheel M),
  //   ∂v⁺/∂θ = h (C_roll m g sin θ − m g cos θ)/M.
  const TruckParams p;
  const double mass = EquivalentMass(p);
  const double v = kPoint(1);
  const double theta = kPoint(3);
  Eigen::Matrix<double, 2, 4> analytic;
  analytic << 1.0, kStep, 0.0, 0.0,  //
      0.0, 1.0 - kStep * p.rho_a * p.CdAf * (v - p.W) / mass, kStep / (p.r_wheel * mass),
      kStep * (p.C_roll * p.m * p.g * std::sin(theta) - p.m * p.g * std::cos(theta)) / mass;
  const JacobianCheckResult given =
      CheckJacobian(functor, kPoint, analytic, StepOptions("EulerStep of (2.4), closed form"));
  EXPECT_TRUE(given.ok) << given.report;
}

// f(offset, x) is evaluated where RK4 asks: for ẋ = t³ the step is Simpson's rule, exact for
// cubics, so x(h) = h⁴/4 up to roundoff (a few ulps of h⁴); Euler evaluates at offset 0 only.
TEST(Integrators, Rk4EvaluatesInputsInsideTheStep) {
  using Scalar = Eigen::Matrix<double, 1, 1>;
  const auto f = [](double offset, const Scalar&) { return Scalar(offset * offset * offset); };
  const double h = 0.7;
  const double exact = h * h * h * h / 4.0;
  EXPECT_NEAR(Rk4Step(f, Scalar(0.0), h)(0), exact, 8.0 * kEps * exact);
  EXPECT_EQ(EulerStep(f, Scalar(0.0), h)(0), 0.0);  // h·f(0) = h·0 exactly
  // Step() dispatches to the same functions, so the results are identical.
  EXPECT_EQ(Step(Integrator::kRk4, f, Scalar(1.0), h)(0), Rk4Step(f, Scalar(1.0), h)(0));
  EXPECT_EQ(Step(Integrator::kEuler, f, Scalar(1.0), h)(0), EulerStep(f, Scalar(1.0), h)(0));
}

// --- Observed orders ------------------------------------------------------------------------

using State = Eigen::Vector3d;  // the truck uses the first two components
using RightHandSide = std::function<State(double, const State&)>;

State Integrate(Integrator method, const RightHandSide& f, State x, double duration, double h) {
  const int steps = static_cast<int>(std::lround(duration / h));
  for (int k = 0; k < steps; ++k) x = Step(method, f, x, h);
  return x;
}

// The observed order log2(e(h)/e(h/2)) over successive halvings, e the error of the speed
// x(1) at the final time against an RK4 reference with a step 16 times finer than the finest
// tested (its error is 16⁴ ≈ 6.6e4 times smaller than the finest RK4 error).
std::vector<double> ObservedOrders(Integrator method, const RightHandSide& f, const State& x0,
                                   double duration, const std::vector<double>& steps,
                                   const char* label) {
  const State reference = Integrate(Integrator::kRk4, f, x0, duration, steps.back() / 16.0);
  std::vector<double> errors;
  for (const double h : steps) {
    errors.push_back(std::abs(Integrate(method, f, x0, duration, h)(1) - reference(1)));
  }
  std::vector<double> orders;
  std::printf("%s:", label);
  for (std::size_t k = 0; k < errors.size(); ++k) {
    std::printf(" h=%g e=%.3e", steps[k], errors[k]);
    if (k > 0) {
      orders.push_back(std::log2(errors[k - 1] / errors[k]));
      std::printf(" (order %.4f)", orders.back());
    }
  }
  std::printf("\n");
  return orders;
}

// Bands for the observed orders. The leading error term dominates for these steps: h over the
// time constant is ≤ 0.01 for Euler and ≤ 0.2 for RK4, so the next term shifts the observed
// order by O(h/time constant) (measured: ≤ 0.007 for Euler, ≤ 0.16 for RK4 at its largest
// step). Roundoff, ~eps·22 m/s per step as a random walk over ≤ 2600 steps (~3e-13 m/s), stays
// more than two orders below the smallest error (1.2e-10 m/s).
constexpr double kEulerOrderLow = 0.9;
constexpr double kEulerOrderHigh = 1.1;
constexpr double kRk4OrderLow = 3.8;
constexpr double kRk4OrderHigh = 4.2;

// The truck with constant inputs: from 15 m/s towards the ≈23 m/s cruise speed of 3000 Nm on
// a 1 % slope. The approach is slow (time constant M/(ρ_a CdAf (v − W)) ≈ 350 s), so the run is
// long and the RK4 steps are large.
RightHandSide TruckRightHandSide() {
  return [](double, const State& x) {
    const TruckParams p;
    State xdot = State::Zero();
    xdot.head<2>() = TruckDynamics(p, TruckState<double>(x.head<2>()), 3000.0, 0.01);
    return xdot;
  };
}
const State kTruckStart(0.0, 15.0, 0.0);
constexpr double kTruckDuration = 400.0;

TEST(IntegratorOrder, EulerIsFirstOrderOnTheTruckModel) {
  for (const double order : ObservedOrders(Integrator::kEuler, TruckRightHandSide(), kTruckStart,
                                           kTruckDuration, {4.0, 2.0, 1.0, 0.5}, "Euler, truck")) {
    EXPECT_GE(order, kEulerOrderLow);
    EXPECT_LE(order, kEulerOrderHigh);
  }
}

TEST(IntegratorOrder, Rk4IsFourthOrderOnTheTruckModel) {
  for (const double order : ObservedOrders(Integrator::kRk4, TruckRightHandSide(), kTruckStart,
                                           kTruckDuration, {40.0, 20.0, 10.0}, "RK4, truck")) {
    EXPECT_GE(order, kRk4OrderLow);
    EXPECT_LE(order, kRk4OrderHigh);
  }
}

// Driver #2 with the smooth saturation (4.18), unsaturated: cruising at 22 m/s on a 0.5 %
// slope, the reference steps to 22.2 m/s. The loop's time constants are ≈ 2 s.
RightHandSide LoopRightHandSide() {
  return [](double, const State& x) -> State {
    return ClosedLoopTimeDynamics(TruckParams{}, DriverParams{}, DriverModel::kModel2,
                                  Saturation::kSmooth, TimeLoopState<double>(x), 22.2, 0.005);
  };
}
State LoopStart() {
  const TruckParams p;
  const double cruise_power = 22.0 * SteadyStateTorque(p, 22.0, 0.005) / p.r_wheel;
  return State(0.0, 22.0, Driver2IntegratorFromPower(DriverParams{}, cruise_power, 0.0));
}
constexpr double kLoopDuration = 8.0;

TEST(IntegratorOrder, EulerIsFirstOrderOnTheClosedLoop) {
  for (const double order :
       ObservedOrders(Integrator::kEuler, LoopRightHandSide(), LoopStart(), kLoopDuration,
                      {0.02, 0.01, 0.005, 0.0025}, "Euler, closed loop #2")) {
    EXPECT_GE(order, kEulerOrderLow);
    EXPECT_LE(order, kEulerOrderHigh);
  }
}

TEST(IntegratorOrder, Rk4IsFourthOrderOnTheClosedLoop) {
  for (const double order :
       ObservedOrders(Integrator::kRk4, LoopRightHandSide(), LoopStart(), kLoopDuration,
                      {0.4, 0.2, 0.1, 0.05}, "RK4, closed loop #2")) {
    EXPECT_GE(order, kRk4OrderLow);
    EXPECT_LE(order, kRk4OrderHigh);
  }
}

// Sanity of the reference itself: after 400 s the truck is close to the analytic cruise speed
// v* = W + sqrt((τ/r − C_roll m g cos θ − m g sin θ)/(½ CdAf ρ_a)) and still below it (the
// approach is monotone); the remaining gap is ~exp(−400/350) of the initial 8 m/s, well above 0.5.
TEST(IntegratorOrder, TruckRunApproachesCruise) {
  const TruckParams p;
  const double driving =
      3000.0 / p.r_wheel - p.C_roll * p.m * p.g * std::cos(0.01) - p.m * p.g * std::sin(0.01);
  const double cruise = p.W + std::sqrt(driving / (0.5 * p.CdAf * p.rho_a));
  const State end =
      Integrate(Integrator::kRk4, TruckRightHandSide(), kTruckStart, kTruckDuration, 1.0);
  EXPECT_LT(end(1), cruise);
  EXPECT_GT(end(1), cruise - 0.5 * (cruise - kTruckStart(1)));
  EXPECT_GT(TruckAcceleration(p, end(1), 3000.0, 0.01), 0.0);
}

}  // namespace
}  // namespace longhaul
