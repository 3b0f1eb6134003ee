// Closed-loop driver identification (Section 4.2.2, Fig. 6.19): the stage-structured Riccati
// solver against a dense KKT solve and against the truck window's own Riccati back end, the
// driver window's derivatives against finite differences, exact recovery on noise-free data,
// and the Fig. 6.19 experiment: the augmented MHE converges, the thesis method does not.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "estimation/driver_mhe.h"
#include "estimation/kkt.h"
#include "formats/errors.h"
#include "problems/driver_data.h"
#include "tests/support/allocation_counter.h"
#include "window_fixtures.h"

namespace longhaul {
namespace {

const models::DriverParams kDriver;  // K_p = 7.5832e5, K_i = 2.6019e5, K_b = 1 s
const std::vector<DriverParameter> kGains = {DriverParameter::kKp, DriverParameter::kKi};

// The Fig. 6.19 data: closed loop #2 with the smooth saturation (the MHE's own model), 900 s,
// speed noise 0.05 m/s and power noise 2 kW; θ and v_ref are exact.
MeasurementLog Fig619Data(std::uint64_t seed = 1, double speed_noise = 0.05,
                          double power_noise = 2000.0) {
  DriverDataOptions options = Fig619DataOptions();
  options.speed_noise = speed_noise;
  options.power_noise = power_noise;
  options.seed = seed;
  return ConstructDriverData(models::TruckParams{}, kDriver, options);
}

// The weights of the data's own noise: θ and v_ref are exact in the constructed data.
DriverMheSigma DataSigma(double speed_noise = 0.05) {
  return DriverMheSigma::ForConstructedData(speed_noise);
}

DriverMheOptions Fig619Options(DriverMheMethod method) {
  DriverMheOptions options;
  options.method = method;
  options.estimated = kGains;
  options.initial = kDriver;
  options.initial.Kp *= 0.9;  // the thesis's start: 90 % of the true gains
  options.initial.Ki *= 0.9;
  options.sigma = DataSigma();
  return options;
}

double Relative(double estimate, double truth) { return estimate / truth - 1.0; }

// A random stage QP with dense, positive definite stage blocks and parameters in the state.
StageQp RandomQp(int horizon, int state_size, int input_size, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  auto random_matrix = [&](int rows, int cols) {
    Eigen::MatrixXd m(rows, cols);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) m(i, j) = normal(rng);
    }
    return m;
  };
  StageQp qp;
  qp.Resize(horizon, state_size, input_size);
  const int nw = state_size + input_size;
  for (int k = 0; k < horizon; ++k) {
    const Eigen::MatrixXd J = random_matrix(nw + 2, nw);
    qp.hessian[k] = J.transpose() * J;
    qp.gradient[k] = random_matrix(nw, 1);
    qp.A[k] = Eigen::MatrixXd::Identity(state_size, state_size) +
              0.1 * random_matrix(state_size, state_size);
    qp.B[k] = random_matrix(state_size, input_size);
    qp.c[k] = 0.1 * random_matrix(state_size, 1);
  }
  const Eigen::MatrixXd J = random_matrix(state_size, state_size);
  qp.terminal_hessian = J.transpose() * J;
  qp.terminal_gradient = random_matrix(state_size, 1);
  return qp;
}

// Riccati and the dense KKT solve agree to rounding: 1e-9 of the step's size, far above the
// ≈ 1e-13 that double precision leaves on these well-conditioned random problems and far below
// any real discrepancy (a wrong sign or a missing cross term changes the step at O(1)).
TEST(StageRiccati, MatchesTheDenseKktSolve) {
  std::mt19937_64 rng(7);
  for (int state_size : {2, 4, 6}) {
    for (int horizon : {1, 5, 30}) {
      const StageQp qp = RandomQp(horizon, state_size, 2, rng);
      StageStep riccati, dense;
      StageRiccatiSolver solver;
      ASSERT_EQ(solver.Solve(qp, &riccati), KktStatus::kOk);
      ASSERT_EQ(SolveStageQpDense(qp, &dense), KktStatus::kOk);
      double scale = 0.0, worst = 0.0;
      for (int k = 0; k <= horizon; ++k) {
        scale = std::max(scale, dense.dxi[k].lpNorm<Eigen::Infinity>());
        worst = std::max(worst, (riccati.dxi[k] - dense.dxi[k]).lpNorm<Eigen::Infinity>());
        if (k < horizon) {
          worst = std::max(worst, (riccati.du[k] - dense.du[k]).lpNorm<Eigen::Infinity>());
        }
      }
      EXPECT_LE(worst, 1e-9 * scale) << "state " << state_size << " horizon " << horizon;
    }
  }
}

// The fixed-size path (two inputs, 4 to 6 states, issue 14) is the run-time sized recursion with
// the same operations in the same order; only the order of the sums inside a block product may
// differ. Each product rounds to ≤ n_w eps of its terms' size, and the recursion carries such
// errors through N stages amplified at most by the condition κ of the information P_0, so the two
// steps agree to 16 n_w N eps κ of the step's size (κ computed from the QP).
TEST(StageRiccati, FixedSizePathIsTheRunTimeSizedPath) {
  std::mt19937_64 rng(11);
  for (int state_size : {4, 5, 6}) {
    for (int horizon : {1, 7, 50}) {
      const StageQp qp = RandomQp(horizon, state_size, 2, rng);
      StageStep fixed, dynamic;
      StageRiccatiSolver solver;
      ASSERT_EQ(solver.Solve(qp, &fixed), KktStatus::kOk);
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(
          Eigen::MatrixXd(solver.initial_information()));
      const double condition = eigen.eigenvalues().maxCoeff() / eigen.eigenvalues().minCoeff();
      ASSERT_EQ(StageRiccatiSolver().SolveDynamic(qp, &dynamic), KktStatus::kOk);
      double scale = 0.0, worst = 0.0;
      for (int k = 0; k <= horizon; ++k) {
        scale = std::max(scale, dynamic.dxi[k].lpNorm<Eigen::Infinity>());
        worst = std::max(worst, (fixed.dxi[k] - dynamic.dxi[k]).lpNorm<Eigen::Infinity>());
        if (k < horizon) {
          scale = std::max(scale, dynamic.du[k].lpNorm<Eigen::Infinity>());
          worst = std::max(worst, (fixed.du[k] - dynamic.du[k]).lpNorm<Eigen::Infinity>());
        }
      }
      const double eps = std::numeric_limits<double>::epsilon();
      EXPECT_LE(worst, 16.0 * (state_size + 2) * horizon * eps * condition * scale)
          << "state " << state_size << " horizon " << horizon << " condition " << condition;
    }
  }
}

