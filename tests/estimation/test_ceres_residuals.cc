// The Ceres residuals of an MHE window: the Jacobians Ceres receives (autodiff of the one model)
// against central differences with the shared checker, the whitening (Σ r² = J of (3.13)), and
// the square root of a semi-definite arrival information.
#include <ceres/cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

#include "estimation/ceres/window_residuals.h"
#include "tests/estimation/window_fixtures.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using internal::ResidualContext;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using testing::ConstructedLog;
using testing::MakeWindow;

using testing::kA;
using testing::kC;
using testing::kW;

// A cost function seen as a map from its parameter blocks, stacked, to its residuals.
struct StackedCost {
  const ceres::CostFunction* cost;

  std::vector<const double*> Blocks(const Eigen::VectorXd& x) const {
    std::vector<const double*> blocks;
    int offset = 0;
    for (int size : cost->parameter_block_sizes()) {
      blocks.push_back(x.data() + offset);
      offset += size;
    }
    return blocks;
  }
  Eigen::VectorXd operator()(const Eigen::VectorXd& x) const {
    Eigen::VectorXd residual(cost->num_residuals());
    EXPECT_TRUE(cost->Evaluate(Blocks(x).data(), residual.data(), nullptr));
    return residual;
  }
  // The Jacobian that Ceres receives, assembled from the per-block row-major Jacobians.
  Eigen::MatrixXd Jacobian(const Eigen::VectorXd& x) const {
    const int rows = cost->num_residuals();
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> parts;
    std::vector<double*> pointers;
    for (int size : cost->parameter_block_sizes()) {
      parts.emplace_back(rows, size);
      pointers.push_back(parts.back().data());
    }
    // emplace_back may have moved the earlier parts: take the pointers once all exist.
    for (std::size_t b = 0; b < parts.size(); ++b) pointers[b] = parts[b].data();
    Eigen::VectorXd residual(rows);
    EXPECT_TRUE(cost->Evaluate(Blocks(x).data(), residual.data(), pointers.data()));
    Eigen::MatrixXd jacobian(rows, x.size());
    int offset = 0;
    for (const auto& part : parts) {
      jacobian.middleCols(offset, part.cols()) = part;
      offset += static_cast<int>(part.cols());
    }
    return jacobian;
  }
  int size() const {
    int n = 0;
    for (int size : cost->parameter_block_sizes()) n += size;
    return n;
  }
};

class ResidualJacobians : public ::testing::Test {
 protected:
  ResidualJacobians()
      : log_(ConstructedLog(ConstructedKind::kRich, 10.0, 4)),
        estimated_{kC, kA, kW},
        window_(MakeWindow(log_, estimated_, models::TruckParams{}, kHorizon, 20)) {
    context_.window = &window_;
    // A full Π (as the updated arrival gives) so that every entry of the arrival Jacobian is
    // exercised: Π = GᵀG + diag(0, 0, q_A).
    Eigen::Matrix<double, 5, 5> g = Eigen::Matrix<double, 5, 5>::Random();
    AugmentedMatrix pi = g.transpose() * g;
    for (int j = 0; j < 3; ++j) pi(2 + j, 2 + j) += 0.5;
    ArrivalCost arrival = window_.arrival();
    arrival.information = pi;
    arrival.mean << 3.0, 21.0, 0.005, 4.5, 4.0;
    window_.SetArrival(arrival);
    EXPECT_TRUE(internal::ArrivalSquareRoot(pi, &context_.arrival_root));
    context_.defect_weight = {1.0 / 1e-3, 1.0 / 1e-4};
  }

  // A point away from the measurements and from the truth.
  Eigen::VectorXd Perturbed(const Eigen::VectorXd& x, double amount) const {
    std::mt19937 random(7);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    Eigen::VectorXd y = x;
    for (Eigen::Index i = 0; i < y.size(); ++i) y(i) *= 1.0 + amount * unit(random);
    return y;
  }

  static constexpr int kHorizon = 8;
  MeasurementLog log_;
  std::vector<TruckParameter> estimated_;
  MheWindow window_;
  ResidualContext context_;
};

