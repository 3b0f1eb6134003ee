// The baseline estimators (EKF, UKF, RLS, batch) against independent truths: a Kalman filter
// written in closed form on a linear-Gaussian special case of (2.4), the batch estimate (a
// second, optimization-based solver of the same posterior), exact recovery on noise-free data,
// and the NEES over seeds inside χ² bounds derived from the seed count.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <functional>
#include <utility>
#include <vector>

#include "estimation/baseline_estimators.h"
#include "problems/constructed.h"
#include "problems/random.h"
#include "tests/estimation/window_fixtures.h"
#include "tests/support/allocation_counter.h"

namespace longhaul {
namespace {

using testing::kA;
using testing::kC;
using testing::kW;

// The linear-Gaussian special case: no drag (CdAf = 0, not estimated), level road (θ^m ≡ 0) and a
// slope deviation so small that cos θ, sin θ are linear over its spread. Then (2.4) with forward
// Euler is affine in ξ = (s, v, C_roll) and in the inputs:
//   s⁺ = s + Δt v,  v⁺ = v + Δt (τ/r − C_roll m g − m g θ)/M,
// and the EKF, the UKF and the Kalman filter are the same recursion.
constexpr double kLinearSlopeDeviation = 1e-5;  // σ_θ [rad]: m g σ_θ ≪ σ_τ / r

models::TruckParams LinearTruck() {
  models::TruckParams truck;
  truck.CdAf = 0.0;
  return truck;
}

NoiseDeviations LinearNoise() {
  NoiseDeviations sigma;
  sigma.theta = kLinearSlopeDeviation;
  return sigma;
}

// A log of the linear case: the truth C_roll = 4.8e-3, τ a steady torque plus a sine, noise of
// Table 6.3 on s, v, τ (θ^m ≡ 0 exactly).
MeasurementLog LinearLog(int rows, std::uint64_t seed) {
  const models::TruckParams truck = LinearTruck();
  const double dt = 0.1;
  NormalGenerator noise(seed);
  const NoiseDeviations sigma = LinearNoise();
  std::vector<double> t, s, v, tau, theta;
  models::TruckState<double> x(0.0, 20.0);
  for (int k = 0; k < rows; ++k) {
    const double torque =
        models::SteadyStateTorque(truck, 20.0, 0.0) + 3000.0 * std::sin(2.0 * M_PI * k * dt / 30.0);
    t.push_back(k * dt);
    s.push_back(x(0) + noise(0.0, sigma.s));
    v.push_back(x(1) + noise(0.0, sigma.v));
    tau.push_back(torque + noise(0.0, sigma.tau));
    theta.push_back(0.0);
    x = models::EulerStep(
        [&](double, const models::TruckState<double>& state) {
          return models::TruckDynamics(truck, state, torque, 0.0);
        },
        x, dt);
  }
  MeasurementLog log;
  log.AddColumn("t", t);
  log.AddColumn("s", s);
  log.AddColumn("v", v);
  log.AddColumn("tau", tau);
  log.AddColumn("theta", theta);
  return log;
}

// The Kalman filter of the linear case with its matrices written out (not from the model code).
struct KalmanReference {
  Eigen::Vector3d xi;
  Eigen::Matrix3d p;
};
KalmanReference ReferenceKalman(const MeasurementLog& log, double c_roll_prior, double weight) {
  const models::TruckParams truck = LinearTruck();
  const NoiseDeviations sigma = LinearNoise();
  const double dt = log.dt();
  const double mass = truck.m + truck.J_wheel / (truck.r_wheel * truck.r_wheel);
  const double mg = truck.m * truck.g;
  Eigen::Matrix3d a;
  a << 1, dt, 0, 0, 1, -dt * mg / mass, 0, 0, 1;
  Eigen::Matrix<double, 3, 2> b;
  b << 0, 0, dt / (truck.r_wheel * mass), -dt * mg / mass, 0, 0;
  const Eigen::Matrix2d q =
      Eigen::Vector2d(sigma.tau * sigma.tau, sigma.theta * sigma.theta).asDiagonal();
  const Eigen::Matrix2d r = Eigen::Vector2d(sigma.s * sigma.s, sigma.v * sigma.v).asDiagonal();
  Eigen::Matrix<double, 2, 3> h;
  h << 1, 0, 0, 0, 1, 0;
  const auto& s = log.Column("s");
  const auto& v = log.Column("v");
  const auto& tau = log.Column("tau");
  KalmanReference ref;
  ref.xi << s[0], v[0], c_roll_prior;
  ref.p = Eigen::Vector3d(r(0, 0), r(1, 1), 1.0 / weight).asDiagonal();
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    const Eigen::Vector3d offset(0.0, dt * tau[k] / (truck.r_wheel * mass), 0.0);
    ref.xi = a * ref.xi + offset;
    ref.p = a * ref.p * a.transpose() + b * q * b.transpose();
    const Eigen::Matrix2d innovation = h * ref.p * h.transpose() + r;
    const Eigen::Matrix<double, 3, 2> gain = ref.p * h.transpose() * innovation.inverse();
    ref.xi += gain * (Eigen::Vector2d(s[k + 1], v[k + 1]) - h * ref.xi);
    ref.p = (Eigen::Matrix3d::Identity() - gain * h) * ref.p;
  }
  return ref;
}

// Two algebraically equal, contracting recursions of a few thousand steps differ by rounding:
// far below 1e-8 relative (the update's condition number, σ_s²/σ_C², enters only through the
// gain's product with the innovation, which is O(1) in each component's own scale).
constexpr double kRecursionAgreement = 1e-8;
// The UKF differs from the EKF by the curvature of cos θ over the σ_θ spread, a force of
// C_roll m g σ_θ²/2 ≈ 1e-7 N against the input noise σ_τ/r ≈ 80 N: relative 1e-9; 1e-7 leaves room.
constexpr double kUnscentedAgreement = 1e-7;
// The batch estimate: the SQP stops at a scaled step ≤ 1e-10 (C_roll in units of 1e-3), and
// the optimizer moves θ_k off 0 by ~σ_θ where the model's curvature is of relative size σ_θ².
constexpr double kBatchAgreement = 1e-6;

KalmanOptions LinearOptions() {
  KalmanOptions options;
  options.estimated = {kC};
  options.initial = ParameterVector::Constant(1, 7.2e-3);
  options.sigma = LinearNoise();
  return options;
}

TEST(BaselineEstimators, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(KalmanOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(RlsOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(BatchOptions{}.IsValid(&why)) << why;
  KalmanOptions zero_prior;
  zero_prior.prior_weight = ParameterVector::Constant(1, 0.0);
  EXPECT_FALSE(zero_prior.IsValid(&why));
  EXPECT_NE(why.find("prior weight"), std::string::npos) << why;
  RlsOptions bad_forgetting;
  bad_forgetting.forgetting = ParameterVector::Constant(1, 1.5);
  EXPECT_FALSE(bad_forgetting.IsValid(&why));
  EXPECT_EQ(ParseEstimatorMethod("ukf"), EstimatorMethod::kUkf);
  EXPECT_THROW(ParseEstimatorMethod("kalman"), OptionError);
}

// The four estimators' options share their first checks (EstimatedAndInitialAreValid): each
// refuses no estimated parameter, four, and initial values of the wrong count or not finite, with
// the same reason.
template <typename Options>
void ExpectTheSharedChecks() {
  const std::vector<TruckParameter> all = {TruckParameter::kRollingResistance,
                                           TruckParameter::kDragArea, TruckParameter::kWind,
                                           TruckParameter::kMass};
  std::string why;
  Options none;
  none.estimated.clear();
  EXPECT_FALSE(none.IsValid(&why));
  EXPECT_NE(why.find("estimate between 1 and 4"), std::string::npos) << why;
  Options five;
  five.estimated = all;
  five.estimated.push_back(TruckParameter::kWind);
  EXPECT_FALSE(five.IsValid(&why));
  EXPECT_NE(why.find("estimate between 1 and 4"), std::string::npos) << why;
  for (const ParameterVector& initial :
       {ParameterVector(ParameterVector::Constant(2, 0.005)),
        ParameterVector(ParameterVector::Constant(1, std::nan("")))}) {
    Options wrong;
    wrong.initial = initial;
    why.clear();
    EXPECT_FALSE(wrong.IsValid(&why));
    EXPECT_NE(why.find("one finite initial value"), std::string::npos) << why;
  }
  Options right;
  right.initial = ParameterVector::Constant(1, 0.005);
  EXPECT_TRUE(right.IsValid(&why)) << why;
}

TEST(BaselineEstimators, TheEstimatorsShareTheirFirstChecks) {
  ExpectTheSharedChecks<MheOptions>();
  ExpectTheSharedChecks<KalmanOptions>();
  ExpectTheSharedChecks<RlsOptions>();
  ExpectTheSharedChecks<BatchOptions>();
}

TEST(BaselineEstimators, EkfEqualsTheClosedFormKalmanFilterOnTheLinearCase) {
  const MeasurementLog log = LinearLog(600, 11);
  const MheResult ekf = RunEkf(log, LinearTruck(), LinearOptions());
  ASSERT_EQ(ekf.samples.size(), log.rows() - 1);
  EXPECT_EQ(ekf.failed_steps, 0);
  const KalmanReference ref = ReferenceKalman(log, 7.2e-3, 0.5);
  const MheSample& last = ekf.samples.back();
  EXPECT_NEAR(last.estimate(0), ref.xi(2), kRecursionAgreement * std::abs(ref.xi(2)));
  EXPECT_NEAR(last.covariance(0, 0), ref.p(2, 2), kRecursionAgreement * ref.p(2, 2));
  // The estimate is informative: σ far below the prior's 1.4 and the truth inside 4σ.
  EXPECT_LT(last.deviation(0), 1e-3);
  EXPECT_LT(std::abs(last.estimate(0) - 4.8e-3), 4.0 * last.deviation(0));
}

TEST(BaselineEstimators, UkfEqualsEkfOnTheLinearCase) {
  const MeasurementLog log = LinearLog(600, 12);
  const MheResult ekf = RunEkf(log, LinearTruck(), LinearOptions());
  const MheResult ukf = RunUkf(log, LinearTruck(), LinearOptions());
  ASSERT_EQ(ukf.samples.size(), ekf.samples.size());
  EXPECT_EQ(ukf.failed_steps, 0);
  for (std::size_t k : {std::size_t{0}, std::size_t{100}, ekf.samples.size() - 1}) {
    const double scale = std::abs(ekf.samples[k].estimate(0)) + ekf.samples[k].deviation(0);
    EXPECT_NEAR(ukf.samples[k].estimate(0), ekf.samples[k].estimate(0), kUnscentedAgreement * scale)
        << k;
    EXPECT_NEAR(ukf.samples[k].deviation(0), ekf.samples[k].deviation(0),
                kUnscentedAgreement * ekf.samples[k].deviation(0))
        << k;
  }
}

TEST(BaselineEstimators, BatchEqualsTheFilterAndTheMheOnTheLinearCase) {
  const MeasurementLog log = LinearLog(400, 13);
  const MheResult ekf = RunEkf(log, LinearTruck(), LinearOptions());
  BatchOptions batch_options;
  batch_options.estimated = {kC};
  batch_options.initial = ParameterVector::Constant(1, 7.2e-3);
  batch_options.sigma = LinearNoise();
  const MheResult batch = RunBatch(log, LinearTruck(), batch_options);
  ASSERT_EQ(batch.samples.size(), log.rows() - 1);
  ASSERT_EQ(batch.failed_steps, 0) << batch.first_failure;
  const MheSample& filtered = ekf.samples.back();
  const MheSample& full = batch.samples.back();
  EXPECT_NEAR(full.estimate(0), filtered.estimate(0), kBatchAgreement * std::abs(full.estimate(0)));
  EXPECT_NEAR(full.deviation(0), filtered.deviation(0), kBatchAgreement * full.deviation(0));
  // The MHE with the updated arrival, each window to convergence, ends at the same estimate.
  MheOptions mhe;
  mhe.estimated = {kC};
  mhe.initial = ParameterVector::Constant(1, 7.2e-3);
  mhe.sigma = LinearNoise();
  mhe.horizon = 30;
  mhe.converge = true;
  const MheResult moving = RunMhe(log, LinearTruck(), mhe);
  EXPECT_NEAR(moving.samples.back().estimate(0), full.estimate(0),
              kBatchAgreement * std::abs(full.estimate(0)));
}

// Noise-free constructed data (Euler steps of (2.4) itself): the windowed regression is exact.
TEST(BaselineEstimators, RlsRecoversTheParametersFromNoiseFreeData) {
  const MeasurementLog log = testing::ConstructedLog(ConstructedKind::kRich, 300.0, 1, true);
  RlsOptions options;
  // The assumed noise → 0, so that the prior's pull vanishes against the data.
  options.sigma = NoiseDeviations{1e-6, 1e-6, 1e-6, 1e-9};
  options.estimated = {kC, kA};
  options.initial = ParameterVector(2);
  options.initial << 7.2e-3, 1.5 * 0.53 * 9.0;
  const MheResult exact = RunRls(log, models::TruckParams{}, options);
  ASSERT_EQ(exact.failed_steps, 0);
  // W known: the regression is linear in (C_roll, CdAf) without approximation; what is left is
  // the prior's pull, (1/σ_prior²)/(data information) ≈ 1e-10 relative, and rounding.
  constexpr double kExactRecovery = 1e-7;
  EXPECT_NEAR(exact.samples.back().estimate(0), 4.8e-3, kExactRecovery * 4.8e-3);
  EXPECT_NEAR(exact.samples.back().estimate(1), 0.53 * 9.0, kExactRecovery * 0.53 * 9.0);

  // All three: the constant CdAf·W²·½ρ_a is lumped into C_roll's regressor m g cos θ; the misfit
  // is a force ½ρ_a CdAf W² (1 − cos θ) ≤ ½ρ_a CdAf W² θ_max²/2, which moves C_roll by at most
  // about that force over m g and the others by its share of the speed regressors.
  options.estimated = {kC, kA, kW};
  options.initial = ParameterVector(3);
  options.initial << 7.2e-3, 1.5 * 0.53 * 9.0, 2.5;
  const MheResult lumped = RunRls(log, models::TruckParams{}, options);
  ASSERT_EQ(lumped.failed_steps, 0);
  const models::TruckParams truth;
  double theta_max = 0.0;
  for (double th : log.Column("theta")) theta_max = std::max(theta_max, std::abs(th));
  const double misfit =
      0.5 * truth.rho_a * truth.CdAf * truth.W * truth.W * theta_max * theta_max / 2.0;  // [N]
  const double drag_scale = 0.5 * truth.rho_a * 20.0 * 20.0;  // ∂F/∂CdAf at 20 m/s [N/m²]
  EXPECT_NEAR(lumped.samples.back().estimate(0), truth.C_roll, misfit / (truth.m * truth.g));
  EXPECT_NEAR(lumped.samples.back().estimate(1), truth.CdAf, 10.0 * misfit / drag_scale);
  EXPECT_NEAR(lumped.samples.back().estimate(2), truth.W,
              10.0 * misfit / (truth.rho_a * truth.CdAf * 20.0));
}

// χ²(d) quantile by the Wilson–Hilferty approximation (relative error < 1e-3 for d ≥ 10).
double ChiSquareQuantile(double dof, double z) {
  const double c = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - c + z * std::sqrt(c), 3);
}

// The NEES at the last sample, summed over S seeds, is χ²(S·n_ρ) for a consistent filter; the
// two-sided 99 % band of the sum (z = 2.576) is the test's bound. C_roll and CdAf from 150 % of
// the truth. (With W estimated as well, both filters are overconfident with constant parameters:
// the information gathered while W is far off is linearized at the wrong W and never revised;
// docs/results.md shows it and the random walk that cures it.)
void ExpectConsistent(MheResult (*run)(const MeasurementLog&, const models::TruckParams&,
                                       const KalmanOptions&)) {
  constexpr int kSeeds = 12;
  constexpr double kZ99 = 2.576;
  KalmanOptions options;
  options.estimated = {kC, kA};
  options.initial = ParameterVector(2);
  options.initial << 1.5 * 4.8e-3, 1.5 * 0.53 * 9.0;
  const models::TruckParams truth;
  const Eigen::Vector2d truth_rho(truth.C_roll, truth.CdAf);
  double nees_sum = 0.0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const MeasurementLog log = testing::ConstructedLog(ConstructedKind::kRich, 300.0, seed);
    const MheResult result = run(log, models::TruckParams{}, options);
    ASSERT_EQ(result.failed_steps, 0) << result.first_failure;
    const MheSample& last = result.samples.back();
    const Eigen::Vector2d error = last.estimate - truth_rho;
    const Eigen::Matrix2d p = last.covariance;
    nees_sum += error.dot(p.ldlt().solve(error));
  }
  const double dof = 2.0 * kSeeds;
  EXPECT_GT(nees_sum, ChiSquareQuantile(dof, -kZ99));
  EXPECT_LT(nees_sum, ChiSquareQuantile(dof, kZ99));
}

TEST(BaselineEstimators, EkfIsConsistentOverSeeds) { ExpectConsistent(&RunEkf); }
TEST(BaselineEstimators, UkfIsConsistentOverSeeds) { ExpectConsistent(&RunUkf); }

// All three parameters from 150 % / 150 % / 50 % of the truth on 600 s of rich data (the study of
// docs/results.md, here on the tuning seeds 101–104). The batch's smallest information eigenvalue
// is the prior's q_A = 0.5 to within 1 %: along that direction u (mostly W, with CdAf: the curve
// CdAf·(v̄ − W) = const on which the drag barely changes) the data carry nothing. The EKF with
// constant parameters claims more than 5× the batch's information along u (15–22× on these
// seeds): the information of each sample lies along ∇ρF, taken at the current, wrong (CdAf, W)
// and never revised, so samples linearized at different points add up to spurious rank.
// Started at the truth, it claims far less (the mechanism is the linearization point).
ParameterVector ThreeParameterStart() {
  const models::TruckParams truth;
  ParameterVector start(3);
  start << 1.5 * truth.C_roll, 1.5 * truth.CdAf, 0.5 * truth.W;
  return start;
}

double InformationAlong(const ParameterMatrix& covariance, const Eigen::Vector3d& u) {
  return u.dot(Eigen::Matrix3d(covariance).inverse() * u);
}

TEST(BaselineEstimators, ConstantParameterEkfOverclaimsTheUnobservedDirection) {
  const models::TruckParams truth;
  const std::vector<TruckParameter> all = {kC, kA, kW};
  ParameterVector at_truth(3), walk(3);
  at_truth << truth.C_roll, truth.CdAf, truth.W;
  walk << 1e-5, 0.03, 0.03;  // the documented random walk (next test)
  const Eigen::Vector3d start_error = Eigen::Vector3d(ThreeParameterStart()) - at_truth;
  // The numbers of docs/results.md ("Three parameters: why the filters over-claim").
  std::printf(
      "seed | batch min eigenvalue | u | u'P^-1u: EKF, EKF from truth, EKF random walk | "
      "batch NEES along its eigenvectors 0 1 2 | start and final error along u\n");
  for (int seed = 101; seed <= 104; ++seed) {
    const MeasurementLog log = testing::ConstructedLog(ConstructedKind::kRich, 600.0, seed);
    BatchOptions batch_options;
    batch_options.estimated = all;
    batch_options.initial = ThreeParameterStart();
    const MheResult batch = RunBatch(log, truth, batch_options);
    ASSERT_EQ(batch.failed_steps, 0) << batch.first_failure;
    const Eigen::Matrix3d information = Eigen::Matrix3d(batch.samples.back().covariance).inverse();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(information);
    EXPECT_NEAR(eigen.eigenvalues()(0), 0.5, 0.01 * 0.5) << "seed " << seed;
    const Eigen::Vector3d u = eigen.eigenvectors().col(0);
    // The data move the batch estimate along u by less than a tenth of the start's error there.
    const Eigen::Vector3d batch_error = Eigen::Vector3d(batch.samples.back().estimate) - at_truth;
    EXPECT_NEAR(batch_error.dot(u), start_error.dot(u), 0.1 * std::abs(start_error.dot(u)))
        << "seed " << seed;
    KalmanOptions options;
    options.estimated = all;
    options.initial = ThreeParameterStart();
    const double from_start =
        InformationAlong(RunEkf(log, truth, options).samples.back().covariance, u);
    options.random_walk = walk;
    const double with_walk =
        InformationAlong(RunEkf(log, truth, options).samples.back().covariance, u);
    options.random_walk = ParameterVector();
    options.initial = at_truth;
    const double from_truth =
        InformationAlong(RunEkf(log, truth, options).samples.back().covariance, u);
    const double batch_along = u.dot(information * u);
    EXPECT_GT(from_start, 5.0 * batch_along) << "seed " << seed;
    EXPECT_GT(from_start, 2.0 * from_truth) << "seed " << seed;
    EXPECT_LT(with_walk, 1.5 * batch_along) << "seed " << seed;
    double split[3];
    for (int i = 0; i < 3; ++i) {
      const double c = eigen.eigenvectors().col(i).dot(batch_error);
      split[i] = eigen.eigenvalues()(i) * c * c;
    }
    std::printf("%d | %.4f | (%.1e, %.2f, %.2f) | %.2f %.2f %.2f | %.3f %.3f %.3f | %.2f %.2f\n",
                seed, eigen.eigenvalues()(0), u(0), u(1), u(2), from_start, from_truth, with_walk,
                split[0], split[1], split[2], start_error.dot(u), batch_error.dot(u));
  }
}

// With the documented random walk of the parameters (σ_rw = 1e-5, 0.03 m²/√s, 0.03 m/s/√s, chosen
// on seeds 101–150, docs/results.md) the EKF, the UKF and the MHE (updated arrival) are
// consistent on the same problem: every final error within 3σ, and the final NEES summed over S
// seeds inside the two-sided 99 % band of χ²(3S). Seeds 105–112 (tuning range).
TEST(BaselineEstimators, RandomWalkMakesTheThreeParameterFiltersConsistent) {
  constexpr double kZ99 = 2.576;
  const models::TruckParams truth;
  const Eigen::Vector3d truth_rho(truth.C_roll, truth.CdAf, truth.W);
  ParameterVector walk(3);
  walk << 1e-5, 0.03, 0.03;
  KalmanOptions kalman;
  kalman.estimated = {kC, kA, kW};
  kalman.initial = ThreeParameterStart();
  kalman.random_walk = walk;
  MheOptions mhe;
  mhe.estimated = kalman.estimated;
  mhe.initial = kalman.initial;
  mhe.random_walk = walk;
  const std::vector<std::pair<const char*, std::function<MheResult(const MeasurementLog&)>>> runs =
      {{"ekf", [&](const MeasurementLog& log) { return RunEkf(log, truth, kalman); }},
       {"ukf", [&](const MeasurementLog& log) { return RunUkf(log, truth, kalman); }},
       {"mhe", [&](const MeasurementLog& log) { return RunMhe(log, truth, mhe); }}};
  std::vector<double> nees_sum(runs.size(), 0.0);
  constexpr int kFirstSeed = 105, kSeeds = 8;
  for (int seed = kFirstSeed; seed < kFirstSeed + kSeeds; ++seed) {
    const MeasurementLog log = testing::ConstructedLog(ConstructedKind::kRich, 600.0, seed);
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const MheResult result = runs[r].second(log);
      ASSERT_EQ(result.failed_steps, 0) << runs[r].first << ": " << result.first_failure;
      const MheSample& last = result.samples.back();
      const Eigen::Vector3d error = Eigen::Vector3d(last.estimate) - truth_rho;
      for (int j = 0; j < 3; ++j) {
        EXPECT_LE(std::abs(error(j)), 3.0 * last.deviation(j))
            << runs[r].first << " seed " << seed << " parameter " << j;
      }
      nees_sum[r] += error.dot(Eigen::Matrix3d(last.covariance).ldlt().solve(error));
    }
  }
  for (std::size_t r = 0; r < runs.size(); ++r) {
    EXPECT_GT(nees_sum[r], ChiSquareQuantile(3.0 * kSeeds, -kZ99)) << runs[r].first;
    EXPECT_LT(nees_sum[r], ChiSquareQuantile(3.0 * kSeeds, kZ99)) << runs[r].first;
  }
}