// The truck window (3.17) written as a stage QP gives the step of its own Riccati back end:
// the generic solver is the same machinery, with dense blocks.
TEST(StageRiccati, ReproducesTheTruckWindowStep) {
  const std::vector<TruckParameter> estimated = {TruckParameter::kRollingResistance,
                                                 TruckParameter::kDragArea, TruckParameter::kWind};
  const MeasurementLog log = testing::ConstructedLog(ConstructedKind::kRich, 20.0, 3);
  const models::TruckParams guess = testing::TruckWithGuess(estimated, {0.006, 6.0, 1.0});
  const int N = 40;
  const MheWindow window = testing::MakeWindow(log, estimated, guess, N, 10);
  WindowQp truck_qp = window.MakeQp();
  window.Linearize(window.InitialGuess(), &truck_qp);
  WindowStep truck_step;
  truck_step.Resize(N, 3);
  ASSERT_EQ(MakeKktSolver(KktBackend::kRiccati, N, 3)->Solve(truck_qp, &truck_step),
            KktStatus::kOk);

  StageQp qp;
  qp.Resize(N, 5, 2);
  for (int k = 0; k < N; ++k) {
    qp.hessian[k].diagonal().head<2>() = truck_qp.state_weight;
    qp.hessian[k].diagonal().tail<2>() = truck_qp.input_weight;
    qp.gradient[k].head<2>() = truck_qp.state_gradient[k];
    qp.gradient[k].tail<2>() = truck_qp.input_gradient[k];
    const StageLinearization& stage = truck_qp.dynamics[k];
    qp.A[k].setIdentity();
    qp.A[k].topLeftCorner<2, 2>() = stage.A;
    qp.A[k].topRightCorner(2, 3) = stage.E;
    qp.B[k].topRows<2>() = stage.B;
    qp.c[k].head<2>() = stage.defect;
  }
  qp.hessian[0].topLeftCorner(5, 5) += truck_qp.arrival_information;
  qp.gradient[0].head(5) += truck_qp.arrival_gradient;
  qp.terminal_hessian.diagonal().head<2>() = truck_qp.state_weight;
  qp.terminal_gradient.head<2>() = truck_qp.state_gradient[N];
  StageStep step;
  StageRiccatiSolver solver;
  ASSERT_EQ(solver.Solve(qp, &step), KktStatus::kOk);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(step.dxi[0](2 + j), truck_step.drho(j), 1e-9 * std::abs(truck_step.drho(j)));
  }
  for (int k = 0; k <= N; ++k) {
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(step.dxi[k](i), truck_step.dx[k](i),
                  1e-9 * (1.0 + std::abs(truck_step.dx[k](i))));
    }
  }
}

// The RTI's hot path allocates nothing once sized: the driver window's linearization, the
// Riccati solve and a full RTI step.
TEST(StageRiccati, TheRtiStepAllocatesNothing) {
  const MeasurementLog log = Fig619Data();
  const DriverMheData data = DriverMheData::FromLog(log);
  DriverMheWindow window(models::TruckParams{}, kDriver, kGains, DriverMheMethod::kAugmented, 50,
                         data.dt, DataSigma());
  window.SetMeasurements(data, 1000);
  DriverMheVariables z =
      window.Rollout({data.s[1000], data.v[1000], 10.0}, ParameterVector::Ones(2));
  StageQp qp = window.MakeQp();
  StageStep step;
  StageRiccatiSolver riccati;
  DriverSqpSolver solver;
  window.Linearize(z, &qp);
  ASSERT_EQ(riccati.Solve(qp, &step), KktStatus::kOk);  // sizes everything
  solver.Iterate(window, &z, 1);
  const std::size_t before = testing::AllocationCount();
  window.Linearize(z, &qp);
  EXPECT_EQ(riccati.Solve(qp, &step), KktStatus::kOk);
  EXPECT_EQ(testing::AllocationCount(), before) << "linearize and solve allocated";
  const std::size_t before_step = testing::AllocationCount();
  solver.Iterate(window, &z, 1);
  EXPECT_EQ(testing::AllocationCount(), before_step) << "an RTI step allocated";
}

// A random stage QP with the driver window's structure: ξ = (x, ρ) with 3 dynamic states and
// n_ρ parameters of identity dynamics, A = [A_x E; 0 I], B = [B_x; 0], c = (c_x, 0).
StageQp RandomParameterQp(int horizon, int num_parameters, std::mt19937_64& rng) {
  StageQp qp = RandomQp(horizon, 3 + num_parameters, 2, rng);
  for (int k = 0; k < horizon; ++k) {
    qp.A[k].bottomRows(num_parameters).setZero();
    qp.A[k].bottomRightCorner(num_parameters, num_parameters).setIdentity();
    qp.B[k].bottomRows(num_parameters).setZero();
    qp.c[k].tail(num_parameters).setZero();
  }
  return qp;
}

// The largest difference of two steps, and the size of the first.
void StepDifference(const StageStep& a, const StageStep& reference, double* worst, double* scale) {
  *worst = 0.0;
  *scale = 0.0;
  for (std::size_t k = 0; k < reference.dxi.size(); ++k) {
    *scale = std::max(*scale, reference.dxi[k].lpNorm<Eigen::Infinity>());
    *worst = std::max(*worst, (a.dxi[k] - reference.dxi[k]).lpNorm<Eigen::Infinity>());
    if (k < reference.du.size()) {
      *scale = std::max(*scale, reference.du[k].lpNorm<Eigen::Infinity>());
      *worst = std::max(*worst, (a.du[k] - reference.du[k]).lpNorm<Eigen::Infinity>());
    }
  }
}

double Condition(const StageStateMatrix& information) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen((Eigen::MatrixXd(information)));
  return eigen.eigenvalues().maxCoeff() / eigen.eigenvalues().minCoeff();
}

// DriverRiccatiSolver (issue 14: the recursion by the blocks of [A E; 0 I], compiled for AVX2 +
// FMA where the machine has them) is the run-time sized recursion of StageRiccatiSolver with the
// products of the zero and identity blocks left out and the sums in another order: the bound of
// FixedSizePathIsTheRunTimeSizedPath, 16 n_w N eps κ(P_0) of the step's size, for the step and
// for P_0 (relative to its largest entry). For the version that Solve chooses on this machine
// (AVX2 + FMA where the CPU has them) and for the baseline version (GetParam), which the
// dispatcher never chooses here.
class DriverRiccatiVersions : public ::testing::TestWithParam<bool> {};