TEST_F(ResidualJacobians, DefectMatchesCentralDifferences) {
  const auto cost = internal::MakeDefectResidual(&context_, 3, static_cast<int>(estimated_.size()));
  const StackedCost stacked{cost.get()};
  ASSERT_EQ(stacked.size(), 2 + 2 + 3 + 2);
  Eigen::VectorXd x(9);
  x << 105.0, 21.3, 2400.0, 0.012, 0.0055, 4.9, 4.2, 107.1, 21.31;
  JacobianCheckOptions options;
  options.name = "defect x_{k+1} − F(x_k, u_k, ρ)";
  options.col_names = {"s_k", "v_k", "tau_k", "theta_k", "C_roll", "CdAf", "W", "s_k+1", "v_k+1"};
  options.variable_scales = {1, 1, 1, 1, 1e-3, 1, 1, 1, 1};
  // The defect of the speed vanishes by cancellation of terms of order v/σ_wv ≈ 2e5.
  options.output_scales = {1e6, 3e5};
  const auto result = CheckJacobian(stacked, x, stacked.Jacobian(x), options);
  EXPECT_TRUE(result.ok) << result.report;
  // ∂r/∂x_{k+1} = diag(1/σ_w): the whitening is in the Jacobian too.
  EXPECT_DOUBLE_EQ(result.jacobian(0, 7), 1e3);
  EXPECT_DOUBLE_EQ(result.jacobian(1, 8), 1e4);
}

TEST_F(ResidualJacobians, TrajectoryMatchesCentralDifferences) {
  const auto cost = internal::MakeTrajectoryResidual(&context_, kHorizon, 3);
  const StackedCost stacked{cost.get()};
  ASSERT_EQ(stacked.size(), 2 + 3 + 2 * kHorizon);
  ASSERT_EQ(cost->num_residuals(), 2 * (kHorizon + 1));
  Eigen::VectorXd x(stacked.size());
  x.head(2) = window_.measured_state(0);
  x.segment(2, 3) << 0.0055, 4.9, 4.2;
  for (int k = 0; k < kHorizon; ++k) x.segment(5 + 2 * k, 2) = window_.measured_input(k);
  x = Perturbed(x, 0.05);
  JacobianCheckOptions options;
  options.name = "single-shooting trajectory";
  options.variable_scales.assign(x.size(), 1.0);
  options.variable_scales[2] = 1e-3;
  // Residuals (x_k − x^m_k)/σ of order 1..10 made of states of order 1e2/σ.
  options.output_scales.assign(cost->num_residuals(), 100.0);
  const auto result = CheckJacobian(stacked, x, stacked.Jacobian(x), options);
  EXPECT_TRUE(result.ok) << result.report;
  // The states do not depend on later inputs: x_1 on u_0 only.
  EXPECT_EQ(result.jacobian(2, 5 + 2), 0.0);
  EXPECT_NE(result.jacobian(3, 5), 0.0);
}

TEST_F(ResidualJacobians, ArrivalAndMeasurementsMatchCentralDifferences) {
  const auto arrival = internal::MakeArrivalResidual(&context_, 3);
  const StackedCost stacked{arrival.get()};
  Eigen::VectorXd x(5);
  x << 2.0, 20.5, 0.006, 5.0, 3.0;
  JacobianCheckOptions options;
  options.name = "arrival R(ξ_0 − ξ̄)";
  options.variable_scales = {1, 1, 1e-3, 1, 1};
  const auto result = CheckJacobian(stacked, x, stacked.Jacobian(x), options);
  EXPECT_TRUE(result.ok) << result.report;
  // The arrival Jacobian is R itself.
  EXPECT_LT((result.jacobian - Eigen::MatrixXd(context_.arrival_root)).cwiseAbs().maxCoeff(),
            1e-12 * context_.arrival_root.cwiseAbs().maxCoeff());
  for (bool input : {false, true}) {
    const auto cost = input ? internal::MakeInputResidual(&context_, 3)
                            : internal::MakeStateResidual(&context_, 3);
    const StackedCost measurement{cost.get()};
    const Eigen::Vector2d y = input ? Eigen::Vector2d(2500.0, 0.01) : Eigen::Vector2d(60.0, 20.0);
    const auto check =
        CheckJacobian(measurement, Eigen::VectorXd(y), measurement.Jacobian(Eigen::VectorXd(y)),
                      JacobianCheckOptions{});
    EXPECT_TRUE(check.ok) << check.report;
  }
}

