// Gauss-Newton SQP on one MHE window: convergence to a point that satisfies the KKT conditions of
// (3.17), from poor initial guesses, with every back end; failures are statuses; the covariance
// (3.33) matches the scatter of the estimate over many noise draws.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "estimation/sqp.h"
#include "tests/estimation/window_fixtures.h"

namespace longhaul {
namespace {

using testing::ConstructedLog;
using testing::MakeWindow;
using testing::TruckWithGuess;
using testing::TrueValue;

using testing::kA;
using testing::kC;
using testing::kW;

// The first-order conditions of (3.17) at z, checked without the solver's linear algebra: the
// multipliers of the dynamics come from the adjoint recursion that stationarity in x_1..x_N
// imposes, λ_{N−1} = −∇_{x_N}(½J), λ_{k−1} = A_kᵀλ_k − ∇_{x_k}(½J); then stationarity in x_0,
// every u_k and ρ is what remains to hold.
struct KktResidual {
  double stationarity;
  double feasibility;
};

KktResidual EvaluateKkt(const MheWindow& window, const MheVariables& z,
                        const ParameterMatrix& rho_covariance) {
  const int n = window.horizon();
  const int np = window.num_parameters();
  const Eigen::Vector2d qx = window.state_weight(), qu = window.input_weight();
  auto F = [&](int k, const Eigen::Vector2d& x, const Eigen::Vector2d& u,
               const ParameterVector& rho) {
    return Eigen::Vector2d(window.StageTransition<double>(k, x, u(0), u(1), rho.data()));
  };
  // ∂F from the window's linearization (autodiff of the model, which the model tests check
  // against central differences); the multipliers and every residual are formed here.
  WindowQp qp = window.MakeQp();
  window.Linearize(z, &qp);
  double feasibility = 0.0;
  for (int k = 0; k < n; ++k) {
    feasibility =
        std::max(feasibility, (z.x[k + 1] - F(k, z.x[k], z.u[k], z.rho)).cwiseAbs().maxCoeff());
  }
  Eigen::VectorXd xi(2 + np);
  xi << z.x[0], z.rho;
  const Eigen::VectorXd arrival =
      window.arrival().information * (xi - Eigen::VectorXd(window.arrival().mean));

  // Lagrangian ½J + Σ_k λ_kᵀ (x_{k+1} − F(x_k, u_k, ρ)).
  // Each residual is a derivative of ½J; times the standard deviation of its variable (σ of the
  // noise for x_0, τ, θ; the reported one for ρ) it is the change of ½J over one standard
  // deviation, a dimensionless number.
  const NoiseDeviations& sigma = window.sigma();
  double worst = 0.0;
  auto check = [&worst](double residual, double deviation) {
    worst = std::max(worst, std::abs(residual) * deviation);
  };
  Eigen::Vector2d lambda = -qx.cwiseProduct(z.x[n] - window.measured_state(n));
  Eigen::VectorXd rho_residual = arrival.tail(np);
  for (int k = n - 1; k >= 0; --k) {
    const StageLinearization& j = qp.dynamics[k];
    // ∂L/∂u_k = Q_u(u_k − u^m_k) − B_kᵀλ_k.
    const Eigen::Vector2d gu = qu.cwiseProduct(z.u[k] - window.measured_input(k));
    const Eigen::Vector2d bl = j.B.transpose() * lambda;
    for (int i = 0; i < 2; ++i) check(gu(i) - bl(i), i == 0 ? sigma.tau : sigma.theta);
    rho_residual -= j.E.transpose() * lambda;
    Eigen::Vector2d gx = qx.cwiseProduct(z.x[k] - window.measured_state(k));
    const Eigen::Vector2d al = j.A.transpose() * lambda;
    if (k == 0) {
      gx += arrival.head(2);
      for (int i = 0; i < 2; ++i) check(gx(i) - al(i), i == 0 ? sigma.s : sigma.v);
    } else {
      lambda = al - gx;  // stationarity in x_k defines λ_{k−1}
    }
  }
  for (int p = 0; p < np; ++p) check(rho_residual(p), std::sqrt(rho_covariance(p, p)));
  return {worst, feasibility};
}

class SqpWindows : public ::testing::TestWithParam<std::vector<TruckParameter>> {};

// The converged point satisfies the KKT conditions of (3.17): the dynamics hold and the Lagrangian
// is stationary, to the 1e-8 (relative to the terms of each condition; the convergence
// test, a scaled step ≤ 1e-10, leaves residuals of that order).
TEST_P(SqpWindows, ConvergedSolutionSatisfiesKktConditions) {
  const std::vector<TruckParameter>& estimated = GetParam();
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 30.0, 11);
  std::vector<double> guess;
  for (TruckParameter p : estimated) guess.push_back(TrueValue(p) * 1.3 + (p == kW ? 1.0 : 0.0));
  const MheWindow window = MakeWindow(log, estimated, TruckWithGuess(estimated, guess), 70, 40);
  SqpSolver solver(70, static_cast<int>(estimated.size()));
  MheVariables z = window.InitialGuess();
  const SolverSummary summary = solver.Solve(window, &z);
  ASSERT_TRUE(summary.converged()) << summary.FullReport();
  ParameterMatrix covariance;
  ASSERT_EQ(solver.Covariance(window, z, &covariance), KktStatus::kOk);
  const KktResidual residual = EvaluateKkt(window, z, covariance);
  constexpr double kKktTolerance = 1e-8;
  // The check can fail: one Gauss-Newton step from the measurements is far from optimal.
  MheVariables early = window.InitialGuess();
  SqpSolver(70, static_cast<int>(estimated.size())).Iterate(window, &early, 1);
  EXPECT_GT(EvaluateKkt(window, early, covariance).stationarity, 1e3 * kKktTolerance);
  EXPECT_LT(residual.feasibility, kKktTolerance);
  EXPECT_LT(residual.stationarity, kKktTolerance);
}

// All back ends and both step rules reach the same optimum, from initial guesses 50 % off.
TEST_P(SqpWindows, EveryBackendReachesTheSameOptimumFromPoorGuesses) {
  const std::vector<TruckParameter>& estimated = GetParam();
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 30.0, 12);
  std::vector<double> guess;
  for (TruckParameter p : estimated) guess.push_back(TrueValue(p) * (p == kW ? 0.5 : 1.5));
  const MheWindow window = MakeWindow(log, estimated, TruckWithGuess(estimated, guess), 70, 100);
  const int np = static_cast<int>(estimated.size());
  ParameterVector reference;
  double reference_cost = 0.0;
  for (KktBackend backend : {KktBackend::kDense, KktBackend::kSparse, KktBackend::kRiccati}) {
    for (Globalization g : {Globalization::kBacktracking, Globalization::kFullStep}) {
      SqpOptions options;
      options.kkt = backend;
      options.globalization = g;
      SqpSolver solver(70, np, options);
      MheVariables z = window.InitialGuess();
      const SolverSummary summary = solver.Solve(window, &z);
      ASSERT_TRUE(summary.converged()) << KktBackendName(backend) << "\n" << summary.FullReport();
      if (reference.size() == 0) {
        reference = z.rho;
        reference_cost = summary.final_cost;
        continue;
      }
      // Converged to a scaled step of 1e-10: estimates agree to 1e-7 relative, cost to 1e-10.
      for (int j = 0; j < np; ++j) {
        EXPECT_NEAR(z.rho(j), reference(j), 1e-7 * std::abs(reference(j)))
            << KktBackendName(backend);
      }
      EXPECT_NEAR(summary.final_cost, reference_cost, 1e-10 * reference_cost);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Subsets, SqpWindows,
                         ::testing::Values(std::vector<TruckParameter>{kC},
                                           std::vector<TruckParameter>{kA},
                                           std::vector<TruckParameter>{kW},
                                           std::vector<TruckParameter>{kC, kA},
                                           std::vector<TruckParameter>{kC, kA, kW}),
                         [](const auto& info) {
                           std::string name;
                           for (TruckParameter p : info.param) name += ParameterName(p);
                           return name;
                         });

// A measurement that is not finite gives a status and leaves z as it was.
TEST(Sqp, NonFiniteDataIsAStatusAndKeepsTheEstimate) {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 10.0, 1);
  const MheWindow window = testing::WindowWithNonFiniteSpeed(log);
  SqpSolver solver(20, 1);
  MheVariables z = window.InitialGuess();
  z.x[5](1) = 20.0;
  const double before = z.rho(0);
  const SolverSummary summary = solver.Solve(window, &z);
  EXPECT_EQ(summary.status, SolverStatus::kNonFinite) << summary.FullReport();
  EXPECT_EQ(z.rho(0), before);
  EXPECT_FALSE(summary.message.empty());
}

TEST(Sqp, DefaultOptionsAreValidAndBadOnesRejected) {
  std::string why;
  EXPECT_TRUE(SqpOptions{}.IsValid(&why)) << why;
  SqpOptions bad;
  bad.armijo = 0.7;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("armijo"), std::string::npos);
  EXPECT_THROW(SqpSolver(10, 1, bad), OptionError);
}