TEST_P(DriverRiccatiVersions, IsTheRunTimeSizedRecursion) {
  const bool baseline_version = GetParam();
  if (baseline_version) {
    EXPECT_STREQ(DriverRiccatiSolver(true).instruction_set(), "baseline");
  }
  std::mt19937_64 rng(13);
  const double eps = std::numeric_limits<double>::epsilon();
  for (int num_parameters : {1, 2, 3}) {
    for (int horizon : {1, 7, 50}) {
      const StageQp qp = RandomParameterQp(horizon, num_parameters, rng);
      StageStep fast, reference;
      DriverRiccatiSolver solver(baseline_version);
      StageRiccatiSolver reference_solver;
      ASSERT_EQ(solver.Solve(qp, &fast), KktStatus::kOk);
      ASSERT_EQ(reference_solver.SolveDynamic(qp, &reference), KktStatus::kOk);
      const double condition = Condition(reference_solver.initial_information());
      const double bound = 16.0 * (num_parameters + 5) * horizon * eps * condition;
      double worst, scale;
      StepDifference(fast, reference, &worst, &scale);
      EXPECT_LE(worst, bound * scale) << "n_rho " << num_parameters << " horizon " << horizon;
      const StageStateMatrix& P = reference_solver.initial_information();
      EXPECT_LE((solver.initial_information() - P).cwiseAbs().maxCoeff(),
                bound * P.cwiseAbs().maxCoeff())
          << "n_rho " << num_parameters << " horizon " << horizon;
    }
  }
  // Other shapes go to StageRiccatiSolver.
  const StageQp other = RandomQp(5, 2, 2, rng);
  StageStep fast, reference;
  DriverRiccatiSolver solver(baseline_version);
  ASSERT_EQ(solver.Solve(other, &fast), KktStatus::kOk);
  ASSERT_EQ(StageRiccatiSolver().Solve(other, &reference), KktStatus::kOk);
  double worst, scale;
  StepDifference(fast, reference, &worst, &scale);
  EXPECT_EQ(worst, 0.0);
}
// Both versions: a Q_uu that is not positive definite is kSingular, a NaN or an infinity in H, g
// or c kNonFinite, whichever stage holds it; and a second solve of the same sizes allocates
// nothing.
TEST_P(DriverRiccatiVersions, ReportsSingularAndNonFiniteAndAllocatesNothing) {
  std::mt19937_64 rng(14);
  for (int num_parameters : {1, 2, 3}) {
    const StageQp qp = RandomParameterQp(9, num_parameters, rng);
    const int nxi = 3 + num_parameters;
    StageStep step;
    DriverRiccatiSolver solver(GetParam());
    ASSERT_EQ(solver.Solve(qp, &step), KktStatus::kOk);
    const std::size_t before = testing::AllocationCount();
    EXPECT_EQ(solver.Solve(qp, &step), KktStatus::kOk);
    EXPECT_EQ(testing::AllocationCount(), before) << "n_rho " << num_parameters;
    for (int stage : {0, 4, 8}) {
      StageQp bad = qp;
      // Q_uu = H_uu + B_xᵀP_xxB_x indefinite: H_uu far below −|B_xᵀP_xxB_x|.
      bad.hessian[stage].bottomRightCorner(2, 2) = -1e8 * Eigen::Matrix2d::Identity();
      EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kSingular) << "stage " << stage;
      bad = qp;
      bad.hessian[stage](nxi, nxi) = std::nan("");
      EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kNonFinite) << "stage " << stage;
      bad = qp;
      bad.gradient[stage](nxi - 1) = std::nan("");
      EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kNonFinite) << "stage " << stage;
      bad = qp;
      bad.c[stage](2) = std::nan("");
      EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kNonFinite) << "stage " << stage;
    }
    // An infinity in stage 0's H_xx reaches P_0 and nothing else (an infinity in a later stage
    // may meet another of either sign: ∞ − ∞, or a Q_uu of −∞, kSingular).
    StageQp bad = qp;
    bad.hessian[0](0, 0) = std::numeric_limits<double>::infinity();
    EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kNonFinite);
  }
}
INSTANTIATE_TEST_SUITE_P(DriverRiccati, DriverRiccatiVersions, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "Baseline" : "Dispatched";
                         });

// On the driver window's own QP (the Fig. 6.19 data, all three gains, the thesis and the augmented
// method) the three back ends agree: DriverRiccatiSolver, StageRiccatiSolver's run-time sized
// recursion and the dense LU of the whole KKT matrix, to 16 n_w N eps κ(P_0) of the step; the
// driver window's P_0 is far worse conditioned than the random QPs' (κ is computed, not assumed).
TEST(DriverRiccati, AgreesWithTheOtherBackEndsOnTheDriverWindow) {
  const MeasurementLog log = Fig619Data();
  DriverMheData data = DriverMheData::FromLog(log);
  data.ExtendThesisIntegrator(data.rows(), kDriver);
  const double eps = std::numeric_limits<double>::epsilon();
  const std::vector<DriverParameter> all = {DriverParameter::kKp, DriverParameter::kKi,
                                            DriverParameter::kKb};
  for (DriverMheMethod method : {DriverMheMethod::kAugmented, DriverMheMethod::kThesis}) {
    const int horizon = 50;
    DriverMheWindow window(models::TruckParams{}, kDriver, all, method, horizon, data.dt,
                           DataSigma());
    window.SetMeasurements(data, 3000);
    DriverArrival arrival;
    arrival.mean = StageStateVector::Constant(6, 1.0);
    arrival.mean.head<3>() << data.s[3000], data.v[3000], 1.0;
    arrival.information = StageStateMatrix::Identity(6, 6);
    window.SetArrival(arrival);
    DriverMheVariables z =
        window.Rollout(arrival.mean.head<3>(), ParameterVector::Constant(3, 0.95));
    for (std::size_t k = 0; k < z.x.size(); ++k) z.x[k](1) += 0.01 * std::cos(0.3 * k);
    StageQp qp = window.MakeQp();
    window.Linearize(z, &qp);
    StageStep fast, reference, dense;
    DriverRiccatiSolver solver;
    StageRiccatiSolver reference_solver;
    ASSERT_EQ(solver.Solve(qp, &fast), KktStatus::kOk);
    ASSERT_EQ(reference_solver.SolveDynamic(qp, &reference), KktStatus::kOk);
    ASSERT_EQ(SolveStageQpDense(qp, &dense), KktStatus::kOk);
    const double condition = Condition(reference_solver.initial_information());
    const double bound = 16.0 * 8 * horizon * eps * condition;
    double worst, scale;
    StepDifference(fast, reference, &worst, &scale);
    EXPECT_LE(worst, bound * scale) << DriverMheMethodName(method) << " condition " << condition;
    StepDifference(fast, dense, &worst, &scale);
    EXPECT_LE(worst, bound * scale) << DriverMheMethodName(method) << " condition " << condition;
  }
}

