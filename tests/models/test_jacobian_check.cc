// The shared Jacobian checker (tests/support/jacobian_check.h) proves that it can fail: it
// accepts the autodiff and the correct analytic Jacobian of the truck model (2.4), and rejects
// an analytic Jacobian with a sign error or a missing cos θ factor, naming the failing entry.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>

#include "models/truck.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using models::EquivalentMass;
using models::TruckDynamics;
using models::TruckParams;
using models::TruckState;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using test_support::JacobianCheckResult;

// (2.4) as a map of x = (s, v, τ, θ) to (ṡ, v̇).
struct TruckDynamicsOfStateAndInputs {
  TruckParams params;

  template <typename T>
  Eigen::Matrix<T, 2, 1> operator()(const Eigen::Matrix<T, 4, 1>& x) const {
    return TruckDynamics(params.Cast<T>(), TruckState<T>(x.template head<2>()), x(2), x(3));
  }
};

// The Jacobian of (2.4) with respect to (s, v, τ, θ), derived by hand:
//   ∂ṡ/∂v = 1,
//   ∂v̇/∂v = −ρ_a CdAf (v − W) / M,   ∂v̇/∂τ = 1 / (r_wheel M),
//   ∂v̇/∂θ = (C_roll m g sin θ − m g cos θ) / M,   M = m + J_wheel / r_wheel².
Eigen::Matrix<double, 2, 4> AnalyticTruckJacobian(const TruckParams& p, const Eigen::Vector4d& x) {
  const double v = x(1);
  const double theta = x(3);
  const double mass = EquivalentMass(p);
  Eigen::Matrix<double, 2, 4> jacobian;
  jacobian << 0.0, 1.0, 0.0, 0.0,  //
      0.0, -p.rho_a * p.CdAf * (v - p.W) / mass, 1.0 / (p.r_wheel * mass),
      (p.C_roll * p.m * p.g * std::sin(theta) - p.m * p.g * std::cos(theta)) / mass;
  return jacobian;
}

// A realistic point: 22 m/s on a 2 % slope with 3000 Nm at the wheel.
const Eigen::Vector4d kPoint(1000.0, 22.0, 3000.0, 0.02);

JacobianCheckOptions TruckOptions() {
  JacobianCheckOptions options;
  options.name = "TruckDynamics (2.4)";
  options.row_names = {"sdot", "vdot"};
  options.col_names = {"s", "v", "tau", "theta"};
  return options;
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(JacobianCheck, AcceptsTheAutodiffJacobianOfTheTruckModel) {
  const JacobianCheckResult result =
      CheckJacobian(TruckDynamicsOfStateAndInputs{}, kPoint, TruckOptions());
  EXPECT_TRUE(result.ok) << result.report;
  EXPECT_LE(result.max_error, 1.0);
  EXPECT_TRUE(Contains(result.report, "matches")) << result.report;
}

TEST(JacobianCheck, AcceptsTheCorrectAnalyticJacobian) {
  const TruckParams params;
  const JacobianCheckResult result =
      CheckJacobian(TruckDynamicsOfStateAndInputs{params}, kPoint,
                    AnalyticTruckJacobian(params, kPoint), TruckOptions());
  EXPECT_TRUE(result.ok) << result.report;
}

TEST(JacobianCheck, RejectsASignErrorAndNamesTheEntry) {
  const TruckParams params;
  Eigen::Matrix<double, 2, 4> wrong = AnalyticTruckJacobian(params, kPoint);
  wrong(1, 2) = -wrong(1, 2);  // ∂v̇/∂τ with the wrong sign
  const JacobianCheckResult result =
      CheckJacobian(TruckDynamicsOfStateAndInputs{params}, kPoint, wrong, TruckOptions());
  EXPECT_FALSE(result.ok);
  EXPECT_GT(result.max_error, 1.0);
  EXPECT_EQ(result.worst_row, 1);
  EXPECT_EQ(result.worst_col, 2);
  EXPECT_TRUE(Contains(result.report, "d vdot / d tau")) << result.report;
  EXPECT_TRUE(Contains(result.report, "FAILS")) << result.report;
  // Only the wrong entry is reported.
  EXPECT_TRUE(Contains(result.report, "at 1 of 8 entries")) << result.report;
}

// −m g instead of −m g cos θ in ∂v̇/∂θ: at θ = 0.02 a relative error of only 1 − cos θ ≈ 2e-4,
// which the 1e-6 relative tolerance must still see.
TEST(JacobianCheck, RejectsAMissingCosThetaFactorAndNamesTheEntry) {
  const TruckParams p;
  Eigen::Matrix<double, 2, 4> wrong = AnalyticTruckJacobian(p, kPoint);
  wrong(1, 3) = (p.C_roll * p.m * p.g * std::sin(kPoint(3)) - p.m * p.g) / EquivalentMass(p);
  const JacobianCheckResult result =
      CheckJacobian(TruckDynamicsOfStateAndInputs{p}, kPoint, wrong, TruckOptions());
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.worst_row, 1);
  EXPECT_EQ(result.worst_col, 3);
  EXPECT_TRUE(Contains(result.report, "d vdot / d theta")) << result.report;
}

