// Issue 14: the fixed-size Riccati back end and the fixed-size linearization against retained
// references, and the whole RTI step allocating nothing.
//  - The Riccati recursion as it was before issue 14 (run-time sized blocks, the products with the
//    full Â and B̂, Eigen's LLT of Q_uu) is kept here as the reference: the new one, which takes
//    the products block by block, must give the same step.
//  - Linearize() (closed-form partials of the model) must give the Jacobians of the 7-derivative
//    Jet (the model's own Transition with every derivative slot).
//  - A 600 s RTI run with the Riccati back end must give the estimates of the same run with the
//    sparse back end (UMFPACK on the whole KKT matrix, untouched by issue 14).
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <vector>

#include "estimation/kkt.h"
#include "estimation/mhe_runner.h"
#include "estimation/sqp.h"
#include "tests/estimation/window_fixtures.h"
#include "tests/support/allocation_counter.h"

namespace longhaul {
namespace {

using testing::ConstructedLog;
using testing::kA;
using testing::kC;
using testing::kM;
using testing::kW;
using testing::MakeWindow;
using testing::TruckWithGuess;

constexpr double kEps = std::numeric_limits<double>::epsilon();

// The Riccati recursion of kkt_riccati.cc before issue 14, verbatim in its arithmetic.
class ReferenceRiccati {
 public:
  using GainMatrix = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxAugmented>;

  ReferenceRiccati(int horizon, int num_parameters)
      : horizon_(horizon),
        nx_(2 + num_parameters),
        feedback_(horizon, GainMatrix::Zero(2, 2 + num_parameters)),
        feedforward_(horizon, Eigen::Vector2d::Zero()) {}

  bool Solve(const WindowQp& qp, WindowStep* step) {
    const int np = nx_ - 2;
    AugmentedMatrix P = AugmentedMatrix::Zero(nx_, nx_);
    AugmentedVector p = AugmentedVector::Zero(nx_);
    P.topLeftCorner<2, 2>() = qp.state_weight.asDiagonal();
    p.head<2>() = qp.state_gradient[horizon_];
    AugmentedMatrix A_hat = AugmentedMatrix::Identity(nx_, nx_);
    GainMatrix B_hat_t = GainMatrix::Zero(2, nx_);
    for (int k = horizon_ - 1; k >= 0; --k) {
      const StageLinearization& stage = qp.dynamics[k];
      A_hat.topLeftCorner<2, 2>() = stage.A;
      A_hat.topRightCorner(2, np) = stage.E;
      B_hat_t.leftCols<2>() = stage.B.transpose();
      AugmentedVector r = p;
      r.noalias() += P.leftCols<2>() * stage.defect;
      const GainMatrix BtP = B_hat_t * P;
      Eigen::Matrix2d Quu = BtP * B_hat_t.transpose();
      Quu.diagonal() += qp.input_weight;
      const GainMatrix Qux = BtP * A_hat;
      AugmentedMatrix Qxx = A_hat.transpose() * P * A_hat;
      Qxx.diagonal().head<2>() += qp.state_weight;
      const Eigen::Vector2d qu = qp.input_gradient[k] + B_hat_t * r;
      AugmentedVector qx = A_hat.transpose() * r;
      qx.head<2>() += qp.state_gradient[k];
      const Eigen::LLT<Eigen::Matrix2d> llt(Quu);
      if (llt.info() != Eigen::Success) return false;
      feedback_[k] = -llt.solve(Qux);
      feedforward_[k] = -llt.solve(qu);
      P = Qxx + Qux.transpose() * feedback_[k];
      P = 0.5 * (P + P.transpose()).eval();
      p = qx + Qux.transpose() * feedforward_[k];
    }
    const AugmentedMatrix information = P + qp.arrival_information;
    const Eigen::LLT<AugmentedMatrix> llt(information);
    if (llt.info() != Eigen::Success) return false;
    AugmentedVector dxi = -llt.solve(p + qp.arrival_gradient);
    step->drho = dxi.tail(np);
    for (int k = 0; k < horizon_; ++k) {
      step->dx[k] = dxi.head<2>();
      const Eigen::Vector2d du = feedback_[k] * dxi + feedforward_[k];
      step->du[k] = du;
      const StageLinearization& stage = qp.dynamics[k];
      const Eigen::Vector2d next =
          stage.A * dxi.head<2>() + stage.E * dxi.tail(np) + stage.B * du + stage.defect;
      dxi.head<2>() = next;
    }
    step->dx[horizon_] = dxi.head<2>();
    return dxi.allFinite();
  }