TEST(StageRiccati, IndefiniteIsSingularAndNaNIsNonFinite) {
  std::mt19937_64 rng(1);
  StageQp qp = RandomQp(5, 4, 2, rng);
  StageStep step;
  StageRiccatiSolver solver;
  StageQp bad = qp;
  bad.hessian[2] = -bad.hessian[2];
  EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kSingular);
  bad = qp;
  bad.c[3](0) = std::nan("");
  EXPECT_EQ(solver.Solve(bad, &step), KktStatus::kNonFinite);
}

// The constructed driver #2 data obey (4.18) with the smooth saturation (4.17).
TEST(DriverData, SecondDriverObeysTheClosedLoop) {
  const MeasurementLog log = Fig619Data(1, 0.0, 0.0);
  const auto& v = log.Column("v_true");
  const auto& vref = log.Column("vref");
  const auto& I = log.Column("I_true");
  const auto& p = log.Column("p_true");
  std::size_t saturated = 0, braking = 0;
  for (std::size_t k = 0; k + 1 < p.size(); ++k) {
    const double error = vref[k] - v[k];
    const double power = kDriver.Kp * error + I[k];
    const double delivered = models::SmoothSaturation(power, kDriver.pmax, kDriver.smoothness);
    ASSERT_NEAR(p[k], delivered, 1e-6 * kDriver.pmax) << k;
    const double rate = kDriver.Ki * error + (delivered - power) / kDriver.Kb;
    ASSERT_NEAR(I[k + 1], I[k] + 0.1 * rate, 1e-6 * kDriver.pmax) << k;
    saturated += power > kDriver.pmax ? 1 : 0;
    braking += delivered < 0.0 ? 1 : 0;
  }
  EXPECT_GT(saturated, p.size() / 100) << "the driver saturates";
  EXPECT_GT(braking, p.size() / 20) << "and brakes";
}

// Linearize()'s fixed-size path (issue 14: a Jet of 5 + n_ρ derivatives rounded up to even, the
// truck and driver cast once per window) against LinearizeGeneric() (a Jet of 8, everything per
// stage). Jet arithmetic computes each derivative component from the same components with the
// same operations, so A, B, c and the residual Jacobian agree to a few roundings (4 eps of each
// row's largest entry, an allowance for a compiler's different contraction and for the fixed
// path's sin θ and cos θ, models::SlopeSinCos, within an ulp of the library's); H = JᵀJ and
// g = Jᵀr are sums of 5 products whose order may differ: 8 eps √(H_ii H_jj) and 8 eps √(H_ii rᵀr)
// bound their rounding.
TEST(DriverMheWindow, FixedSizeLinearizationIsTheGenericOne) {
  const MeasurementLog log = Fig619Data();
  DriverMheData data = DriverMheData::FromLog(log);
  data.ExtendThesisIntegrator(data.rows(), kDriver);
  const double eps = std::numeric_limits<double>::epsilon();
  const std::vector<std::vector<DriverParameter>> sets = {
      {DriverParameter::kKi},
      kGains,
      {DriverParameter::kKp, DriverParameter::kKi, DriverParameter::kKb}};
  for (DriverMheMethod method : {DriverMheMethod::kAugmented, DriverMheMethod::kThesis}) {
    for (const auto& estimated : sets) {
      const int np = static_cast<int>(estimated.size());
      const int nx = 3 + np;
      DriverMheWindow window(models::TruckParams{}, kDriver, estimated, method, 30, data.dt,
                             DataSigma());
      window.SetMeasurements(data, 2000);
      DriverArrival arrival;
      arrival.mean = StageStateVector::Constant(nx, 0.5);
      arrival.information = StageStateMatrix::Identity(nx, nx);
      window.SetArrival(arrival);
      ParameterVector rho = ParameterVector::Constant(np, 1.1);
      DriverMheVariables z = window.Rollout({data.s[2000] + 1.0, data.v[2000] - 0.2, 3.0}, rho);
      for (std::size_t k = 0; k < z.x.size(); ++k) z.x[k](1) += 0.02 * std::sin(0.4 * k);
      StageQp fixed = window.MakeQp(), generic = window.MakeQp();
      window.Linearize(z, &fixed);
      window.LinearizeGeneric(z, &generic);
      for (int k = 0; k < window.horizon(); ++k) {
        const std::string where = std::string(DriverMheMethodName(method)) + " n_rho " +
                                  std::to_string(np) + " stage " + std::to_string(k);
        for (int i = 0; i < nx; ++i) {
          const double scale =
              std::max({generic.A[k].row(i).cwiseAbs().maxCoeff(),
                        generic.B[k].row(i).cwiseAbs().maxCoeff(), std::abs(generic.c[k](i))});
          EXPECT_LE((fixed.A[k].row(i) - generic.A[k].row(i)).cwiseAbs().maxCoeff(),
                    4 * eps * scale)
              << where;
          EXPECT_LE((fixed.B[k].row(i) - generic.B[k].row(i)).cwiseAbs().maxCoeff(),
                    4 * eps * scale)
              << where;
          EXPECT_LE(std::abs(fixed.c[k](i) - generic.c[k](i)), 4 * eps * scale) << where;
        }
        const StageMatrix& H = generic.hessian[k];
        // ‖r_k‖ for g's bound; stage 0 carries Π as well (entries O(1): the "+ 1" terms).
        double r[DriverMheWindow::kStageResiduals];
        window.StageResiduals<double>(k, z.x[k], z.u[k](0), z.u[k](1), z.rho.data(), r);
        double residual_norm = 0.0;
        for (double value : r) residual_norm += value * value;
        residual_norm = std::sqrt(residual_norm);
        for (int i = 0; i < nx + 2; ++i) {
          for (int j = 0; j < nx + 2; ++j) {
            EXPECT_LE(std::abs(fixed.hessian[k](i, j) - H(i, j)),
                      8 * eps * (std::sqrt(H(i, i) * H(j, j)) + 1.0))
                << where;
          }
          EXPECT_LE(std::abs(fixed.gradient[k](i) - generic.gradient[k](i)),
                    8 * eps * (std::sqrt(H(i, i)) * (residual_norm + 1.0) + 1.0))
              << where;
        }
      }
      EXPECT_EQ(fixed.terminal_hessian, generic.terminal_hessian);
      EXPECT_EQ(fixed.terminal_gradient, generic.terminal_gradient);
    }
  }
}

