// The moving-horizon estimator over whole constructed logs (Section 6.1): separate estimation
// converges to the truth with honest standard deviations, the updated arrival cost beats the
// thesis form, joint estimates fit as well as the truth, every back end gives the same
// trajectory, and the sliding window with the updated arrival equals the batch solution.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <limits>

#include "estimation/mhe_runner.h"
#include "tests/estimation/window_fixtures.h"

namespace longhaul {
namespace {

using testing::ConstructedLog;
using testing::TrueValue;

using testing::kA;
using testing::kC;
using testing::kW;

// A start well away from the truth: 150 % of C_roll and CdAf, half the wind.
double InitialGuess(TruckParameter p) { return p == kW ? 0.5 * TrueValue(p) : 1.5 * TrueValue(p); }

struct EstimateRun {
  MheResult result;
  double final_error;       // estimate − truth at the last sample
  double final_deviation;   // reported σ at the last sample
  double mean_error_last_third;  // mean of (estimate − truth) over the last third
  double rms_error_last_third;
};

EstimateRun Estimate(const MeasurementLog& log, TruckParameter parameter, ArrivalMode arrival) {
  MheOptions options;
  options.estimated = {parameter};
  options.arrival = arrival;
  options.initial = ParameterVector::Constant(1, InitialGuess(parameter));
  EstimateRun run;
  run.result = RunMhe(log, models::TruckParams{}, options);
  const auto& samples = run.result.samples;
  const double truth = TrueValue(parameter);
  run.final_error = samples.back().estimate(0) - truth;
  run.final_deviation = samples.back().deviation(0);
  double sum = 0.0, sum_squares = 0.0;
  const std::size_t from = 2 * samples.size() / 3;
  for (std::size_t i = from; i < samples.size(); ++i) {
    sum += samples[i].estimate(0) - truth;
    sum_squares += std::pow(samples[i].estimate(0) - truth, 2);
  }
  run.mean_error_last_third = sum / static_cast<double>(samples.size() - from);
  run.rms_error_last_third = std::sqrt(sum_squares / static_cast<double>(samples.size() - from));
  return run;
}

struct Separate {
  ConstructedKind kind;
  TruckParameter parameter;
};

class SeparateEstimation : public ::testing::TestWithParam<Separate> {};

// The bounds: updated arrival — final estimate within 3 reported σ of the truth, mean
// error over the last third below 5 % (W: 0.5 m/s); thesis form (q_A = 0.5, one RTI step per
// sample) — mean over the last third within 15 % (W: 15 % of its 5 m/s). The 3σ check is
// statistical: for an honest σ a normal error leaves that band with probability 0.27 % per case
// (six cases, seed 2024 fixed, so a pass is reproducible).
TEST_P(SeparateEstimation, ConvergesToTheTruth) {
  const auto [kind, parameter] = GetParam();
  const MeasurementLog log = ConstructedLog(kind, 600.0, 2024);
  const double truth = TrueValue(parameter);
  const EstimateRun updated = Estimate(log, parameter, ArrivalMode::kUpdated);
  const EstimateRun fixed = Estimate(log, parameter, ArrivalMode::kFixed);
  EXPECT_EQ(updated.result.failed_steps, 0) << updated.result.first_failure;
  EXPECT_EQ(fixed.result.failed_steps, 0) << fixed.result.first_failure;
  EXPECT_LE(std::abs(updated.final_error), 3.0 * updated.final_deviation)
      << "final error " << updated.final_error << ", reported σ " << updated.final_deviation;
  const double bound5 = parameter == kW ? 0.5 : 0.05 * truth;
  EXPECT_LT(std::abs(updated.mean_error_last_third), bound5);
  EXPECT_LT(std::abs(fixed.mean_error_last_third), 0.15 * truth);
  std::printf("%s %s: updated final error %.3g (σ %.3g), mean last third %.3g, rms %.3g | "
              "fixed final error %.3g, mean last third %.3g, rms %.3g\n",
              kind == ConstructedKind::kRich ? "rich" : "poor", ParameterName(parameter),
              updated.final_error, updated.final_deviation, updated.mean_error_last_third,
              updated.rms_error_last_third, fixed.final_error, fixed.mean_error_last_third,
              fixed.rms_error_last_third);
  // The updated arrival cost keeps the information that leaves the window: its estimates over
  // the last third scatter far less than the thesis form's.
  EXPECT_LT(updated.rms_error_last_third, fixed.rms_error_last_third);
}

INSTANTIATE_TEST_SUITE_P(
    RichAndPoor, SeparateEstimation,
    ::testing::Values(Separate{ConstructedKind::kRich, kC}, Separate{ConstructedKind::kRich, kA},
                      Separate{ConstructedKind::kRich, kW}, Separate{ConstructedKind::kPoor, kC},
                      Separate{ConstructedKind::kPoor, kA}, Separate{ConstructedKind::kPoor, kW}),
    [](const auto& info) {
      return std::string(info.param.kind == ConstructedKind::kRich ? "rich_" : "poor_") +
             ParameterName(info.param.parameter);
    });

// The smallest objective of one long window with ρ held at `rho` (by a huge arrival weight,
// whose own contribution is subtracted): how well the model with these parameters fits.
double FitCost(const MeasurementLog& log, const std::vector<TruckParameter>& estimated,
               const ParameterVector& rho, std::size_t start, int horizon) {
  MheWindow window(models::TruckParams{}, estimated, horizon, log.dt(), NoiseDeviations{});
  window.SetMeasurements(log, start);
  ParameterVector weights(rho.size());
  for (int j = 0; j < rho.size(); ++j) weights(j) = 1e16 / std::pow(std::abs(rho(j)) + 1e-3, 2);
  const ArrivalCost arrival = ArrivalCost::OnParameters(rho, weights);
  window.SetArrival(arrival);
  SqpSolver solver(horizon, static_cast<int>(rho.size()));
  MheVariables z = window.InitialGuess();
  const SolverSummary summary = solver.Solve(window, &z);
  EXPECT_TRUE(summary.converged()) << summary.FullReport();
  AugmentedVector xi(2 + rho.size());
  xi << z.x[0], z.rho;
  const AugmentedVector d = xi - arrival.mean;
  return summary.final_cost - d.dot(arrival.information * d);
}

class JointEstimation : public ::testing::TestWithParam<std::vector<TruckParameter>> {};

// Joint estimates need not be the true values (the multiple solutions of Section 7.2), but the
// model with them fits the data as well as the true parameters do: the best fit over the last
// 100 s is within the 5 % of the fit with the truth.
TEST_P(JointEstimation, FitsAsWellAsTheTruth) {
  const std::vector<TruckParameter>& estimated = GetParam();
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 600.0, 77);
  MheOptions options;
  options.estimated = estimated;
  options.initial.resize(static_cast<int>(estimated.size()));
  ParameterVector truth(static_cast<int>(estimated.size()));
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    options.initial(static_cast<int>(j)) = InitialGuess(estimated[j]);
    truth(static_cast<int>(j)) = TrueValue(estimated[j]);
  }
  const MheResult result = RunMhe(log, models::TruckParams{}, options);
  EXPECT_EQ(result.failed_steps, 0) << result.first_failure;
  const ParameterVector estimate = result.samples.back().estimate;
  const int horizon = 1000;
  const std::size_t start = log.rows() - 1 - horizon;
  const double with_estimate = FitCost(log, estimated, estimate, start, horizon);
  const double with_truth = FitCost(log, estimated, truth, start, horizon);
  EXPECT_NEAR(with_estimate / with_truth, 1.0, 0.05);
  // The test can fail: the initial guess fits far worse than the truth.
  EXPECT_GT(FitCost(log, estimated, options.initial, start, horizon) / with_truth, 1.05);
  std::string names;
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    names += std::string(ParameterName(estimated[j])) + "=" +
             std::to_string(estimate(static_cast<int>(j))) + " ";
  }
  std::printf("joint %s: fit cost %.6g with the estimate, %.6g with the truth (ratio %.4f)\n",
              names.c_str(), with_estimate, with_truth, with_estimate / with_truth);
}