 private:
  int horizon_;
  int nx_;
  std::vector<GainMatrix> feedback_;
  std::vector<Eigen::Vector2d> feedforward_;
};

struct Case {
  const char* name;
  ConstructedKind kind;
  std::vector<TruckParameter> estimated;
  std::vector<double> guess;
  int horizon;
  bool full_arrival;
};

MheWindow WindowFor(const Case& c) {
  const MeasurementLog log = ConstructedLog(c.kind, 80.0, 5);
  MheWindow window =
      MakeWindow(log, c.estimated, TruckWithGuess(c.estimated, c.guess), c.horizon, 11);
  if (c.full_arrival) {
    const int nx = 2 + static_cast<int>(c.estimated.size());
    AugmentedMatrix root = AugmentedMatrix::Random(nx, nx);
    ArrivalCost arrival = window.arrival();
    arrival.information = root * root.transpose() + AugmentedMatrix::Identity(nx, nx);
    arrival.mean.head<2>() = window.measured_state(0) + Eigen::Vector2d(2.0, -0.1);
    window.SetArrival(arrival);
  }
  return window;
}

// A point away from the measurements, so that every defect and gradient is non-zero.
MheVariables PerturbedGuess(const MheWindow& window) {
  MheVariables z = window.InitialGuess();
  for (std::size_t k = 0; k < z.x.size(); ++k) {
    z.x[k] += Eigen::Vector2d(0.2 * std::cos(0.3 * k), 0.04 * std::sin(0.7 * k));
  }
  for (std::size_t k = 0; k < z.u.size(); ++k) z.u[k](0) *= 1.0 + 0.01 * std::sin(0.5 * k);
  return z;
}

// max over entries of |a − b| / max(|b| over its block): per block, as the step's units differ.
double BlockDifference(const WindowStep& a, const WindowStep& b) {
  double worst = 0.0;
  for (int i = 0; i < 2; ++i) {
    double dx = 0, sx = 0, du = 0, su = 0;
    for (std::size_t k = 0; k < b.dx.size(); ++k) {
      dx = std::max(dx, std::abs(a.dx[k](i) - b.dx[k](i)));
      sx = std::max(sx, std::abs(b.dx[k](i)));
    }
    for (std::size_t k = 0; k < b.du.size(); ++k) {
      du = std::max(du, std::abs(a.du[k](i) - b.du[k](i)));
      su = std::max(su, std::abs(b.du[k](i)));
    }
    worst = std::max({worst, dx / sx, du / su});
  }
  for (int j = 0; j < b.drho.size(); ++j) {
    worst = std::max(worst, std::abs(a.drho(j) - b.drho(j)) / std::abs(b.drho(j)));
  }
  return worst;
}

class FixedSize : public ::testing::TestWithParam<Case> {};

// The two recursions are the same algebra in a different order of the products; each step has a
// relative error of a few eps times the condition of the stage blocks Q_uu and P_0 + Π (≤ 1e4
// for these windows: the weights span 1/σ² from 1e-4 to 1e4, Table 6.3), so 1e-9, the issue's
// bound between back ends, leaves a factor of 100 beyond that.
constexpr double kReferenceAgreement = 1e-9;

TEST_P(FixedSize, RiccatiStepIsTheReferenceStep) {
  const Case& c = GetParam();
  const MheWindow window = WindowFor(c);
  const int np = static_cast<int>(c.estimated.size());
  WindowQp qp = window.MakeQp();
  window.Linearize(PerturbedGuess(window), &qp);
  WindowStep fixed, reference;
  fixed.Resize(c.horizon, np);
  reference.Resize(c.horizon, np);
  ASSERT_EQ(MakeKktSolver(KktBackend::kRiccati, c.horizon, np)->Solve(qp, &fixed), KktStatus::kOk);
  ASSERT_TRUE(ReferenceRiccati(c.horizon, np).Solve(qp, &reference));
  EXPECT_LT(BlockDifference(fixed, reference), kReferenceAgreement);
}

// The back end takes the truck's Euler stages (A = [1 h; 0 a], B and E zero in the row of s) in a
// rank-one form (Sherman–Morrison on Q_uu) and any other stage, or an Euler stage whose
// 1 + P_vv βᵀH_u⁻¹β exceeds 2, by the general block recursion. Stages made general by a small
// entry where the Euler step has a zero, mixed with Euler stages, and input weights so small
// that every stage fails the bound, must give the reference step to the same 1e-9.
TEST_P(FixedSize, RiccatiStepIsTheReferenceStepOnGeneralStages) {
  const Case& c = GetParam();
  const MheWindow window = WindowFor(c);
  const int np = static_cast<int>(c.estimated.size());
  WindowQp qp = window.MakeQp();
  window.Linearize(PerturbedGuess(window), &qp);
  for (int k = 0; k < c.horizon; k += 3) {
    StageLinearization& stage = qp.dynamics[k];
    switch ((k / 3) % 4) {
      case 0:
        stage.A(1, 0) = 1e-3;
        break;
      case 1:
        stage.A(0, 0) = 1.0 - 1e-3;
        break;
      case 2:
        stage.B(0, 1) = 0.1 * stage.B(1, 1);
        break;
      default:
        stage.E(0, np - 1) = 0.1 * stage.E(1, np - 1);
        break;
    }
  }
  WindowQp tiny_inputs = window.MakeQp();
  window.Linearize(PerturbedGuess(window), &tiny_inputs);
  tiny_inputs.input_weight *= 1e-6;
  for (const WindowQp* q : {&qp, &tiny_inputs}) {
    WindowStep fixed, reference;
    fixed.Resize(c.horizon, np);
    reference.Resize(c.horizon, np);
    ASSERT_EQ(MakeKktSolver(KktBackend::kRiccati, c.horizon, np)->Solve(*q, &fixed),
              KktStatus::kOk);
    ASSERT_TRUE(ReferenceRiccati(c.horizon, np).Solve(*q, &reference));
    EXPECT_LT(BlockDifference(fixed, reference), kReferenceAgreement);
  }
}

// Linearize() (the model's closed-form partials since issue 14, before them a small Jet) gives the
// Jacobians of automatic differentiation of the model's own Transition with every derivative
// slot. Each entry is a product or quotient of at most ten rounded operations on either side,
// without cancellation (1 + Δt ∂v̇/∂v is formed alike by both), so they agree to 16 eps of the
// largest entry of each row of [A B E]; a wrong factor or sign is off by far more.
TEST_P(FixedSize, LinearizationIsTheFullJetLinearization) {
  const Case& c = GetParam();
  const MheWindow window = WindowFor(c);
  const int np = static_cast<int>(c.estimated.size());
  const MheVariables z = PerturbedGuess(window);
  WindowQp qp = window.MakeQp();
  window.Linearize(z, &qp);
  using Jet = ceres::Jet<double, 4 + kMaxEstimated>;
  Jet rho[kMaxEstimated];
  for (int j = 0; j < np; ++j) rho[j] = Jet(z.rho(j), 4 + j);
  for (int k = 0; k < c.horizon; ++k) {
    const models::TruckState<Jet> x(Jet(z.x[k](0), 0), Jet(z.x[k](1), 1));
    const models::TruckState<Jet> next =
        window.StageTransition<Jet>(k, x, Jet(z.u[k](0), 2), Jet(z.u[k](1), 3), rho);
    const StageLinearization& stage = qp.dynamics[k];
    for (int i = 0; i < 2; ++i) {
      Eigen::Matrix<double, 1, 4 + kMaxEstimated> row, reference;
      row << stage.A.row(i), stage.B.row(i), stage.E.row(i),
          Eigen::RowVectorXd::Zero(kMaxEstimated - np);
      reference = next(i).v.transpose();
      const double scale = reference.cwiseAbs().maxCoeff();
      EXPECT_LE((row - reference).cwiseAbs().maxCoeff(), 16 * kEps * scale) << k << " " << i;
      EXPECT_LE(std::abs(stage.defect(i) - (next(i).a - z.x[k + 1](i))),
                4 * kEps * std::abs(next(i).a))
          << k << " " << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Windows, FixedSize,
    ::testing::Values(
        Case{"rich_Croll", ConstructedKind::kRich, {kC}, {0.006}, 50, false},
        Case{"poor_W_full", ConstructedKind::kPoor, {kW}, {2.0}, 70, true},
        Case{"rich_CdAf_W_full", ConstructedKind::kRich, {kA, kW}, {4.0, 3.0}, 70, true},
        Case{"rich_Croll_W", ConstructedKind::kRich, {kC, kW}, {0.006, 3.0}, 40, false},
        Case{"rich_all_full", ConstructedKind::kRich, {kC, kA, kW}, {0.006, 4.0, 3.0}, 140, true},
        Case{"poor_all", ConstructedKind::kPoor, {kC, kA, kW}, {0.005, 4.5, 4.0}, 25, false},
        Case{"rich_all_long", ConstructedKind::kRich, {kC, kA, kW}, {0.005, 5.0, 4.5}, 560, false},
        // Issue 21: the mass, alone and with the others (the window carries m / kMassUnit).
        Case{"rich_m", ConstructedKind::kRich, {kM}, {33900.0}, 70, false},
        Case{"rich_m_Croll_CdAf_full",
             ConstructedKind::kRich,
             {kM, kC, kA},
             {33900.0, 0.006, 4.0},
             70,
             true},
        Case{"rich_four",
             ConstructedKind::kRich,
             {kM, kC, kA, kW},
             {33900.0, 0.006, 4.0, 3.0},
             70,
             false},
        Case{"rich_four_full",
             ConstructedKind::kRich,
             {kC, kA, kW, kM},
             {0.005, 5.0, 4.5, 40000.0},
             140,
             true},
        Case{"poor_four",
             ConstructedKind::kPoor,
             {kM, kC, kA, kW},
             {30000.0, 0.005, 4.5, 4.0},
             25,
             false}),
    [](const auto& info) { return std::string(info.param.name); });

// One whole RTI step (linearize, solve, update, the summary) allocates nothing once warm.
TEST(RtiStep, AllocatesNothing) {
  const Case c{"", ConstructedKind::kRich, {kC, kA, kW}, {0.006, 4.0, 3.0}, 70, true};
  const MheWindow window = WindowFor(c);
  SqpSolver solver(c.horizon, 3);
  MheVariables z = window.InitialGuess();
  ASSERT_TRUE(solver.Iterate(window, &z, 1).usable());  // warm-up
  const std::size_t before = testing::AllocationCount();
  const SolverSummary summary = solver.Iterate(window, &z, 1);
  const std::size_t after = testing::AllocationCount();
  EXPECT_TRUE(summary.usable());
  EXPECT_EQ(after - before, 0u) << "the RTI step allocated";
}

// A 600 s run (6000 windows of N = 70, the thesis's RTI with the updated arrival cost) gives the
// same estimates with the Riccati back end as with the sparse one. Per window both solve the
// same QP, each to a relative error of the step of order eps·κ (κ ≤ 1e4 here, see above), and
// the estimate ρ + Δρ carries that error scaled by |Δρ| / |ρ| ≤ 1; RTI contracts, so the
// differences do not add up over the run. 1e-10 relative is the bound.
TEST(RtiRun, RiccatiEstimatesAreTheSparseEstimatesOver600Seconds) {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 600.0, 21);
  MheOptions options;
  options.estimated = {kC, kA, kW};
  options.kkt = KktBackend::kRiccati;
  const MheResult riccati = RunMhe(log, models::TruckParams{}, options);
  options.kkt = KktBackend::kSparse;
  const MheResult sparse = RunMhe(log, models::TruckParams{}, options);
  ASSERT_EQ(riccati.samples.size(), sparse.samples.size());
  ASSERT_GT(riccati.samples.size(), 5000u);
  EXPECT_EQ(riccati.failed_steps, 0);
  EXPECT_EQ(sparse.failed_steps, 0);
  constexpr double kRunAgreement = 1e-10;
  double worst = 0.0;
  for (std::size_t i = 0; i < riccati.samples.size(); ++i) {
    const ParameterVector& a = riccati.samples[i].estimate;
    const ParameterVector& b = sparse.samples[i].estimate;
    for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(a(j) - b(j)) / std::abs(b(j)));
  }
  EXPECT_LT(worst, kRunAgreement);
  RecordProperty("worst_relative_difference", std::to_string(worst));
}

}  // namespace
}  // namespace longhaul