// The window of the summary and memo tests: N = 40 from row 1500 of the Fig. 6.19 data, K_p and
// K_i estimated, an arrival off the data.
DriverMheWindow SummaryWindow(const DriverMheData& data, DriverMheMethod method) {
  DriverMheWindow window(models::TruckParams{}, kDriver, kGains, method, 40, data.dt, DataSigma());
  window.SetMeasurements(data, 1500);
  DriverArrival arrival;
  arrival.mean = StageStateVector::Constant(5, 0.9);
  arrival.information = StageStateMatrix::Identity(5, 5);
  window.SetArrival(arrival);
  return window;
}

// An iterate of that window off its dynamics: simulated with gains 5 % off, then the speeds
// perturbed by up to 0.03 m/s, so that every stage has a defect.
DriverMheVariables PerturbedIterate(const DriverMheWindow& window, const DriverMheData& data) {
  DriverMheVariables z =
      window.Rollout({data.s[1500], data.v[1500], 2.0}, ParameterVector::Constant(2, 1.05));
  for (std::size_t k = 0; k < z.x.size(); ++k) z.x[k](1) += 0.03 * std::sin(0.7 * k);
  return z;
}

// The RTI step's summary in one pass (ObjectiveAndMaxDefect) and the J(z) that Linearize returns
// are Objective and MaxDefect: the defects are the same operations (Transition's), so they agree
// to the rounding of a contraction, 4 eps of the largest state entry; each residual is multiplied
// by 1/σ instead of divided by σ (two roundings instead of one, 2 eps relative), so each square is
// within 4 eps and their positive sum within 8 eps of J.
TEST(DriverMheWindow, OnePassSummaryIsObjectiveAndMaxDefect) {
  const MeasurementLog log = Fig619Data();
  DriverMheData data = DriverMheData::FromLog(log);
  data.ExtendThesisIntegrator(data.rows(), kDriver);
  const double eps = std::numeric_limits<double>::epsilon();
  for (DriverMheMethod method : {DriverMheMethod::kAugmented, DriverMheMethod::kThesis}) {
    DriverMheWindow window = SummaryWindow(data, method);
    DriverMheVariables z = PerturbedIterate(window, data);
    double largest = 0.0;
    for (const Eigen::Vector3d& x : z.x) largest = std::max(largest, x.lpNorm<Eigen::Infinity>());
    double objective = 0.0, defect = 0.0;
    window.ObjectiveAndMaxDefect(z, &objective, &defect);
    const double reference = window.Objective(z);
    EXPECT_NEAR(objective, reference, 8 * eps * reference) << DriverMheMethodName(method);
    EXPECT_NEAR(defect, window.MaxDefect(z), 4 * eps * largest) << DriverMheMethodName(method);
    EXPECT_GT(defect, 1e-4) << "the perturbation leaves defects";
    StageQp qp = window.MakeQp();
    EXPECT_NEAR(window.Linearize(z, &qp), reference, 8 * eps * reference)
        << DriverMheMethodName(method);
  }
}

// Every entry of two stage QPs, bit for bit.
void ExpectSameQp(const StageQp& a, const StageQp& b, const std::string& where) {
  ASSERT_EQ(a.horizon, b.horizon);
  for (int k = 0; k < a.horizon; ++k) {
    EXPECT_EQ(a.hessian[k], b.hessian[k]) << where << " stage " << k;
    EXPECT_EQ(a.gradient[k], b.gradient[k]) << where << " stage " << k;
    EXPECT_EQ(a.A[k], b.A[k]) << where << " stage " << k;
    EXPECT_EQ(a.B[k], b.B[k]) << where << " stage " << k;
    EXPECT_EQ(a.c[k], b.c[k]) << where << " stage " << k;
  }
  EXPECT_EQ(a.terminal_hessian, b.terminal_hessian) << where;
  EXPECT_EQ(a.terminal_gradient, b.terminal_gradient) << where;
}

// The saturation memo (issue 14): Linearize with the saturations that ObjectiveAndMaxDefect kept
// gives the QP of Linearize without them, bit for bit, at the same iterate (the next RTI step and
// the covariance), at the iterate shifted by one sample (the runner's warm start, on the window
// one sample later) and at an unrelated iterate (no entry matches). A memo whose entries hold the
// stages' powers is read: poisoned values change the QP.
TEST(DriverMheWindow, SaturationMemoGivesTheSameQp) {
  const MeasurementLog log = Fig619Data();
  DriverMheData data = DriverMheData::FromLog(log);
  data.ExtendThesisIntegrator(data.rows(), kDriver);
  for (DriverMheMethod method : {DriverMheMethod::kAugmented, DriverMheMethod::kThesis}) {
    const std::string name = DriverMheMethodName(method);
    DriverMheWindow window = SummaryWindow(data, method);
    DriverMheVariables z = PerturbedIterate(window, data);
    DriverSaturationMemo memo;
    double objective = 0.0, defect = 0.0;
    window.ObjectiveAndMaxDefect(z, &objective, &defect, &memo);
    ASSERT_EQ(memo.power.size(), 40u);
    StageQp without = window.MakeQp(), with = window.MakeQp();
    EXPECT_EQ(window.Linearize(z, &with, &memo), window.Linearize(z, &without)) << name;
    ExpectSameQp(with, without, name + ", same iterate");

    DriverSaturationMemo poisoned = memo;
    for (auto& saturation : poisoned.saturation) saturation.value += 1e3;
    window.Linearize(z, &with, &poisoned);
    EXPECT_NE(with.c[0], without.c[0]) << name << ": the memo is read";

    DriverMheVariables shifted = z;
    for (int k = 0; k < 40; ++k) shifted.x[k] = z.x[k + 1];
    for (int k = 0; k + 1 < 40; ++k) shifted.u[k] = z.u[k + 1];
    window.SetMeasurements(data, 1501);
    shifted.u[39] = window.measured_input(39);
    shifted.x[40] = window.Transition<double>(shifted.x[39], shifted.u[39](0), shifted.u[39](1),
                                              shifted.rho.data());
    window.Linearize(shifted, &with, &memo);
    window.Linearize(shifted, &without);
    ExpectSameQp(with, without, name + ", shifted");

    DriverMheVariables other = z;
    for (auto& x : other.x) x(1) += 0.25;
    window.Linearize(other, &with, &memo);
    window.Linearize(other, &without);
    ExpectSameQp(with, without, name + ", unrelated");
  }
}