INSTANTIATE_TEST_SUITE_P(PairsAndAll, JointEstimation,
                         ::testing::Values(std::vector<TruckParameter>{kC, kA},
                                           std::vector<TruckParameter>{kC, kW},
                                           std::vector<TruckParameter>{kA, kW},
                                           std::vector<TruckParameter>{kC, kA, kW}),
                         [](const auto& info) {
                           std::string name;
                           for (TruckParameter p : info.param) name += ParameterName(p);
                           return name;
                         });

// Every KKT back end gives the same estimate trajectory: the steps agree to 1e-9 and the runs
// repeat them, so the estimates agree to 1e-8 relative over the whole log.
TEST(MheRunner, EveryBackendGivesTheSameTrajectory) {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 20.0, 5);
  MheOptions options;
  options.estimated = {kA, kW};
  options.horizon = 50;
  std::vector<MheResult> results;
  for (KktBackend backend : {KktBackend::kDense, KktBackend::kSparse, KktBackend::kRiccati}) {
    options.kkt = backend;
    results.push_back(RunMhe(log, models::TruckParams{}, options));
  }
  for (std::size_t i = 0; i < results[0].samples.size(); ++i) {
    for (int j = 0; j < 2; ++j) {
      const double reference = results[0].samples[i].estimate(j);
      for (int b = 1; b < 3; ++b) {
        ASSERT_NEAR(results[b].samples[i].estimate(j), reference, 1e-8 * std::abs(reference))
            << "sample " << i << " back end " << b;
        ASSERT_NEAR(results[b].samples[i].deviation(j), results[0].samples[i].deviation(j),
                    1e-6 * results[0].samples[i].deviation(j));
      }
    }
  }
}