// The tolerance sits between roundoff and a wrong derivation: every entry scaled by 1 + 1e-9
// passes, by 1 + 1e-4 fails (1e-4 is below the 2e-4 of the missing cos θ above).
TEST(JacobianCheck, ToleranceSeparatesRoundoffFromWrongEntries) {
  const TruckParams params;
  const Eigen::Matrix<double, 2, 4> right = AnalyticTruckJacobian(params, kPoint);
  constexpr double kRoundoffLevelScaling = 1e-9;
  constexpr double kWrongScaling = 1e-4;
  const JacobianCheckResult close =
      CheckJacobian(TruckDynamicsOfStateAndInputs{params}, kPoint,
                    right * (1.0 + kRoundoffLevelScaling), TruckOptions());
  EXPECT_TRUE(close.ok) << close.report;
  const JacobianCheckResult off = CheckJacobian(TruckDynamicsOfStateAndInputs{params}, kPoint,
                                                right * (1.0 + kWrongScaling), TruckOptions());
  EXPECT_FALSE(off.ok) << off.report;
  // The four non-zero entries are wrong and all are listed.
  EXPECT_TRUE(Contains(off.report, "at 4 of 8 entries")) << off.report;
}

TEST(JacobianCheck, RejectsAJacobianOfTheWrongSize) {
  const Eigen::Matrix<double, 2, 3> wrong_size = Eigen::Matrix<double, 2, 3>::Zero();
  const JacobianCheckResult result =
      CheckJacobian(TruckDynamicsOfStateAndInputs{}, kPoint, wrong_size, TruckOptions());
  EXPECT_FALSE(result.ok);
  EXPECT_TRUE(Contains(result.report, "2x3")) << result.report;
}

TEST(JacobianCheck, RejectsNaN) {
  Eigen::Matrix<double, 2, 4> nan_jacobian = AnalyticTruckJacobian(TruckParams{}, kPoint);
  nan_jacobian(0, 0) = std::numeric_limits<double>::quiet_NaN();
  const JacobianCheckResult result =
      CheckJacobian(TruckDynamicsOfStateAndInputs{}, kPoint, nan_jacobian, TruckOptions());
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.worst_row, 0);
  EXPECT_EQ(result.worst_col, 0);
}

TEST(JacobianCheck, UnnamedEntriesAreNamedByIndex) {
  Eigen::Matrix<double, 2, 4> wrong = AnalyticTruckJacobian(TruckParams{}, kPoint);
  wrong(1, 2) *= 2.0;
  const JacobianCheckResult result = CheckJacobian(TruckDynamicsOfStateAndInputs{}, kPoint, wrong);
  EXPECT_FALSE(result.ok);
  EXPECT_TRUE(Contains(result.report, "d f[1] / d x[2]")) << result.report;
}

// Scalar outputs, and dynamic sizes through the given-Jacobian overload:
// f(x) = x0² sin x1, ∇f = (2 x0 sin x1, x0² cos x1).
struct ScalarFunction {
  template <typename T>
  T operator()(const Eigen::Matrix<T, 2, 1>& x) const {
    using std::sin;
    return x(0) * x(0) * sin(x(1));
  }
  double operator()(const Eigen::VectorXd& x) const { return x(0) * x(0) * std::sin(x(1)); }
};

TEST(JacobianCheck, HandlesScalarOutputsAndDynamicSizes) {
  const Eigen::Vector2d x(3.0, 0.7);
  const JacobianCheckResult autodiff = CheckJacobian(ScalarFunction{}, x);
  EXPECT_TRUE(autodiff.ok) << autodiff.report;
  ASSERT_EQ(autodiff.jacobian.rows(), 1);
  ASSERT_EQ(autodiff.jacobian.cols(), 2);

  const Eigen::VectorXd dynamic_x = x;
  Eigen::RowVector2d gradient(2.0 * x(0) * std::sin(x(1)), x(0) * x(0) * std::cos(x(1)));
  EXPECT_TRUE(CheckJacobian(ScalarFunction{}, dynamic_x, gradient).ok);
  gradient(1) = x(0) * x(0) * std::sin(x(1));  // sin for cos
  EXPECT_FALSE(CheckJacobian(ScalarFunction{}, dynamic_x, gradient).ok);
}

// A variable whose magnitude is far below 1, such as the smoothness a ≈ 5e-6 1/W of (4.17),
// needs its own scale: the default step cbrt(eps)·1 ≈ 6e-6 exceeds the value itself and the
// central difference of atan(a p) (p = 1e5 W) is no derivative at all. With the scale 1e-6
// the check passes.
TEST(JacobianCheck, TinyVariablesNeedTheirOwnScale) {
  const auto functor = []<typename T>(const Eigen::Matrix<T, 1, 1>& a) -> T {
    using std::atan;
    return atan(a(0) * T(1e5));
  };
  const Eigen::Matrix<double, 1, 1> a(5e-6);
  EXPECT_FALSE(CheckJacobian(functor, a).ok);
  JacobianCheckOptions options;
  options.variable_scales = {1e-6};
  const JacobianCheckResult scaled = CheckJacobian(functor, a, options);
  EXPECT_TRUE(scaled.ok) << scaled.report;
}

}  // namespace
}  // namespace longhaul