// The window's gradient and dynamics Jacobians against central differences: relative 1e-5. The
// objective is O(1e5) at this deliberately poor point, so the steps are 1e-4 of each variable's
// scale: rounding then costs ≈ 1e5·1e-16/1e-4 = 1e-7 and truncation O(h²) less still.
TEST(DriverMheWindow, LinearizationMatchesFiniteDifferences) {
  const MeasurementLog log = Fig619Data();
  DriverMheData data = DriverMheData::FromLog(log);
  for (DriverMheMethod method : {DriverMheMethod::kAugmented, DriverMheMethod::kThesis}) {
    const std::vector<DriverParameter> all = {DriverParameter::kKp, DriverParameter::kKi,
                                              DriverParameter::kKb};
    DriverMheWindow window(models::TruckParams{}, kDriver, all, method, 8, data.dt,
                           DriverMheSigma{});
    data.ExtendThesisIntegrator(data.rows(), kDriver);
    window.SetMeasurements(data, 2000);
    DriverArrival arrival;
    arrival.mean = StageStateVector::Constant(6, 0.5);
    arrival.information = StageStateMatrix::Identity(6, 6);
    window.SetArrival(arrival);
    const Eigen::Vector3d x0(data.s[2000] + 1.0, data.v[2000] - 0.2, 3.0);
    ParameterVector rho(3);
    rho << 0.9, 1.1, 1.3;
    DriverMheVariables z = window.Rollout(x0, rho);
    z.x[3](1) += 0.05;  // a defect, so c_k is exercised too
    StageQp qp = window.MakeQp();
    window.Linearize(z, &qp);
    // ∂(½J)/∂x_k(i) = g_k(i) + (Aᵀ terms vanish: J has no dynamics), checked on a few entries.
    auto half_cost = [&](const DriverMheVariables& trial) { return 0.5 * window.Objective(trial); };
    for (int k : {0, 3, 7}) {
      for (int i = 0; i < 3; ++i) {
        DriverMheVariables plus = z, minus = z;
        const double h = 1e-4 * (i == 0 ? 100.0 : 1.0);
        plus.x[k](i) += h;
        minus.x[k](i) -= h;
        const double numeric = (half_cost(plus) - half_cost(minus)) / (2 * h);
        EXPECT_NEAR(qp.gradient[k](i), numeric, 1e-5 * (1.0 + std::abs(numeric)))
            << DriverMheMethodName(method) << " k " << k << " state " << i;
      }
      for (int i = 0; i < 2; ++i) {
        DriverMheVariables plus = z, minus = z;
        const double h = i == 0 ? 1e-4 : 1e-6;
        plus.u[k](i) += h;
        minus.u[k](i) -= h;
        const double numeric = (half_cost(plus) - half_cost(minus)) / (2 * h);
        EXPECT_NEAR(qp.gradient[k](6 + i), numeric, 1e-5 * (1.0 + std::abs(numeric)));
      }
    }
    // The parameters: the sum of the stage gradients' ρ entries.
    for (int j = 0; j < 3; ++j) {
      double analytic = 0.0;
      for (int k = 0; k < 8; ++k) analytic += qp.gradient[k](3 + j);
      DriverMheVariables plus = z, minus = z;
      plus.rho(j) += 1e-4;
      minus.rho(j) -= 1e-4;
      const double numeric = (half_cost(plus) - half_cost(minus)) / 2e-4;
      EXPECT_NEAR(analytic, numeric, 1e-5 * (1.0 + std::abs(numeric))) << "parameter " << j;
    }
    // The dynamics: column j of A_k and B_k against differences of F.
    const int k = 4;
    for (int col = 0; col < 8; ++col) {
      DriverMheVariables plus = z, minus = z;
      const double h = 1e-6;
      auto bump = [&](DriverMheVariables& w, double delta) {
        if (col < 3)
          w.x[k](col) += delta;
        else if (col < 6)
          w.rho(col - 3) += delta;
        else
          w.u[k](col - 6) += delta;
      };
      bump(plus, h);
      bump(minus, -h);
      const Eigen::Vector3d fp =
          window.Transition<double>(plus.x[k], plus.u[k](0), plus.u[k](1), plus.rho.data());
      const Eigen::Vector3d fm =
          window.Transition<double>(minus.x[k], minus.u[k](0), minus.u[k](1), minus.rho.data());
      const Eigen::Vector3d numeric = (fp - fm) / (2 * h);
      for (int i = 0; i < 3; ++i) {
        const double analytic = col < 6 ? qp.A[k](i, col) : qp.B[k](i, col - 6);
        EXPECT_NEAR(analytic, numeric(i), 1e-5 * (1.0 + std::abs(numeric(i))))
            << "row " << i << " column " << col;
      }
    }
    // The defect.
    const Eigen::Vector3d f2 =
        window.Transition<double>(z.x[2], z.u[2](0), z.u[2](1), z.rho.data());
    EXPECT_NEAR(qp.c[2](1), f2(1) - z.x[3](1), 1e-12);
  }
}

// On noise-free data the true gains and states make every residual zero, so the window solved
// to convergence from 10 % off must return the truth (to the solver's tolerance; 1e-6 is the
// accuracy of the converged estimate on this 10 s window, dominated by the weak arrival pull).
TEST(DriverSqp, RecoversTheTruthOnNoiseFreeData) {
  const MeasurementLog log = Fig619Data(1, 0.0, 0.0);
  DriverMheData data = DriverMheData::FromLog(log);
  const int N = 100;
  DriverMheSigma sigma = DataSigma(0.01);
  models::DriverParams guess = kDriver;
  guess.Kp *= 0.9;
  guess.Ki *= 1.1;
  DriverMheWindow window(models::TruckParams{}, guess, kGains, DriverMheMethod::kAugmented, N,
                         data.dt, sigma);
  const std::size_t start = 1500;
  window.SetMeasurements(data, start);
  DriverArrival arrival;  // a weak prior, centred 10 % off
  arrival.mean = StageStateVector::Zero(5);
  arrival.mean << data.s[start], data.v[start], 0.0, 1.0, 1.0;
  arrival.information = StageStateMatrix::Zero(5, 5);
  arrival.information(3, 3) = arrival.information(4, 4) = 1e-6;
  window.SetArrival(arrival);
  const double integrator = log.Column("I_true")[start];
  DriverMheVariables z = window.Rollout(
      {data.s[start], data.v[start] + 0.1, 0.8 * integrator / DriverMheWindow::kPowerScale},
      ParameterVector::Ones(2));
  DriverSqpSolver solver;
  const SolverSummary summary = solver.Solve(window, &z);
  ASSERT_TRUE(summary.converged()) << summary.FullReport();
  const ParameterVector estimate = window.Physical(z.rho);
  EXPECT_NEAR(estimate(0), kDriver.Kp, 1e-6 * kDriver.Kp);
  EXPECT_NEAR(estimate(1), kDriver.Ki, 1e-6 * kDriver.Ki);
  EXPECT_NEAR(z.x[0](2) * DriverMheWindow::kPowerScale, integrator, 1.0);
  EXPECT_LE(summary.max_defect, 1e-9);
}

