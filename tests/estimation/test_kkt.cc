// The three KKT back ends (3.11) return the same step and the same covariance (3.33), the Riccati
// recursion allocates nothing, and bad systems are statuses, not crashes.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>

#include "estimation/kkt.h"
#include "estimation/kkt_layout.h"
#include "tests/estimation/window_fixtures.h"
#include "tests/support/allocation_counter.h"

namespace longhaul {
namespace {

using testing::ConstructedLog;
using testing::MakeWindow;
using testing::TruckWithGuess;

using testing::kA;
using testing::kC;
using testing::kW;

// The bound: all back ends return the same step to 1e-9 relative.
constexpr double kStepAgreement = 1e-9;

// ‖a − b‖∞ / ‖b‖∞ over each block of the step (states, inputs, parameters), the worst block.
double RelativeDifference(const WindowStep& a, const WindowStep& b) {
  double ds = 0, ns = 0, du = 0, nu = 0;
  for (std::size_t k = 0; k < b.dx.size(); ++k) {
    ds = std::max(ds, (a.dx[k] - b.dx[k]).cwiseAbs().maxCoeff());
    ns = std::max(ns, b.dx[k].cwiseAbs().maxCoeff());
  }
  for (std::size_t k = 0; k < b.du.size(); ++k) {
    // τ and θ differ by 1e6 in scale: compare each in its own units.
    for (int i = 0; i < 2; ++i) {
      double scale = 0;
      for (const auto& d : b.du) scale = std::max(scale, std::abs(d(i)));
      du = std::max(du, std::abs(a.du[k](i) - b.du[k](i)) / scale);
    }
  }
  nu = 1.0;
  double dr = 0;
  for (int j = 0; j < b.drho.size(); ++j) {
    dr = std::max(dr, std::abs(a.drho(j) - b.drho(j)) / std::abs(b.drho(j)));
  }
  return std::max({ds / ns, du / nu, dr});
}

struct Case {
  const char* name;
  ConstructedKind kind;
  std::vector<TruckParameter> estimated;
  std::vector<double> guess;
  int horizon;
  bool full_arrival;  // a dense Π on (s, v, ρ), as the updated arrival makes
};

class KktBackends : public ::testing::TestWithParam<Case> {};

WindowQp QpFor(const Case& c, MheWindow* window_out = nullptr) {
  const MeasurementLog log = ConstructedLog(c.kind, 60.0, 3);
  MheWindow window =
      MakeWindow(log, c.estimated, TruckWithGuess(c.estimated, c.guess), c.horizon, 17);
  if (c.full_arrival) {
    const int nx = 2 + static_cast<int>(c.estimated.size());
    AugmentedMatrix root = AugmentedMatrix::Random(nx, nx);
    ArrivalCost arrival = window.arrival();
    arrival.information = root * root.transpose() + AugmentedMatrix::Identity(nx, nx);
    arrival.mean.head<2>() = window.measured_state(0) + Eigen::Vector2d(3.0, 0.2);
    window.SetArrival(arrival);
  }
  WindowQp qp = window.MakeQp();
  // Linearize away from the measurements so that defects and gradients are all non-zero.
  MheVariables z = window.InitialGuess();
  for (std::size_t k = 0; k < z.x.size(); ++k) z.x[k] += Eigen::Vector2d(0.3 * std::sin(k), 0.05);
  window.Linearize(z, &qp);
  if (window_out != nullptr) *window_out = window;
  return qp;
}

TEST_P(KktBackends, SameStep) {
  const Case& c = GetParam();
  const WindowQp qp = QpFor(c);
  const int np = static_cast<int>(c.estimated.size());
  WindowStep dense, sparse, riccati;
  for (WindowStep* s : {&dense, &sparse, &riccati}) s->Resize(c.horizon, np);
  ASSERT_EQ(MakeKktSolver(KktBackend::kDense, c.horizon, np)->Solve(qp, &dense), KktStatus::kOk);
  ASSERT_EQ(MakeKktSolver(KktBackend::kSparse, c.horizon, np)->Solve(qp, &sparse), KktStatus::kOk);
  ASSERT_EQ(MakeKktSolver(KktBackend::kRiccati, c.horizon, np)->Solve(qp, &riccati),
            KktStatus::kOk);
  EXPECT_LT(RelativeDifference(sparse, dense), kStepAgreement);
  EXPECT_LT(RelativeDifference(riccati, dense), kStepAgreement);
  std::printf("%s: step, sparse vs dense %.2e, riccati vs dense %.2e (bound %.0e)\n", c.name,
              RelativeDifference(sparse, dense), RelativeDifference(riccati, dense),
              kStepAgreement);
  // Dense and sparse also agree on the multipliers.
  for (std::size_t k = 0; k < dense.lambda.size(); ++k) {
    EXPECT_LT((sparse.lambda[k] - dense.lambda[k]).norm(),
              kStepAgreement * (1.0 + dense.lambda[k].norm()));
  }
}

// κ₂(𝒩ᵀH𝒩): the condition number of the reduced Hessian whose inverse, seen through the ρ rows of
// the null-space basis 𝒩, is the covariance (3.33). It is the covariance's sensitivity to
// rounding: a backward-stable computation of it (each back end is one: Householder QR and LDLT,
// LU of the KKT matrix, the Riccati recursion) returns it to about ε·κ₂ relative.
double ReducedHessianCondition(const WindowQp& qp, int horizon, int num_parameters) {
  const internal::KktLayout layout(horizon, num_parameters);
  Eigen::MatrixXd hessian, jacobian;
  layout.Hessian(qp, &hessian);
  layout.ConstraintJacobian(qp, &jacobian);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(jacobian.transpose());
  const Eigen::MatrixXd q = qr.householderQ();
  const Eigen::MatrixXd null_space = q.rightCols(layout.variables() - layout.constraints());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(null_space.transpose() * hessian *
                                                             null_space);
  return eigen.eigenvalues().maxCoeff() / eigen.eigenvalues().minCoeff();
}

// Dense evaluates 𝒩(𝒩ᵀH𝒩)⁻¹𝒩ᵀ literally, sparse inverts the KKT matrix, Riccati the information
// of ξ_0: three computations of one matrix. Each is within about ε·κ₂(𝒩ᵀH𝒩) of the exact one
// (relative to its largest entry), so two agree within twice that. The windows here have κ₂ ≈
// 4.5e8, i.e. a bound of ≈ 2e-7; measured: sparse and Riccati agree to a few ε, dense is off by
// up to 1e-8 (the formed 𝒩ᵀH𝒩 carries the rounding), on CPUs with and without FMA in libm.
// A fixed bound fitted to one machine's error (1e-8, 2 % above one CPU's 1.02e-8) failed on
// another; this one follows the problem.
TEST_P(KktBackends, SameCovariance) {
  const Case& c = GetParam();
  const WindowQp qp = QpFor(c);
  const int np = static_cast<int>(c.estimated.size());
  ParameterMatrix dense, sparse, riccati;
  ASSERT_EQ(MakeKktSolver(KktBackend::kDense, c.horizon, np)->ParameterCovariance(qp, &dense),
            KktStatus::kOk);
  ASSERT_EQ(MakeKktSolver(KktBackend::kSparse, c.horizon, np)->ParameterCovariance(qp, &sparse),
            KktStatus::kOk);
  ASSERT_EQ(MakeKktSolver(KktBackend::kRiccati, c.horizon, np)->ParameterCovariance(qp, &riccati),
            KktStatus::kOk);
  constexpr double kBackwardStableComputations = 2.0;  // two results, each within ε·κ₂
  const double condition = ReducedHessianCondition(qp, c.horizon, np);
  const double agreement =
      kBackwardStableComputations * std::numeric_limits<double>::epsilon() * condition;
  // A bound of 1e-6 or more would no longer tell a wrong covariance from round-off: the windows
  // must stay that well conditioned for the test to mean something.
  ASSERT_LT(agreement, 1e-6) << "κ₂ = " << condition;
  const double scale = dense.cwiseAbs().maxCoeff();
  EXPECT_LT((sparse - dense).cwiseAbs().maxCoeff(), agreement * scale) << "κ₂ = " << condition;
  EXPECT_LT((riccati - dense).cwiseAbs().maxCoeff(), agreement * scale) << "κ₂ = " << condition;
  EXPECT_LT((riccati - sparse).cwiseAbs().maxCoeff(), agreement * scale) << "κ₂ = " << condition;
  std::printf("%s: covariance, κ₂ %.2e, bound %.2e; sparse %.2e, riccati %.2e off dense\n", c.name,
              condition, agreement, (sparse - dense).cwiseAbs().maxCoeff() / scale,
              (riccati - dense).cwiseAbs().maxCoeff() / scale);
  EXPECT_TRUE((dense.diagonal().array() > 0.0).all());
}

INSTANTIATE_TEST_SUITE_P(
    Windows, KktBackends,
    ::testing::Values(
        Case{"rich_Croll", ConstructedKind::kRich, {kC}, {0.006}, 50, false},
        Case{"poor_CdAf", ConstructedKind::kPoor, {kA}, {3.0}, 70, false},
        Case{"rich_W_full", ConstructedKind::kRich, {kW}, {2.0}, 30, true},
        Case{"rich_CdAf_W", ConstructedKind::kRich, {kA, kW}, {4.0, 3.0}, 70, false},
        Case{"rich_all_full", ConstructedKind::kRich, {kC, kA, kW}, {0.006, 4.0, 3.0}, 140, true},
        Case{"poor_all", ConstructedKind::kPoor, {kC, kA, kW}, {0.005, 4.5, 4.0}, 25, false}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(RiccatiKkt, SolvesWithoutAllocating) {
  const Case c{"", ConstructedKind::kRich, {kC, kA, kW}, {0.006, 4.0, 3.0}, 140, true};
  const WindowQp qp = QpFor(c);
  auto solver = MakeKktSolver(KktBackend::kRiccati, c.horizon, 3);
  WindowStep step;
  step.Resize(c.horizon, 3);
  ASSERT_EQ(solver->Solve(qp, &step), KktStatus::kOk);  // warm-up
  const std::size_t before = testing::AllocationCount();
  const KktStatus status = solver->Solve(qp, &step);
  const std::size_t after = testing::AllocationCount();
  EXPECT_EQ(status, KktStatus::kOk);
  EXPECT_EQ(after - before, 0u) << "the Riccati solve allocated";
}

// The step makes the linearized dynamics hold: Δx_{k+1} = AΔx_k + BΔu_k + EΔρ + defect.
TEST(RiccatiKkt, StepSatisfiesTheLinearizedDynamics) {
  const Case c{"", ConstructedKind::kRich, {kA, kW}, {4.0, 3.0}, 70, true};
  const WindowQp qp = QpFor(c);
  WindowStep step;
  step.Resize(c.horizon, 2);
  ASSERT_EQ(MakeKktSolver(KktBackend::kRiccati, c.horizon, 2)->Solve(qp, &step), KktStatus::kOk);
  for (int k = 0; k < c.horizon; ++k) {
    const StageLinearization& d = qp.dynamics[k];
    const Eigen::Vector2d predicted =
        d.A * step.dx[k] + d.B * step.du[k] + d.E * step.drho + d.defect;
    EXPECT_LT((predicted - step.dx[k + 1]).norm(), 1e-12 * (1.0 + step.dx[k + 1].norm())) << k;
  }
}

TEST(KktStatus, ZeroWeightsAreSingularAndNaNIsNonFinite) {
  const Case c{"", ConstructedKind::kRich, {kC}, {0.006}, 20, false};
  WindowQp qp = QpFor(c);
  WindowQp zero = qp;
  zero.state_weight.setZero();
  zero.input_weight.setZero();
  zero.arrival_information.setZero();
  for (KktBackend backend : {KktBackend::kDense, KktBackend::kSparse, KktBackend::kRiccati}) {
    WindowStep step;
    step.Resize(c.horizon, 1);
    EXPECT_EQ(MakeKktSolver(backend, c.horizon, 1)->Solve(zero, &step), KktStatus::kSingular)
        << KktBackendName(backend);
    WindowQp bad = qp;
    bad.dynamics[3].defect(1) = std::numeric_limits<double>::quiet_NaN();
    const KktStatus status = MakeKktSolver(backend, c.horizon, 1)->Solve(bad, &step);
    EXPECT_NE(status, KktStatus::kOk) << KktBackendName(backend);
  }
}

TEST(KktBackendNames, RoundTripAndRejectUnknown) {
  for (KktBackend b : {KktBackend::kDense, KktBackend::kSparse, KktBackend::kRiccati}) {
    EXPECT_EQ(ParseKktBackend(KktBackendName(b)), b);
  }
  try {
    ParseKktBackend("cholesky");
    FAIL() << "no exception";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("dense, sparse, riccati"), std::string::npos);
  }
}

}  // namespace
}  // namespace longhaul
