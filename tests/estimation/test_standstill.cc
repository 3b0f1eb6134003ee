// Standstill and sampling in every estimator (issue 21; docs/method.md, "Standstill and
// sampling"):
//  - the window's derived Jacobians of (2.4s) against central differences at every rolling
//    fraction (the one Jacobian checker, tests/support/jacobian_check.h);
//  - ModelSamples: the standstill rule, and a log of step means mapped onto the model so that
//    its transitions satisfy the Euler step of (2.4s) (a noise-free truth integrated finely);
//  - a standing sample gives no information: changing the measured torque and slope where the
//    truck stands leaves every window back end's estimate as it was;
//  - a log with stops and the same drive without them give the same estimates within their σ,
//    for the MHE, EKF, UKF, RLS and batch, while the log with stops read as rolling throughout
//    (the thesis's (2.4) at v = 0) is far off;
//  - a log of step means is estimated as well as an instantaneous one, and worse when its
//    sampling line is dropped.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "estimation/baseline_estimators.h"
#include "estimation/mhe_runner.h"
#include "estimation/window_solver.h"
#include "problems/model_sampling.h"
#include "tests/estimation/window_fixtures.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using testing::kA;
using testing::kC;
using testing::kW;

const std::vector<TruckParameter> kBoth = {kC, kA};

MeasurementLog Constructed(int stops, double dt, const LogSampling& sampling, std::uint64_t seed,
                           double duration = 1200.0, bool noise = true) {
  ConstructOptions options;
  options.duration = duration;
  options.dt = dt;
  options.seed = seed;
  options.stops = stops;
  options.sampling = sampling;
  options.add_noise = noise;
  return ConstructData(models::TruckParams{}, options);
}

// (2.4s)'s F_k as a function of (s, v, τ, θ, C_roll, CdAf, W), for the checker.
struct StageFunctor {
  const MheWindow* window;
  int k;
  template <typename T>
  Eigen::Matrix<T, 2, 1> operator()(const Eigen::Matrix<T, 7, 1>& w) const {
    const T rho[3] = {w(4), w(5), w(6)};
    return window->StageTransition<T>(k, models::TruckState<T>(w(0), w(1)), w(2), w(3), rho);
  }
};