// The Fig. 6.19 experiment with the augmented MHE: from 90 % of the true K_p and K_i it converges
// to within 2 % of both (the bound) and stays there for the rest of the 900 s log; every
// window is solved. The settling time, 300 s, is the test's choice (the issue asks for
// convergence and stability over the log): seed 1 is within 2 % from t = 68 s and within 0.5 %
// from 161 s (issue 7's closing note), so 300 s is not at the edge of what the runs do. The
// final error within 3 reported σ: for an honest σ a normal error leaves that band with
// probability 0.27 % per gain and seed; seeds 1–3 fixed.
TEST(DriverMhe, AugmentedConvergesOnTheFig619Data) {
  for (std::uint64_t seed : {1, 2, 3}) {
    const MeasurementLog log = Fig619Data(seed);
    const DriverMheResult result =
        RunDriverMhe(log, models::TruckParams{}, Fig619Options(DriverMheMethod::kAugmented));
    ASSERT_EQ(result.samples.size(), log.rows() - 50);
    EXPECT_EQ(result.failed_steps, 0) << result.first_failure;
    EXPECT_EQ(result.failed_arrival, 0);
    EXPECT_TRUE(result.converged);
    double worst_after_settling = 0.0;
    for (const DriverMheSample& sample : result.samples) {
      if (sample.t < 300.0) continue;
      worst_after_settling =
          std::max({worst_after_settling, std::abs(Relative(sample.estimate(0), kDriver.Kp)),
                    std::abs(Relative(sample.estimate(1), kDriver.Ki))});
    }
    EXPECT_LE(worst_after_settling, 0.02) << "seed " << seed;
    // The reported σ is consistent with the error: within 3σ at the end.
    const DriverMheSample& last = result.samples.back();
    EXPECT_LE(std::abs(last.estimate(0) - kDriver.Kp), 3.0 * last.deviation(0)) << seed;
    EXPECT_LE(std::abs(last.estimate(1) - kDriver.Ki), 3.0 * last.deviation(1)) << seed;
    // The unmeasured integrator is tracked: within 3 kW (1.5 σ_p) of the truth at the end.
    EXPECT_NEAR(last.integrator, log.Column("I_true").back(), 3000.0) << seed;
  }
}

// K_b named too (the thesis's ρ of (4.20)): from 90 %, 90 % and 80 % the three settle within
// 2 % (the smooth saturation's leak (p_sat − p)/K_b acts on every sample, so K_b is observable
// away from the limits too). And from half the true gains the two-gain MHE still converges.
// The fast path of issue 14 (closed-form linearization, DriverRiccatiSolver with its AVX2 + FMA
// clone, J and the max defect in one pass) against the reference path (the Jet linearization, the
// run-time sized recursion: the path before issue 14) over the whole Fig. 6.19 run: 900 s, 8951
// windows of N = 50, K_p and K_i from 90 %, the updated arrival. Both paths compute the same
// steps up to rounding, which the window amplifies by the condition of its information P_0 and the
// arrival carries from window to window; the estimates must agree far inside their own
// uncertainty: to 1e-3 of the deviation σ each sample reports (its covariance), and the integrator
// to 1e-3 of the power noise σ_p that measures it. A wrong partial or a dropped block moves the
// estimates by O(σ) or more.
TEST(DriverMhe, FastPathIsTheReferencePathOverTheWholeRun) {
  const MeasurementLog log = Fig619Data();
  DriverMheOptions options = Fig619Options(DriverMheMethod::kAugmented);
  const DriverMheResult fast = RunDriverMhe(log, models::TruckParams{}, options);
  options.reference_path = true;
  const DriverMheResult reference = RunDriverMhe(log, models::TruckParams{}, options);
  ASSERT_EQ(fast.samples.size(), reference.samples.size());
  EXPECT_TRUE(fast.converged);
  EXPECT_TRUE(reference.converged);
  EXPECT_EQ(fast.failed_steps, reference.failed_steps);
  EXPECT_EQ(fast.skipped_windows, reference.skipped_windows);
  double worst_relative = 0.0, worst_in_sigma = 0.0;
  for (std::size_t i = 0; i < fast.samples.size(); ++i) {
    const DriverMheSample& a = fast.samples[i];
    const DriverMheSample& b = reference.samples[i];
    ASSERT_EQ(a.skipped, b.skipped) << i;
    if (b.skipped) continue;
    for (int j = 0; j < 2; ++j) {
      ASSERT_TRUE(std::isfinite(b.deviation(j))) << i;
      const double difference = std::abs(a.estimate(j) - b.estimate(j));
      EXPECT_LE(difference, 1e-3 * b.deviation(j)) << "sample " << i << " gain " << j;
      worst_relative = std::max(worst_relative, difference / std::abs(b.estimate(j)));
      worst_in_sigma = std::max(worst_in_sigma, difference / b.deviation(j));
    }
    EXPECT_LE(std::abs(a.integrator - b.integrator), 1e-3 * options.sigma.p) << "sample " << i;
  }
  std::printf(
      "fast vs reference path over %zu windows: worst relative difference of the gains "
      "%.2g, %.2g of their sigma\n",
      fast.samples.size(), worst_relative, worst_in_sigma);
}