// Σ r² over the residuals of each formulation is J of (3.13), evaluated independently by the
// window, at a point that is neither the measurements nor feasible.
TEST_F(ResidualJacobians, SquaredResidualsAreTheObjective) {
  MheVariables z = window_.InitialGuess();
  z.rho << 0.0052, 4.6, 4.4;
  for (int k = 0; k < kHorizon; ++k) z.u[k] += Eigen::Vector2d(30.0 * (k % 3 - 1), 1e-3);
  for (auto& x : z.x) x += Eigen::Vector2d(1.5, -0.2);
  auto squares = [](const ceres::CostFunction& cost, std::vector<const double*> blocks) {
    Eigen::VectorXd r(cost.num_residuals());
    EXPECT_TRUE(cost.Evaluate(blocks.data(), r.data(), nullptr));
    return r.squaredNorm();
  };
  double measurements =
      squares(*internal::MakeArrivalResidual(&context_, 3), {z.x[0].data(), z.rho.data()});
  for (int k = 0; k < kHorizon; ++k) {
    measurements += squares(*internal::MakeInputResidual(&context_, k), {z.u[k].data()});
  }
  // Multiple shooting without the defects: the measured states.
  double multiple = measurements;
  for (int k = 0; k <= kHorizon; ++k) {
    multiple += squares(*internal::MakeStateResidual(&context_, k), {z.x[k].data()});
  }
  // J is a sum of terms of order 1..1e3: round-off of the order of 1e-15 relative.
  EXPECT_NEAR(multiple, window_.Objective(z), 1e-12 * window_.Objective(z));
  // Single shooting: the states simulated from x_0.
  std::vector<const double*> blocks = {z.x[0].data(), z.rho.data()};
  for (int k = 0; k < kHorizon; ++k) blocks.push_back(z.u[k].data());
  const double single =
      measurements + squares(*internal::MakeTrajectoryResidual(&context_, kHorizon, 3), blocks);
  MheVariables simulated = z;
  internal::SimulateStates(window_, z.x[0], z.u, z.rho, &simulated.x);
  // SimulateStates and MaxDefect evaluate the same Transition<double>: equal in one build, a few
  // ulps apart where a compiler fuses a·b + c differently in the two; the states are below 128 m
  // and 32 m/s here (ulp ≤ 1.4e-14), so 1e-12 is ≥ 70 ulps.
  EXPECT_LT(window_.MaxDefect(simulated), 1e-12);
  EXPECT_NEAR(single, window_.Objective(simulated), 1e-12 * window_.Objective(simulated));
}

TEST(ArrivalSquareRoot, ReconstructsSemiDefiniteAndDefiniteInformation) {
  // The thesis form diag(0, 0, q_A, ...) with several parameters (pivoting matters), and a full
  // positive definite matrix.
  AugmentedMatrix thesis = AugmentedMatrix::Zero(5, 5);
  thesis.diagonal() << 0.0, 0.0, 0.5, 2.0, 0.25;
  Eigen::Matrix4d g;
  g << 2, 1, 0, 0, 1, 3, 1, 0, 0, 1, 4, 1, 0, 0, 1, 5;
  const AugmentedMatrix full = g.transpose() * g;
  for (const AugmentedMatrix& pi : {thesis, full}) {
    AugmentedMatrix root;
    ASSERT_TRUE(internal::ArrivalSquareRoot(pi, &root));
    EXPECT_LT((root.transpose() * root - pi).cwiseAbs().maxCoeff(),
              1e-12 * pi.cwiseAbs().maxCoeff())
        << pi;
  }
  AugmentedMatrix indefinite = AugmentedMatrix::Identity(3, 3);
  indefinite(1, 1) = -1.0;
  AugmentedMatrix root;
  EXPECT_FALSE(internal::ArrivalSquareRoot(indefinite, &root));
  AugmentedMatrix asymmetric = AugmentedMatrix::Identity(3, 3);
  asymmetric(0, 1) = 0.5;
  EXPECT_FALSE(internal::ArrivalSquareRoot(asymmetric, &root));
}

}  // namespace
}  // namespace longhaul