TEST(Standstill, WindowJacobiansAreRollingFractionTimesTheModelsAtEveryFraction) {
  const MeasurementLog log = Constructed(0, 0.1, {}, 1, 60.0);
  MheWindow window(models::TruckParams{}, {kC, kA, kW}, 3, 0.1, NoiseDeviations{});
  std::vector<Eigen::Vector2d> states = {{0, 20}, {2, 20.5}, {4, 0.05}, {4, 0.0}};
  std::vector<Eigen::Vector2d> inputs = {{9000, 0.02}, {-20000, -0.01}, {0, 0.03}};
  window.SetMeasurements(states, inputs, {1.0, 0.5, 0.0});
  MheVariables z = window.InitialGuess();
  z.rho << 0.0048, 4.77, 5.0;
  WindowQp qp = window.MakeQp();
  window.Linearize(z, &qp);
  test_support::JacobianCheckOptions options;
  options.name = "StageTransition (2.4s)";
  options.row_names = {"s_next", "v_next"};
  options.col_names = {"s", "v", "tau", "theta", "C_roll", "CdAf", "W"};
  options.variable_scales = {1, 1, 1, 1, 1e-3, 1, 1};
  for (int k = 0; k < 3; ++k) {
    Eigen::Matrix<double, 7, 1> w;
    w << z.x[k], z.u[k], z.rho;
    Eigen::Matrix<double, 2, 7> derived;
    derived << qp.dynamics[k].A, qp.dynamics[k].B, qp.dynamics[k].E;
    const auto given = test_support::CheckJacobian(StageFunctor{&window, k}, w, derived, options);
    EXPECT_TRUE(given.ok) << "stage " << k << ": " << given.report;
    const auto autodiff = test_support::CheckJacobian(StageFunctor{&window, k}, w, options);
    EXPECT_TRUE(autodiff.ok) << "stage " << k << ": " << autodiff.report;
  }
  // The standing stage: F_k = (s + Δt v, v) exactly, nothing of ρ, τ or θ.
  EXPECT_EQ(qp.dynamics[2].E.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(qp.dynamics[2].B.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(qp.dynamics[2].defect(1), z.x[2](1) - z.x[3](1));
}

TEST(ModelSamples, TheStandstillRuleAndARollingFractionColumn) {
  MeasurementLog log;
  log.AddColumn("t", {0, 1, 2, 3, 4});
  log.AddColumn("s", {0, 5, 5, 5, 5.2});
  log.AddColumn("v", {10, 0, 0.05, 0, 0.4});
  log.AddColumn("tau", {1, 2, 3, 4, 5});
  log.AddColumn("theta", {0, 0, 0, 0, 0});
  const MeasurementLog samples = ModelSamples(log);
  // Steps 0→1 (from 10 m/s) and 3→4 (to 0.4 m/s) roll; 1→2 and 2→3 stand (≤ 0.1 m/s at both
  // ends); the last row belongs to no step.
  EXPECT_EQ(samples.Column(kRollingFractionColumn), (std::vector<double>{1, 0, 0, 1, 1}));
  EXPECT_EQ(samples.Column("tau"), log.Column("tau"));
  // Idempotent, and a given column wins over the rule.
  EXPECT_EQ(ModelSamples(samples).Column(kRollingFractionColumn),
            samples.Column(kRollingFractionColumn));
  MeasurementLog given = log;
  given.AddColumn(kRollingFractionColumn, {1, 1, 1, 1, 1});
  EXPECT_EQ(ModelSamples(given).Column(kRollingFractionColumn),
            given.Column(kRollingFractionColumn));
  given.MutableColumn(kRollingFractionColumn)[2] = 1.5;
  EXPECT_THROW(ModelSamples(given), InputError);
  EXPECT_THROW(ModelSamples(log, -1.0), OptionError);
}

// A noise-free log of step means (the truth integrated by 20 sub-steps per 1 s step, stops
// included) mapped by ModelSamples satisfies the model's Euler step of (2.4s) to the size of the
// mapping's approximations, where the raw means under the Euler step miss by
// Δt·|a_{k+1} − a_k|/2, up to 0.25 m/s at a launch:
//  - the speed, over rolling steps, to 2e-3 m/s per step: the drag's change within a step,
//    Δt²·|∂v̇/∂v|·|a|/2 ≈ 1.4e-4 m/s at 0.1 m/s² and the acceleration swings of the rich data,
//    with a margin of ten;
//  - the speed, over the half-rolling steps into and out of a stop, to 0.03 m/s: the last
//    braking step's torque is set at its start while the drag falls within it, so its mean
//    speed is off the constant-deceleration one by up to Δt·ΔF_a/(2M) ≈ 0.01 m/s;
//  - the position to 1e-6 m: s at the steps' starts makes Euler's ṡ = v exact (the mean speed's
//    definition), to the rounding of positions up to 1e5 m.
TEST(ModelSamples, StepMeansMappedOntoTheModelSatisfyItsStep) {
  const LogSampling vecto{SpeedSampling::kStepMean, PositionSampling::kStepEnd};
  const MeasurementLog log = Constructed(2, 1.0, vecto, 1, 600.0, false);
  const MeasurementLog samples = ModelSamples(log);
  EXPECT_EQ(samples.sampling(), LogSampling{});
  const auto& s = samples.Column("s");
  const auto& v = samples.Column("v");
  const auto& tau = samples.Column("tau");
  const auto& theta = samples.Column("theta");
  const auto& rolling = samples.Column(kRollingFractionColumn);
  const models::TruckParams truck;
  double worst_speed = 0.0, worst_transition = 0.0, worst_position = 0.0, worst_raw = 0.0;
  int standing = 0;
  for (std::size_t k = 0; k + 1 < samples.rows(); ++k) {
    const double a = models::TruckAcceleration(truck, v[k], tau[k], theta[k]);
    const double speed_error = std::abs(v[k + 1] - v[k] - rolling[k] * a);
    if (rolling[k] == 1.0) worst_speed = std::max(worst_speed, speed_error);
    if (rolling[k] == 0.5) worst_transition = std::max(worst_transition, speed_error);
    worst_position = std::max(worst_position, std::abs(s[k + 1] - s[k] - v[k]));
    const double raw = models::TruckAcceleration(truck, log.Column("v")[k], log.Column("tau")[k],
                                                 log.Column("theta")[k]);
    if (rolling[k] == 1.0) {
      worst_raw = std::max(worst_raw, std::abs(log.Column("v")[k + 1] - log.Column("v")[k] - raw));
    }
    standing += rolling[k] == 0.0;
  }
  EXPECT_LT(worst_speed, 2e-3);
  EXPECT_LT(worst_transition, 0.03);
  EXPECT_LT(worst_position, 1e-6);
  EXPECT_GT(worst_raw, 10.0 * worst_speed);
  EXPECT_GE(standing, 2 * 29);  // two stops of 30 s at 1 s steps
}

// A window over a stop: the measured torque and slope of the standing samples do not move the
// estimate of any back end (they carry no information), where the same window read as rolling
// throughout (rolling_fraction = 1, the thesis's (2.4) at v = 0) gives another estimate.
TEST(Standstill, StandingSamplesMoveNoBackendsEstimate) {
  const MeasurementLog log = ModelSamples(Constructed(1, 0.1, {}, 3, 400.0));
  const auto& rolling = log.Column(kRollingFractionColumn);
  std::size_t first = 0;
  while (rolling[first] != 0.0) ++first;
  const int horizon = 400;
  const std::size_t start = first - 150;
  auto changed = [&](const MeasurementLog& base) {
    MeasurementLog out = base;
    for (std::size_t k = start; k <= start + horizon; ++k) {
      if (rolling[k] == 0.0) {
        out.MutableColumn("tau")[k] += 3000.0;
        out.MutableColumn("theta")[k] += 0.02;
      }
    }
    return out;
  };
  MeasurementLog rolling_throughout = log;
  rolling_throughout.MutableColumn(kRollingFractionColumn).assign(log.rows(), 1.0);
  for (WindowSolverKind kind : kAllWindowSolvers) {
    auto solve = [&](const MeasurementLog& data) {
      const MheWindow window =
          testing::MakeWindow(data, kBoth, models::TruckParams{}, horizon, start);
      const auto solver = MakeWindowSolver(kind, horizon, 2, WindowSolverOptions{});
      MheVariables z = window.InitialGuess();
      const SolverSummary summary = solver->Solve(window, &z);
      EXPECT_TRUE(summary.usable()) << WindowSolverName(kind) << ": " << summary.BriefReport();
      return ParameterVector(z.rho);
    };
    const ParameterVector base = solve(log);
    const ParameterVector moved = solve(changed(log));
    // The back ends converge to a scaled step of 1e-10 (C_roll 1e-3, CdAf 1 m²); the solutions
    // of two problems that differ only in decoupled variables agree to that.
    EXPECT_NEAR(moved(0), base(0), 1e-9) << WindowSolverName(kind);
    EXPECT_NEAR(moved(1), base(1), 1e-6) << WindowSolverName(kind);
    const ParameterVector thesis = solve(rolling_throughout);
    EXPECT_GT(std::abs(thesis(0) - base(0)), 0.2 * base(0))
        << WindowSolverName(kind) << ": " << thesis(0) << " vs " << base(0);
  }
}

struct Estimate {
  ParameterVector value, deviation;
};

Estimate EstimateOn(EstimatorMethod method, const MeasurementLog& log) {
  EstimatorConfig config;
  config.method = method;
  config.SetCommon(kBoth, ParameterVector(), ParameterVector(), NoiseDeviations{});
  config.mhe.horizon = 70;
  const MheResult result = RunEstimator(config, log, models::TruckParams{});
  return {result.samples.back().estimate, result.samples.back().deviation};
}

const EstimatorMethod kMethods[] = {EstimatorMethod::kMhe, EstimatorMethod::kEkf,
                                    EstimatorMethod::kUkf, EstimatorMethod::kRls,
                                    EstimatorMethod::kBatch};

// The same seed drives the same noise sequence, and the drive before the first stop is the
// same in both logs; the stops replace 2 × (30 s + ~85 s) of rich data, so the two estimates
// share most of their information and differ by less than the σ of either (tolerance: 3 times
// the larger reported σ, a generous bound for correlated estimates). With the stops read as
// rolling (the thesis's (2.4) at v = 0, τ = 0 on slopes up to 0.028 rad) C_roll moves by many σ.
TEST(Standstill, ALogWithStopsGivesTheEstimatesOfTheSameDriveWithout) {
  const MeasurementLog without = Constructed(0, 0.1, {}, 5);
  const MeasurementLog with = Constructed(2, 0.1, {}, 5);
  MeasurementLog thesis = with;
  thesis.AddColumn(kRollingFractionColumn, std::vector<double>(with.rows(), 1.0));
  for (EstimatorMethod method : kMethods) {
    const Estimate a = EstimateOn(method, without);
    const Estimate b = EstimateOn(method, with);
    for (int j = 0; j < 2; ++j) {
      const double sigma = std::max(a.deviation(j), b.deviation(j));
      EXPECT_LT(std::abs(a.value(j) - b.value(j)), 3.0 * sigma)
          << EstimatorMethodName(method) << " parameter " << j << ": " << a.value(j) << " vs "
          << b.value(j) << ", σ " << sigma;
      EXPECT_LT(std::abs(b.value(j) - ParameterField(models::TruckParams{}, kBoth[j])),
                3.0 * b.deviation(j))
          << EstimatorMethodName(method) << " parameter " << j;
    }
    // RLS's σ on this log is a third of C_roll (each row a boxcar of speed differences): too
    // wide to show the bias at 5σ, so the control is the other four's.
    if (method == EstimatorMethod::kRls) continue;
    const Estimate c = EstimateOn(method, thesis);
    EXPECT_GT(std::abs(c.value(0) - b.value(0)), 5.0 * b.deviation(0))
        << EstimatorMethodName(method) << ": the thesis's (2.4) at the stops gives " << c.value(0);
  }
}

// 1 s steps, as VECTO's traces, noise-free: the log of step means (with its sampling line) is
// estimated as well as the instantaneous log of the same truck, both within half the σ that
// Table 6.3's noise gives (the reported one): what is left is the model's own error (for the step
// means the Euler step's Δt²·∂v̇/∂v·a/2 of the drag's change within a step, which the
// instantaneous log, Euler-generated, lacks), small against the noise. With its line dropped
// (the means read as instants) the batch estimate is off by more than 2σ.
TEST(Sampling, ALogOfStepMeansIsEstimatedAsWellAsAnInstantaneousOne) {
  const LogSampling vecto{SpeedSampling::kStepMean, PositionSampling::kStepEnd};
  const MeasurementLog instant = Constructed(2, 1.0, {}, 7, 3600.0, false);
  const MeasurementLog means = Constructed(2, 1.0, vecto, 7, 3600.0, false);
  MeasurementLog unlabelled = means;
  unlabelled.set_sampling(LogSampling{});
  const models::TruckParams truth;
  for (EstimatorMethod method : kMethods) {
    const Estimate a = EstimateOn(method, instant);
    const Estimate b = EstimateOn(method, means);
    for (int j = 0; j < 2; ++j) {
      const double true_value = ParameterField(truth, kBoth[j]);
      EXPECT_LT(std::abs(b.value(j) - true_value), 0.5 * b.deviation(j))
          << EstimatorMethodName(method) << " (step means) parameter " << j << ": " << b.value(j);
      EXPECT_LT(std::abs(a.value(j) - true_value), 0.5 * a.deviation(j))
          << EstimatorMethodName(method) << " (instants) parameter " << j << ": " << a.value(j);
    }
  }
  const Estimate wrong = EstimateOn(EstimatorMethod::kBatch, unlabelled);
  const Estimate right = EstimateOn(EstimatorMethod::kBatch, means);
  EXPECT_GT(std::abs(wrong.value(0) - truth.C_roll), 2.0 * right.deviation(0)) << wrong.value(0);
}

}  // namespace
}  // namespace longhaul