// Over 200 noise draws of one window the spread of the converged estimate matches the standard
// deviation that (3.33) reports. With 200 draws the sample deviation itself scatters by
// 1/sqrt(2·200) = 5 %, so the 20 % bound is four of those spreads.
TEST(Covariance, MatchesTheScatterOverManySeeds) {
  for (TruckParameter parameter : {kC, kA, kW}) {
    // 30 s: long enough that the estimate's spread is small against its value, where the
    // first-order covariance (3.33) is meant to hold (a 7 s window spreads CdAf by >100 %).
    const int horizon = 300;
    std::vector<double> estimates;
    double reported = 0.0;
    const int seeds = 200;
    for (int seed = 1; seed <= seeds; ++seed) {
      const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 30.5, 1000 + seed);
      const MheWindow window =
          MakeWindow(log, {parameter}, models::TruckParams{}, horizon, 0, /*arrival_weight=*/0.0);
      SqpSolver solver(horizon, 1);
      MheVariables z = window.InitialGuess();
      const SolverSummary summary = solver.Solve(window, &z);
      ASSERT_TRUE(summary.converged()) << summary.FullReport();
      ParameterMatrix covariance;
      ASSERT_EQ(solver.Covariance(window, z, &covariance), KktStatus::kOk);
      estimates.push_back(z.rho(0));
      reported += std::sqrt(covariance(0, 0)) / seeds;
    }
    const double mean = std::accumulate(estimates.begin(), estimates.end(), 0.0) / seeds;
    double sum_squares = 0.0;
    for (double e : estimates) sum_squares += (e - mean) * (e - mean);
    const double empirical = std::sqrt(sum_squares / (seeds - 1));
    EXPECT_NEAR(empirical / reported, 1.0, 0.20)
        << ParameterName(parameter) << ": empirical " << empirical << ", reported " << reported;
    std::printf("covariance %s: empirical std %.4g, reported %.4g, ratio %.3f\n",
                ParameterName(parameter), empirical, reported, empirical / reported);
  }
}

}  // namespace
}  // namespace longhaul