// Oracle: with the updated arrival cost and each window solved to convergence, the moving-horizon
// estimate at the end of the log equals the batch estimate over the whole log (one window spanning
// every sample) up to the error of linearizing the arrival update, which on this nearly linear
// problem is a small fraction of the estimate's own σ: 0.05 σ.
TEST(MheRunner, UpdatedArrivalMatchesTheBatchSolution) {
  for (TruckParameter parameter : {kC, kA, kW}) {
    const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 60.0, 99);
    MheOptions options;
    options.estimated = {parameter};
    options.horizon = 40;
    options.converge = true;
    const MheResult moving = RunMhe(log, models::TruckParams{}, options);
    const int batch_horizon = static_cast<int>(log.rows()) - 1;
    MheWindow batch(models::TruckParams{}, {parameter}, batch_horizon, log.dt(), NoiseDeviations{});
    batch.SetMeasurements(log, 0);
    batch.SetArrival(ArrivalCost::OnParameters(ResolvedInitial(options, models::TruckParams{}),
                                               ResolvedArrivalWeights(options)));
    SqpSolver solver(batch_horizon, 1);
    MheVariables z = batch.InitialGuess();
    ASSERT_TRUE(solver.Solve(batch, &z).converged());
    ParameterMatrix covariance;
    ASSERT_EQ(solver.Covariance(batch, z, &covariance), KktStatus::kOk);
    const double sigma = std::sqrt(covariance(0, 0));
    EXPECT_NEAR(moving.samples.back().estimate(0), z.rho(0), 0.05 * sigma)
        << ParameterName(parameter);
    // ... and reports the batch's uncertainty.
    EXPECT_NEAR(moving.samples.back().deviation(0), sigma, 0.05 * sigma);
    std::printf("batch oracle %s: moving %.6g, batch %.6g, σ %.3g, moving σ %.3g\n",
                ParameterName(parameter), moving.samples.back().estimate(0), z.rho(0), sigma,
                moving.samples.back().deviation(0));
  }
}

// A sample whose torque overflows the objective (finite in the file, 1e300 Nm) makes the windows
// that hold it fail: each is a reported status, the last good estimate is kept, and the run
// recovers once the sample has left the window.
TEST(MheRunner, NumericalTroubleIsAStatusAndTheLastGoodEstimateIsKept) {
  MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 30.0, 8);
  log.MutableColumn("tau")[150] = 1e300;
  MheOptions options;
  options.estimated = {kC};
  options.horizon = 50;
  const MheResult result = RunMhe(log, models::TruckParams{}, options);
  EXPECT_GT(result.failed_steps, 0);
  EXPECT_FALSE(result.first_failure.empty());
  std::size_t failed = 0, last_failed = 0;
  for (std::size_t i = 0; i < result.samples.size(); ++i) {
    const MheSample& s = result.samples[i];
    ASSERT_TRUE(std::isfinite(s.estimate(0))) << "sample " << i;
    if (!(s.status == SolverStatus::kConverged || s.status == SolverStatus::kMaxIterations)) {
      ++failed;
      last_failed = i;
      ASSERT_GT(i, 0u);
      EXPECT_EQ(s.estimate(0), result.samples[i - 1].estimate(0)) << "estimate kept at " << i;
    }
  }
  EXPECT_EQ(static_cast<int>(failed), result.failed_steps);
  // Windows end at samples 50..; sample 150 is in the windows ending at 150..200, so every
  // window after that succeeds again.
  EXPECT_LE(last_failed + options.horizon, 200u);
  EXPECT_NEAR(result.samples.back().estimate(0), TrueValue(kC), 0.2 * TrueValue(kC));
}