TEST(DriverMhe, EstimatesKbAndConvergesFromHalfTheGains) {
  const MeasurementLog log = Fig619Data(1);
  DriverMheOptions options = Fig619Options(DriverMheMethod::kAugmented);
  options.estimated = {DriverParameter::kKp, DriverParameter::kKi, DriverParameter::kKb};
  options.initial.Kb = 0.8 * kDriver.Kb;
  DriverMheResult result = RunDriverMhe(log, models::TruckParams{}, options);
  ASSERT_EQ(result.failed_steps, 0) << result.first_failure;
  EXPECT_TRUE(result.converged);
  const ParameterVector& three = result.samples.back().estimate;
  EXPECT_NEAR(three(0), kDriver.Kp, 0.02 * kDriver.Kp);
  EXPECT_NEAR(three(1), kDriver.Ki, 0.02 * kDriver.Ki);
  EXPECT_NEAR(three(2), kDriver.Kb, 0.02 * kDriver.Kb);

  options = Fig619Options(DriverMheMethod::kAugmented);
  options.initial.Kp = 0.5 * kDriver.Kp;
  options.initial.Ki = 0.5 * kDriver.Ki;
  result = RunDriverMhe(log, models::TruckParams{}, options);
  ASSERT_EQ(result.failed_steps, 0) << result.first_failure;
  EXPECT_NEAR(result.samples.back().estimate(0), kDriver.Kp, 0.02 * kDriver.Kp);
  EXPECT_NEAR(result.samples.back().estimate(1), kDriver.Ki, 0.02 * kDriver.Ki);
}

// The same data with the Table 6.3 slope deviation (1.7e-3 rad) as the θ weight although θ is
// exact: the free θ_k absorb the speed noise, the estimated speed follows the noisy measurement,
// and the errors-in-variables bias of the open-loop fit returns in a small form, +1 to +1.3 %
// on K_p. It stays inside the 2 % bound; the test pins that the bias is positive and larger
// than with the data's own weights, so that the explanation in docs/results.md stays true.
TEST(DriverMhe, SlopeWeightBelowTheDataBiasesTheGains) {
  const MeasurementLog log = Fig619Data(1);
  DriverMheOptions loose = Fig619Options(DriverMheMethod::kAugmented);
  loose.sigma.theta = 1.7e-3;
  loose.sigma.vref = 0.01;
  const DriverMheResult biased = RunDriverMhe(log, models::TruckParams{}, loose);
  const DriverMheResult matched =
      RunDriverMhe(log, models::TruckParams{}, Fig619Options(DriverMheMethod::kAugmented));
  const double biased_kp = Relative(biased.samples.back().estimate(0), kDriver.Kp);
  const double matched_kp = Relative(matched.samples.back().estimate(0), kDriver.Kp);
  std::printf("final K_p error: Table 6.3 slope weight %+.2f %%, the data's weight %+.2f %%\n",
              100 * biased_kp, 100 * matched_kp);
  EXPECT_GT(biased_kp, 0.005);
  EXPECT_LT(biased_kp, 0.02);
  EXPECT_LT(std::abs(matched_kp), 0.5 * biased_kp);
}

// The thesis method (4.19)–(4.23) on the same data, as a documented reproduction: the integrator
// "measurement" built from the arrival gains feeds the gains' own error back, and the estimate
// runs away, as the thesis found (Fig. 6.19). The test records it: the estimates leave the ±50 %
// band and the run is not reported as converged.
TEST(DriverMhe, ThesisMethodIsUnstableOnTheSameData) {
  const MeasurementLog log = Fig619Data(1);
  const DriverMheResult result =
      RunDriverMhe(log, models::TruckParams{}, Fig619Options(DriverMheMethod::kThesis));
  ASSERT_FALSE(result.samples.empty());
  double worst = 0.0;
  for (const DriverMheSample& sample : result.samples) {
    worst = std::max({worst, std::abs(Relative(sample.estimate(0), kDriver.Kp)),
                      std::abs(Relative(sample.estimate(1), kDriver.Ki))});
  }
  std::printf("thesis method: largest relative error %.1f, final K_p/K_p,true %.2f\n", worst,
              result.samples.back().estimate(0) / kDriver.Kp);
  EXPECT_GT(worst, 0.5);
  EXPECT_FALSE(result.converged);
}

// Speed near zero is a reported status, not a crash: windows whose measured speed comes below the
// floor are skipped and counted, the estimate is kept, and the window after them starts afresh
// from its measurements with the information on the gains kept, so the estimate recovers.
TEST(DriverMhe, SkipsWindowsBelowTheSpeedFloorAndRecovers) {
  MeasurementLog log = Fig619Data(1);
  std::vector<double>& v = log.MutableColumn("v");
  for (std::size_t k = 4000; k < 4005; ++k) v[k] = 0.5;  // a sensor drop-out
  const DriverMheResult result =
      RunDriverMhe(log, models::TruckParams{}, Fig619Options(DriverMheMethod::kAugmented));
  // Every window holding one of the 5 rows: 5 + N of them.
  EXPECT_EQ(result.skipped_windows, 5 + 50);
  EXPECT_EQ(result.failed_steps, 0) << result.first_failure;
  EXPECT_FALSE(result.converged) << "a run with skipped windows is not reported as settled";
  const DriverMheSample& skipped = result.samples[4000 - 50];
  EXPECT_TRUE(skipped.skipped);
  EXPECT_TRUE(std::isfinite(skipped.estimate(0)));
  const DriverMheSample& last = result.samples.back();
  EXPECT_NEAR(last.estimate(0), kDriver.Kp, 0.02 * kDriver.Kp);
  EXPECT_NEAR(last.estimate(1), kDriver.Ki, 0.02 * kDriver.Ki);
}

TEST(DriverMhe, RejectsBadOptionsAndShortLogs) {
  const MeasurementLog log = Fig619Data(1);
  DriverMheOptions options = Fig619Options(DriverMheMethod::kAugmented);
  options.horizon = 0;
  EXPECT_THROW(RunDriverMhe(log, models::TruckParams{}, options), OptionError);
  options = Fig619Options(DriverMheMethod::kAugmented);
  options.sigma.p = -1.0;
  EXPECT_THROW(RunDriverMhe(log, models::TruckParams{}, options), OptionError);
  options = Fig619Options(DriverMheMethod::kAugmented);
  options.estimated = {DriverParameter::kKp, DriverParameter::kKp};
  EXPECT_THROW(RunDriverMhe(log, models::TruckParams{}, options), OptionError);
  options = Fig619Options(DriverMheMethod::kAugmented);
  options.horizon = static_cast<int>(log.rows());
  EXPECT_THROW(RunDriverMhe(log, models::TruckParams{}, options), InputError);
  EXPECT_THROW(ParseDriverMheMethod("closed"), OptionError);
  EXPECT_THROW(ParseDriverParameter("Kd"), OptionError);
}

}  // namespace
}  // namespace longhaul