// "Hot paths allocate nothing after construction": the EKF step is the filter's hot path.
// The MHE's random walk on the arrival (estimation/arrival.h) runs once per sample in RunMhe's
// loop: it allocates nothing either.
TEST(BaselineEstimators, ArrivalRandomWalkAllocatesNothing) {
  ArrivalCost arrival;
  AugmentedMatrix root = AugmentedMatrix::Random(5, 5);
  arrival.information = root * root.transpose() + AugmentedMatrix::Identity(5, 5);
  arrival.mean = AugmentedVector::Zero(5);
  ParameterVector variance(3);
  variance << 1e-11, 9e-5, 9e-5;
  const std::size_t before = testing::AllocationCount();
  for (int k = 0; k < 10; ++k) AddParameterRandomWalk(variance, &arrival);
  EXPECT_EQ(testing::AllocationCount(), before);
  EXPECT_TRUE(arrival.information.allFinite());
}

TEST(BaselineEstimators, EkfStepAllocatesNothing) {
  const MeasurementLog log = testing::ConstructedLog(ConstructedKind::kRich, 10.0, 1);
  KalmanOptions options;
  options.estimated = {kC, kA, kW};
  ExtendedKalmanFilter filter(models::TruckParams{}, log.dt(), options);
  filter.Reset({log.Column("s")[0], log.Column("v")[0]});
  const std::size_t before = testing::AllocationCount();
  bool ok = true;
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    ok = filter.Step({log.Column("tau")[k], log.Column("theta")[k]},
                     {log.Column("s")[k + 1], log.Column("v")[k + 1]}) &&
         ok;
  }
  EXPECT_EQ(testing::AllocationCount(), before);
  EXPECT_TRUE(ok);
}

TEST(BaselineEstimators, ShortLogsAreInputErrors) {
  const MeasurementLog log = LinearLog(20, 1);
  RlsOptions options;
  options.window = 50;
  EXPECT_THROW(RunRls(log, LinearTruck(), options), InputError);
}

}  // namespace
}  // namespace longhaul