// For a positive definite Π the parameters' marginal information is the inverse of the
// parameter block of Π⁻¹ (the marginal of a Gaussian); 1e-10 relative: a 5×5 inversion.
TEST(Arrival, ParameterMarginalIsTheGaussianMarginal) {
  AugmentedMatrix root = AugmentedMatrix::Random(5, 5);
  ArrivalCost arrival;
  arrival.information = root * root.transpose() + AugmentedMatrix::Identity(5, 5);
  arrival.mean = AugmentedVector::Random(5);
  ParameterVector rho(3);
  rho << 0.005, 4.0, 3.0;
  const ArrivalCost marginal = ParameterMarginal(arrival, rho);
  const AugmentedMatrix covariance = arrival.information.inverse();
  const ParameterMatrix expected = covariance.bottomRightCorner(3, 3).inverse();
  EXPECT_LT((marginal.information.bottomRightCorner(3, 3) - expected).cwiseAbs().maxCoeff(),
            1e-10 * expected.cwiseAbs().maxCoeff());
  EXPECT_EQ(marginal.information.topRows(2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(marginal.mean.tail(3), rho);
}

// The random walk on the arrival (estimation/arrival.h) in information form equals its
// covariance form (Π⁻¹ + G Q Gᵀ)⁻¹ where Π is invertible; 1e-10 relative: 5×5 inversions of a
// matrix with eigenvalues ≥ 1.
TEST(Arrival, RandomWalkAddsItsCovariance) {
  AugmentedMatrix root = AugmentedMatrix::Random(5, 5);
  ArrivalCost arrival;
  arrival.information = root * root.transpose() + AugmentedMatrix::Identity(5, 5);
  arrival.mean = AugmentedVector::Random(5);
  const ArrivalCost before = arrival;
  ParameterVector variance(3);
  variance << 0.3, 0.0, 2.0;  // the second parameter constant
  AddParameterRandomWalk(variance, &arrival);
  AugmentedMatrix covariance = before.information.inverse();
  covariance.bottomRightCorner(3, 3).diagonal() += variance;
  const AugmentedMatrix expected = covariance.inverse();
  EXPECT_LT((arrival.information - expected).cwiseAbs().maxCoeff(),
            1e-10 * expected.cwiseAbs().maxCoeff());
  EXPECT_EQ(arrival.mean, before.mean);
  // No walk: unchanged, bit for bit.
  ArrivalCost unchanged = before;
  AddParameterRandomWalk(ParameterVector::Zero(3), &unchanged);
  EXPECT_EQ(unchanged.information, before.information);
}

// Π singular (the first window's arrival: nothing on the states): the walking parameters'
// information becomes 1/(1/q_A + Δt σ²), the others and the states are untouched; 1e-14
// relative: a few roundings.
TEST(Arrival, RandomWalkOnASingularArrival) {
  ParameterVector prior(3), weight(3), variance(3);
  prior << 0.0072, 7.155, 2.5;
  weight << 0.5, 0.5, 0.25;
  variance << 0.0, 0.01, 0.04;
  ArrivalCost arrival = ArrivalCost::OnParameters(prior, weight);
  AddParameterRandomWalk(variance, &arrival);
  for (int j = 0; j < 3; ++j) {
    const double expected = variance(j) > 0.0 ? 1.0 / (1.0 / weight(j) + variance(j)) : weight(j);
    EXPECT_NEAR(arrival.information(2 + j, 2 + j), expected, 1e-14 * expected) << j;
  }
  EXPECT_EQ(arrival.information.topRows(2).cwiseAbs().maxCoeff(), 0.0);
}

TEST(MheRunner, BadInputIsRejectedWithAMessage) {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kPoor, 5.0, 1);
  MheOptions options;
  options.horizon = 70;
  try {
    RunMhe(log, models::TruckParams{}, options);
    FAIL() << "no exception for a horizon longer than the log";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fewer than one window"), std::string::npos) << e.what();
  }
  options.horizon = 10;
  options.estimated = {};
  EXPECT_THROW(RunMhe(log, models::TruckParams{}, options), OptionError);
  options.estimated = {kC};
  options.iterations = 0;
  EXPECT_THROW(RunMhe(log, models::TruckParams{}, options), OptionError);
  EXPECT_THROW(ParseParameterList("C_roll,Cd"), OptionError);
  EXPECT_THROW(ParseParameterList(""), OptionError);
  EXPECT_THROW(ParseParameterList("W,W"), OptionError);
  EXPECT_EQ(ParseParameterList("W, C_roll").size(), 2u);
  options.iterations = 1;
  options.random_walk = ParameterVector::Constant(1, -1.0);
  EXPECT_THROW(RunMhe(log, models::TruckParams{}, options), OptionError);
  options.random_walk = ParameterVector::Constant(2, 0.1);  // one per estimated parameter
  EXPECT_THROW(RunMhe(log, models::TruckParams{}, options), OptionError);
  options.random_walk = ParameterVector::Constant(1, 0.1);
  options.arrival = ArrivalMode::kFixed;  // the walk needs the updated arrival
  EXPECT_THROW(RunMhe(log, models::TruckParams{}, options), OptionError);
  std::string why;
  EXPECT_TRUE(MheOptions{}.IsValid(&why)) << why;
}

}  // namespace
}  // namespace longhaul
