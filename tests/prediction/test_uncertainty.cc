// The uncertainty of the prediction (Section 5.4, prediction/uncertainty.h): the counter-based
// normal draws, the Monte Carlo against the thesis form sample by sample, its determinism across
// thread counts, the first-order propagation against the closed-form stationary covariance of a
// loop at equilibrium on a constant slope, and both methods against each other on the default
// road.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <thread>
#include <vector>

#include "models/closed_loop.h"
#include "models/integrators.h"
#include "prediction/counter_normal.h"
#include "prediction/thesis_integrator.h"
#include "prediction/uncertainty.h"
#include "problems/default_road.h"
#include "tests/prediction/prediction_testing.h"

namespace longhaul::prediction {
namespace {

using models::DriverModel;
using models::Saturation;

// The standard error of a sample deviation of n normal values is σ/√(2n), of a mean σ/√n; the
// statistical checks below allow 4 of them (a false failure about once in 16 000 runs per check,
// and the seeds are fixed, so a pass is reproducible).
constexpr double kStandardErrors = 4.0;

double Relative(double a, double b) { return std::abs(a - b) / std::abs(b); }

TEST(Uncertainty, DefaultsAreValidAndTable51) {
  std::string why;
  EXPECT_TRUE(UncertaintyDeviations{}.IsValid(&why)) << why;
  EXPECT_TRUE(MonteCarloOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(FirstOrderOptions{}.IsValid(&why)) << why;
  const UncertaintyDeviations d;
  EXPECT_EQ(d.CdAf, 1.29);
  EXPECT_EQ(d.C_roll, 0.0012);
  EXPECT_EQ(d.W, 1.25);
  EXPECT_EQ(d.v, 0.47);
  EXPECT_EQ(d.I, 0.30);
  EXPECT_EQ(d.theta, 5.0e-4);
  ClosedLoop loop;
  EXPECT_EQ(d.IntegratorDeviation(loop), 0.30);
  loop.model = DriverModel::kModel2;
  EXPECT_DOUBLE_EQ(d.IntegratorDeviation(loop), 0.30 * loop.driver.Ki);
}

TEST(Uncertainty, BadInputIsAStatusWithAReason) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {0.0, 100.0, 1.0});
  ClosedLoop loop;
  InitialState start;
  UncertaintyDeviations negative;
  negative.W = -1.0;
  MonteCarloResult r = RunMonteCarlo(plan, loop, start, negative);
  EXPECT_EQ(r.status, UncertaintyStatus::kInvalidInput);
  EXPECT_NE(r.message.find("deviation of W"), std::string::npos) << r.message;
  MonteCarloOptions one;
  one.samples = 1;
  r = RunMonteCarlo(plan, loop, start, {}, one);
  EXPECT_EQ(r.status, UncertaintyStatus::kInvalidInput);
  EXPECT_NE(r.message.find("at least 2 samples"), std::string::npos) << r.message;
  UncertaintyDeviations steep;
  steep.theta = 0.1;
  EXPECT_EQ(RunMonteCarlo(plan, loop, start, steep).status, UncertaintyStatus::kInvalidInput);
  // The first-order propagation is for closed loop #2 only (Section 5.4.2).
  const FirstOrderResult f = PropagateFirstOrder(plan, loop, start);
  EXPECT_EQ(f.status, UncertaintyStatus::kInvalidInput);
  EXPECT_NE(f.message.find("closed loop #2"), std::string::npos) << f.message;
  // A sample below the floor: a start just above it, with the Table 5.1 spread of v0.
  start.v = 1.2;
  MonteCarloOptions few;
  few.samples = 32;
  r = RunMonteCarlo(plan, loop, start, {}, few);
  EXPECT_EQ(r.status, UncertaintyStatus::kSpeedBelowFloor);
  EXPECT_NE(r.message.find("below the floor"), std::string::npos) << r.message;
}

// ---- the draws -------------------------------------------------------------------------------

TEST(CounterNormal, SeriesMatchTheLibrary) {
  // The draws are single precision (counter_normal.h). Log: the series leaves out less than 3e-9
  // relative; the rest is the rounding of its dozen float operations, each at most half an ulp
  // (2⁻²⁴ relative), and the reduction's cancellation (ln x = −ln 2 + ln m, |ln m| ≤ ½ ln 2 where
  // x ∈ [½, √½]) at most doubles it: kFloatBound = 16 float ulp (2⁻²³ each) relative, against the
  // double-precision library on the float argument.
  constexpr double kFloatUlp = 0x1.0p-23;
  constexpr double kFloatBound = 16 * kFloatUlp;
  double worst_log = 0.0;
  for (float x = 0x1.0p-32f; x <= 1.0f; x *= 1.0137f) {
    const double exact = std::log(static_cast<double>(x));
    worst_log = std::max(worst_log, std::abs(Log(x) - exact) / std::abs(exact + 1e-300));
  }
  EXPECT_LT(worst_log, kFloatBound);
  EXPECT_EQ(Log(1.0f), 0.0f);
  // cos and sin on [−π/4, π/4], values in [0, 1]: the series leaves out below 2e-9; eight
  // roundings of at most half an ulp of 1 (2⁻²⁴): kTrigBound = 8 float ulp absolute.
  constexpr double kTrigBound = 8 * kFloatUlp;
  double worst_trig = 0.0;
  for (double a = -std::numbers::pi / 4; a <= std::numbers::pi / 4; a += 1e-4) {
    float c, s;
    const float af = static_cast<float>(a);
    QuarterTurnCosSin(af, &c, &s);
    worst_trig = std::max({worst_trig, std::abs(c - std::cos(static_cast<double>(af))),
                           std::abs(s - std::sin(static_cast<double>(af)))});
  }
  EXPECT_LT(worst_trig, kTrigBound);
  // The stated tail: the smallest u₁, 2⁻³², gives the largest radius √(64 ln 2) = 6.660.
  EXPECT_NEAR(BoxMullerRadius(0x1.0p-32f), std::sqrt(64.0 * std::numbers::ln2), kFloatBound * 6.66);
  EXPECT_EQ(BoxMullerRadius(1.0f), 0.0f);
}

TEST(CounterNormal, DrawsAreStandardNormal) {
  // 200 000 draws spread over samples and indices: the moments within kStandardErrors of their
  // standard errors (mean 1/√n, variance √(2/n), skewness √(6/n), excess kurtosis √(24/n)), and
  // Kolmogorov–Smirnov against Φ: √n·D below 1.95, its 0.1 % critical value.
  std::vector<double> z;
  for (std::uint64_t sample = 0; sample < 200; ++sample) {
    for (std::uint64_t index = 0; index < 1000; ++index)
      z.push_back(CounterNormal(7, sample, index));
  }
  const double n = static_cast<double>(z.size());
  const DistributionSummary d = Summarize(z);
  EXPECT_LT(std::abs(d.mean), kStandardErrors / std::sqrt(n));
  EXPECT_LT(std::abs(d.std * d.std - 1.0), kStandardErrors * std::sqrt(2.0 / n));
  EXPECT_LT(std::abs(d.skewness), kStandardErrors * std::sqrt(6.0 / n));
  EXPECT_LT(std::abs(d.excess_kurtosis), kStandardErrors * std::sqrt(24.0 / n));
  std::sort(z.begin(), z.end());
  double ks = 0.0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    const double cdf = 0.5 * std::erfc(-z[i] / std::sqrt(2.0));
    ks = std::max({ks, std::abs(cdf - static_cast<double>(i) / n),
                   std::abs(cdf - static_cast<double>(i + 1) / n)});
  }
  EXPECT_LT(std::sqrt(n) * ks, 1.95);
  // Neighbouring streams are uncorrelated: draw 0 of samples k and k + 1.
  double product = 0.0;
  for (std::uint64_t k = 0; k < 20000; ++k)
    product += CounterNormal(7, k, 0) * CounterNormal(7, k + 1, 0);
  EXPECT_LT(std::abs(product / 20000.0), kStandardErrors / std::sqrt(20000.0));
  // Another seed gives other draws.
  EXPECT_NE(CounterNormal(7, 3, 5), CounterNormal(8, 3, 5));
}

TEST(Summarize, KnownDistributions) {
  // The n midpoints (i + ½)/n, a discrete uniform distribution: mean ½, skewness 0, unbiased
  // variance (n + 1)/(12 n), excess kurtosis −6(n² + 1)/(5(n² − 1)). Tolerances: rounding of
  // sums of 1e5 terms.
  const int count = 100000;
  const double n = count;
  std::vector<double> uniform;
  for (int i = 0; i < count; ++i) uniform.push_back((i + 0.5) / n);
  const DistributionSummary u = Summarize(uniform);
  EXPECT_NEAR(u.mean, 0.5, 1e-12);
  EXPECT_NEAR(u.std, std::sqrt((n + 1) / (12 * n)), 1e-12);
  EXPECT_NEAR(u.skewness, 0.0, 1e-9);
  EXPECT_NEAR(u.excess_kurtosis, -6 * (n * n + 1) / (5 * (n * n - 1)), 1e-9);
  EXPECT_LT(u.jarque_bera_p, 1e-10);  // not normal
  const Histogram h = MakeHistogram(uniform, 10);
  ASSERT_EQ(h.counts.size(), 10u);
  for (std::size_t c : h.counts) EXPECT_EQ(c, 10000u);
  EXPECT_EQ(h.edges.front(), uniform.front());
  EXPECT_EQ(h.edges.back(), uniform.back());
}

// ---- the Monte Carlo against the thesis form ---------------------------------------------------

struct Case {
  DriverModel model;
  Saturation saturation;
  bool baseline_version = false;  // MonteCarloOptions::baseline_version
};

class MonteCarloSamples : public ::testing::TestWithParam<Case> {};

// Each sample is Function 1 with its perturbations: the batched, lane-wise recursion (one
// division per step, the slope's cos and sin by the angle sum) against PredictThesisForm on
// SampleClosedLoop/SamplePlan. They differ by rounding only: 1e-9 relative on v and τ is 10⁶
// times the rounding of one step and far below any difference of the model (a missing term of
// the grade force moves v by 1e-3 within 100 m). kMonteCarloLanes + 5 samples: a full batch and a
// partial one (the two instantiations of the batch, with and without weights).
// Each case runs twice, with the version the CPU's dispatch picks (with FMA on AVX2 and AVX-512
// machines) and with the baseline version, which rounds the dynamics differently: each is held
// to the same bound against the same reference, never to the other's bits.
TEST_P(MonteCarloSamples, EachSampleIsTheThesisFormWithItsPerturbations) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {10000.0, 3000.0, 1.0});
  ClosedLoop loop;
  loop.model = GetParam().model;
  InitialState start;
  start.v = plan.vlim.front() - 1.0;
  start.I = IntegratorFromPower(loop, 1.5e5, 1.0);
  MonteCarloOptions options;
  options.samples = kMonteCarloLanes + 5;
  options.seed = 11;
  options.saturation = GetParam().saturation;
  options.baseline_version = GetParam().baseline_version;
  const MonteCarloResult mc = RunMonteCarlo(plan, loop, start, {}, options);
  ASSERT_TRUE(mc.ok()) << mc.message;
  ASSERT_EQ(mc.final_v.size(), kMonteCarloLanes + 5);
  if (options.baseline_version) {
    EXPECT_EQ(mc.instruction_set, "baseline (the build's -march, no fma)");
  } else {
    EXPECT_EQ(mc.instruction_set, MonteCarloInstructionSet());
  }

  ThesisIntegratorOptions thesis;
  thesis.saturation = options.saturation;
  const std::size_t rows = plan.s.size();
  std::vector<double> sum_v(rows), sum_v2(rows), sum_tau(rows), sum_tau2(rows), saturated(rows);
  RoadPlan sample_plan;
  Prediction p;
  for (std::uint64_t k = 0; k < options.samples; ++k) {
    ClosedLoop sample_loop;
    InitialState sample_start;
    SampleClosedLoop(loop, start, {}, options.seed, k, &sample_loop, &sample_start);
    SamplePlan(plan, {}, options.seed, k, &sample_plan);
    ASSERT_TRUE(PredictThesisForm(sample_plan, sample_loop, sample_start, &p, thesis).ok());
    EXPECT_LT(Relative(mc.final_v[k], p.v.back()), 1e-9) << "sample " << k;
    EXPECT_LT(Relative(mc.final_tau[k], p.tau.back()), 1e-9) << "sample " << k;
    for (std::size_t i = 0; i < rows; ++i) {
      const double dv = p.v[i] - mc.nominal.v[i];
      const double dtau = p.tau[i] - mc.nominal.tau[i];
      sum_v[i] += dv;
      sum_v2[i] += dv * dv;
      sum_tau[i] += dtau;
      sum_tau2[i] += dtau * dtau;
      const double power =
          loop.model == DriverModel::kModel1
              ? sample_loop.driver.Kp * (plan.vlim[i] - p.v[i]) + sample_loop.driver.Ki * p.I[i]
              : sample_loop.driver.Kp * (plan.vlim[i] - p.v[i]) + p.I[i];
      saturated[i] += std::abs(power) >= loop.driver.pmax ? 1.0 : 0.0;
    }
  }
  const double n = static_cast<double>(options.samples);
  double saturated_rows = 0.0;
  for (std::size_t i = 0; i < rows; i += 7) {
    const double v_std = std::sqrt((sum_v2[i] - sum_v[i] * sum_v[i] / n) / (n - 1));
    const double tau_std = std::sqrt((sum_tau2[i] - sum_tau[i] * sum_tau[i] / n) / (n - 1));
    EXPECT_NEAR(mc.bands.v_mean[i], mc.nominal.v[i] + sum_v[i] / n, 1e-9) << "row " << i;
    EXPECT_NEAR(mc.bands.tau_mean[i], mc.nominal.tau[i] + sum_tau[i] / n, 1e-5) << "row " << i;
    EXPECT_NEAR(mc.bands.v_std[i], v_std, 1e-7 * v_std + 1e-12) << "row " << i;
    EXPECT_NEAR(mc.bands.tau_std[i], tau_std, 1e-7 * tau_std + 1e-9) << "row " << i;
    EXPECT_EQ(mc.saturated_fraction[i], saturated[i] / n) << "row " << i;
    saturated_rows += saturated[i] > 0.0 ? 1.0 : 0.0;
  }
  EXPECT_GT(saturated_rows, 0.0) << "the case should reach the saturation";
}

INSTANTIATE_TEST_SUITE_P(ModelsAndSaturations, MonteCarloSamples,
                         ::testing::Values(Case{DriverModel::kModel1, Saturation::kHard},
                                           Case{DriverModel::kModel2, Saturation::kHard},
                                           Case{DriverModel::kModel1, Saturation::kSmooth},
                                           Case{DriverModel::kModel2, Saturation::kSmooth},
                                           Case{DriverModel::kModel1, Saturation::kHard, true},
                                           Case{DriverModel::kModel2, Saturation::kHard, true},
                                           Case{DriverModel::kModel1, Saturation::kSmooth, true},
                                           Case{DriverModel::kModel2, Saturation::kSmooth, true}));

class MonteCarloVersions : public ::testing::TestWithParam<bool> {};

// For the dispatched version and for the baseline one (GetParam: baseline_version).
TEST_P(MonteCarloVersions, SameSeedSameBytesWhateverTheThreads) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {20000.0, 2000.0, 1.0});
  ClosedLoop loop;
  InitialState start;
  start.v = plan.vlim.front();
  MonteCarloOptions options;
  // 8 chunks of 4 batches: every thread count splits them differently.
  options.samples = 32 * kMonteCarloLanes;
  options.seed = 3;
  options.threads = 1;
  options.baseline_version = GetParam();
  const MonteCarloResult one = RunMonteCarlo(plan, loop, start, {}, options);
  ASSERT_TRUE(one.ok()) << one.message;
  auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
  };
  for (int threads : {2, 3, 5}) {
    options.threads = threads;
    const MonteCarloResult r = RunMonteCarlo(plan, loop, start, {}, options);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.threads, threads);
    EXPECT_TRUE(same(r.final_v, one.final_v)) << threads << " threads";
    EXPECT_TRUE(same(r.final_tau, one.final_tau)) << threads << " threads";
    EXPECT_TRUE(same(r.bands.v_mean, one.bands.v_mean)) << threads << " threads";
    EXPECT_TRUE(same(r.bands.v_std, one.bands.v_std)) << threads << " threads";
    EXPECT_TRUE(same(r.bands.tau_mean, one.bands.tau_mean)) << threads << " threads";
    EXPECT_TRUE(same(r.bands.tau_std, one.bands.tau_std)) << threads << " threads";
    EXPECT_TRUE(same(r.saturated_fraction, one.saturated_fraction)) << threads << " threads";
  }
  options.seed = 4;
  EXPECT_NE(RunMonteCarlo(plan, loop, start, {}, options).final_v, one.final_v);
}

INSTANTIATE_TEST_SUITE_P(DispatchedAndBaseline, MonteCarloVersions, ::testing::Bool());

TEST(MonteCarlo, ReportsProgressInTenths) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {20000.0, 200.0, 1.0});
  ClosedLoop loop;
  InitialState start;
  start.v = plan.vlim.front();
  MonteCarloOptions options;
  options.samples = 5000;  // 20 chunks of 256 (4 batches of 64)
  std::vector<std::size_t> done;
  options.progress = [&](std::size_t samples, std::size_t total) {
    EXPECT_EQ(total, 5000u);
    done.push_back(samples);
  };
  ASSERT_TRUE(RunMonteCarlo(plan, loop, start, {}, options).ok());
  ASSERT_EQ(done.size(), 10u);
  EXPECT_EQ(done.front(), 512u);  // 2 chunks
  EXPECT_EQ(done.back(), 5000u);
  EXPECT_TRUE(std::is_sorted(done.begin(), done.end()));
}

TEST(MonteCarlo, InitialRowHasTheDrawnSpread) {
  // Row 0's speed is v0 + 0.47 z: its sample mean and deviation are a known answer.
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {20000.0, 10.0, 1.0});
  ClosedLoop loop;
  InitialState start;
  start.v = 20.0;
  MonteCarloOptions options;
  options.samples = 20000;
  const MonteCarloResult r = RunMonteCarlo(plan, loop, start, {}, options);
  ASSERT_TRUE(r.ok()) << r.message;
  const double n = static_cast<double>(options.samples);
  EXPECT_NEAR(r.bands.v_mean[0], 20.0, kStandardErrors * 0.47 / std::sqrt(n));
  EXPECT_NEAR(r.bands.v_std[0], 0.47, kStandardErrors * 0.47 / std::sqrt(2.0 * n));
}

TEST(MonteCarlo, AllocatesNothingPerSample) {
  // The allocations of a run do not grow with the number of samples: none inside the loop.
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {20000.0, 500.0, 1.0});
  ClosedLoop loop;
  InitialState start;
  start.v = plan.vlim.front();
  MonteCarloOptions options;
  options.threads = 1;
  std::size_t counts[2];
  int c = 0;
  for (std::size_t samples : {64u, 1280u}) {
    options.samples = samples;
    const std::size_t before = testing::AllocationCount();
    const MonteCarloResult r = RunMonteCarlo(plan, loop, start, {}, options);
    counts[c++] = testing::AllocationCount() - before;
    ASSERT_TRUE(r.ok()) << r.message;
  }
  EXPECT_EQ(counts[0], counts[1]);
}

// MonteCarloRunFootprint says what the run builds for its threads: the threads it starts, and
// bytes that bound what the threads' state allocates. The heap a run asks for, in all, grows from
// 1 to 4 threads by the footprint's growth at most, and by no less than that growth less the
// footprint's one allowance, kMonteCarloThreadBytes a thread (the row sums' columns, the pool's
// vectors and the scratch are counted exactly); and the footprint is not more than the whole run
// allocates (it counts nothing the run does not build).
TEST(MonteCarlo, FootprintIsWhatTheThreadsAllocate) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {20000.0, 2000.0, 1.0});
  ClosedLoop loop;
  InitialState start;
  start.v = plan.vlim.front();
  MonteCarloOptions options;
  options.samples = 16 * kMonteCarloLanes;  // 4 chunks of 4 batches: work for 4 threads
  double footprint[5] = {}, allocated[5] = {};
  for (int threads : {1, 4}) {
    options.threads = threads;
    const MonteCarloFootprint f = MonteCarloRunFootprint(plan, options);
    EXPECT_EQ(f.threads, threads);
    EXPECT_EQ(f.row_sums, static_cast<std::size_t>(threads) + 3);
    const std::size_t before = testing::AllocatedBytes();
    const MonteCarloResult r = RunMonteCarlo(plan, loop, start, {}, options);
    allocated[threads] = static_cast<double>(testing::AllocatedBytes() - before);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.threads, f.threads);
    footprint[threads] = f.bytes;
    EXPECT_LE(f.bytes, allocated[threads]) << threads << " threads";
  }
  const double grown = allocated[4] - allocated[1];
  const double said = footprint[4] - footprint[1];
  EXPECT_LE(grown, said);
  EXPECT_GE(grown, said - 3 * internal::kMonteCarloThreadBytes);

  // No more threads than chunks; 0: one per core.
  options.samples = 2 * 4 * kMonteCarloLanes;
  options.threads = 5;
  EXPECT_EQ(MonteCarloRunFootprint(plan, options).threads, 2);
  const MonteCarloResult two = RunMonteCarlo(plan, loop, start, {}, options);
  ASSERT_TRUE(two.ok()) << two.message;
  EXPECT_EQ(two.threads, 2);
  options.threads = 0;
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  EXPECT_EQ(MonteCarloRunFootprint(plan, options).threads, std::min(cores, 2));
}

// ---- against the closed form on a constant slope -----------------------------------------------

// A loop at its equilibrium on a constant slope, perturbed by the slope only, is a stationary
// linear recursion to first order, Δx_{i+1} = A Δx_i + b Δθ_i with constant A, b (x = (v, I)).
// Its covariance tends to the solution of the discrete Lyapunov equation P = A P Aᵀ + σ_θ² b bᵀ,
// solved here in closed form, (I − A⊗A) vec P = σ_θ² vec(b bᵀ), with A and b by central
// differences of one Euler step of the model (independent of the autodiff in first_order.cc).
// The torque row τ_{i+1} = p_sat(x_i) r/v_{i+1} has σ² = g P gᵀ + h² σ_θ², g and h again by
// central differences.
struct Stationary {
  double v_std = 0.0;
  double tau_std = 0.0;
};

// One row of Function 1 from (v, I) on a slope θ: the next (v, I) and the next row's torque
// τ_{i+1} = p_sat(v, I) r / v_{i+1}, through the model's own functions.
Eigen::Vector2d FunctionOneRow(const ClosedLoop& loop, Saturation saturation, double v, double I,
                               double v_limit, double theta, double ds, double* tau) {
  const models::SpaceLoopState<double> y(v, I, 0.0);
  const models::DriverOutput<double> drive =
      models::EvaluateDriver(loop.driver, loop.model, saturation, v_limit - v, I);
  const models::SpaceLoopState<double> next = models::EulerStep(
      [&](double, const models::SpaceLoopState<double>& x) {
        return models::ClosedLoopSpaceDynamics(loop.truck, loop.driver, loop.model, saturation, x,
                                               v_limit, theta);
      },
      y, ds);
  *tau = drive.saturated_power * loop.truck.r_wheel / next(0);
  return Eigen::Vector2d(next(0), next(1));
}

Stationary StationarySpread(const ClosedLoop& loop, Saturation saturation, double v, double I,
                            double v_limit, double theta, double ds, double sigma_theta) {
  auto step = [&](double v0, double I0, double th, double* tau) {
    return FunctionOneRow(loop, saturation, v0, I0, v_limit, th, ds, tau);
  };
  // Steps: the model varies on ~0.3 m/s in v (the smooth saturation, 1/(a K_p)), ~2e5 W in I
  // (1/a; I in W for driver #2, 10 W of power for driver #1's I in m) and ~1 rad in θ; these steps
  // keep truncation (h/L)² and rounding ε|F|/h below 1e-7.
  const double power_per_I = loop.model == DriverModel::kModel1 ? loop.driver.Ki : 1.0;
  const double h[3] = {1e-4, 10.0 / power_per_I, 1e-5};
  Eigen::Matrix2d A;
  Eigen::Vector2d b;
  Eigen::Vector3d g;  // ∂τ/∂(v, I, θ)
  for (int j = 0; j < 3; ++j) {
    double tau_plus, tau_minus;
    const Eigen::Vector2d plus =
        step(v + (j == 0) * h[j], I + (j == 1) * h[j], theta + (j == 2) * h[j], &tau_plus);
    const Eigen::Vector2d minus =
        step(v - (j == 0) * h[j], I - (j == 1) * h[j], theta - (j == 2) * h[j], &tau_minus);
    const Eigen::Vector2d column = (plus - minus) / (2 * h[j]);
    if (j < 2)
      A.col(j) = column;
    else
      b = column;
    g(j) = (tau_plus - tau_minus) / (2 * h[j]);
  }
  Eigen::Matrix4d K = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c)
      K.block<2, 2>(2 * r, 2 * c) -= A(r, c) * A;  // A⊗A, vec column major
  }
  const Eigen::Matrix2d Q = sigma_theta * sigma_theta * b * b.transpose();
  const Eigen::Vector4d vec_p = K.partialPivLu().solve(Eigen::Map<const Eigen::Vector4d>(Q.data()));
  const Eigen::Matrix2d P = Eigen::Map<const Eigen::Matrix2d>(vec_p.data());
  EXPECT_LT((A * P * A.transpose() + Q - P).norm(), 1e-12 * P.norm()) << "Lyapunov solve";
  const Eigen::Vector2d gx = g.head<2>();
  return {std::sqrt(P(0, 0)), std::sqrt(gx.dot(P * gx) + g(2) * g(2) * sigma_theta * sigma_theta)};
}

struct SlopeCase {
  RoadPlan plan;
  InitialState start;  // the equilibrium of the loop on the slope
  double theta = 0.0;
};

SlopeCase ConstantSlope(const ClosedLoop& loop, Saturation saturation, double length) {
  const double vlim = 80.0 / 3.6;
  const double grade = 0.01;
  const Road road = testing::MakeRoad({{0.0, vlim, 0.0}, {2 * length, vlim, 2 * length * grade}});
  SlopeCase c;
  // The equilibrium: the thesis form run on the slope until it stops moving (its slowest rate is
  // ~2e-3 1/m, so 2·length = 40 km leaves e^-80 of the start).
  ThesisIntegratorOptions options;
  options.saturation = saturation;
  Prediction settle;
  InitialState start;
  start.v = vlim;
  EXPECT_TRUE(
      PredictThesisForm(MakeRoadPlan(road, {0.0, 2 * length, 1.0}), loop, start, &settle, options)
          .ok());
  c.start.v = settle.v.back();
  c.start.I = settle.I.back();
  c.plan = MakeRoadPlan(road, {0.0, length, 1.0});
  c.theta = std::atan(grade);
  return c;
}

UncertaintyDeviations SlopeOnly() {
  UncertaintyDeviations d;
  d.CdAf = d.C_roll = d.W = d.v = d.I = 0.0;
  return d;
}

TEST(FirstOrder, ReachesTheStationaryCovarianceOnAConstantSlope) {
  ClosedLoop loop;
  loop.model = DriverModel::kModel2;
  const SlopeCase c = ConstantSlope(loop, Saturation::kSmooth, 20000.0);
  const FirstOrderResult f = PropagateFirstOrder(c.plan, loop, c.start, SlopeOnly());
  ASSERT_TRUE(f.ok()) << f.message;
  const Stationary truth = StationarySpread(loop, Saturation::kSmooth, c.start.v, c.start.I,
                                            c.plan.vlim[0], c.theta, 1.0, 5e-4);
  // The differences' relative error (≤ 1e-7 in A) is amplified by 1/(1 − |λ|) ≈ 500 of the
  // slowest mode in P: 1e-4 relative bounds it.
  EXPECT_LT(Relative(f.bands.v_std.back(), truth.v_std), 1e-4)
      << f.bands.v_std.back() << " vs " << truth.v_std;
  EXPECT_LT(Relative(f.bands.tau_std.back(), truth.tau_std), 1e-4)
      << f.bands.tau_std.back() << " vs " << truth.tau_std;
  // The nominal stays at the equilibrium.
  EXPECT_NEAR(f.nominal.v.back(), c.start.v, 1e-9);
}

// The parameter states of (5.11): at the equilibrium a constant offset Δp of C_roll, CdAf or W
// moves the state to Δx = (I − A)⁻¹ a_p Δp (the static gain of the linear recursion
// Δx_{i+1} = A Δx_i + a_p Δp), so with independent parameters σ_v² = Σ_p (G_p)_v² σ_p² and
// σ_τ² = Σ_p (g_x·G_p + g_p)² σ_p², G_p = (I − A)⁻¹ a_p; A, a_p, g by central differences of one
// row of Function 1 (the model is linear in C_roll and CdAf and quadratic in W, so the central
// differences in the parameters are exact to rounding). Only the parameters are perturbed.
TEST(FirstOrder, ParameterSpreadReachesTheStaticGain) {
  ClosedLoop loop;
  loop.model = DriverModel::kModel2;
  const SlopeCase c = ConstantSlope(loop, Saturation::kSmooth, 20000.0);
  UncertaintyDeviations parameters;
  parameters.v = parameters.I = parameters.theta = 0.0;
  const FirstOrderResult f = PropagateFirstOrder(c.plan, loop, c.start, parameters);
  ASSERT_TRUE(f.ok()) << f.message;

  const double vlim = c.plan.vlim[0];
  auto row = [&](const ClosedLoop& l, double v, double I, double* tau) {
    return FunctionOneRow(l, Saturation::kSmooth, v, I, vlim, c.theta, 1.0, tau);
  };
  // As StationarySpread: steps in v and I that keep truncation and rounding below 1e-7.
  const double h_state[2] = {1e-4, 10.0};
  Eigen::Matrix2d A;
  Eigen::Vector2d g_x;
  for (int j = 0; j < 2; ++j) {
    double tau_plus, tau_minus;
    const Eigen::Vector2d plus =
        row(loop, c.start.v + (j == 0) * h_state[j], c.start.I + (j == 1) * h_state[j], &tau_plus);
    const Eigen::Vector2d minus =
        row(loop, c.start.v - (j == 0) * h_state[j], c.start.I - (j == 1) * h_state[j], &tau_minus);
    A.col(j) = (plus - minus) / (2 * h_state[j]);
    g_x(j) = (tau_plus - tau_minus) / (2 * h_state[j]);
  }
  double v_variance = 0.0, tau_variance = 0.0;
  struct Parameter {
    double models::TruckParams::*field;
    double sigma, step;
  };
  for (const Parameter& p : {Parameter{&models::TruckParams::C_roll, parameters.C_roll, 1e-6},
                             Parameter{&models::TruckParams::CdAf, parameters.CdAf, 1e-4},
                             Parameter{&models::TruckParams::W, parameters.W, 1e-3}}) {
    ClosedLoop plus = loop, minus = loop;
    plus.truck.*p.field += p.step;
    minus.truck.*p.field -= p.step;
    double tau_plus, tau_minus;
    const Eigen::Vector2d a_p = (row(plus, c.start.v, c.start.I, &tau_plus) -
                                 row(minus, c.start.v, c.start.I, &tau_minus)) /
                                (2 * p.step);
    const double g_p = (tau_plus - tau_minus) / (2 * p.step);
    const Eigen::Vector2d G = (Eigen::Matrix2d::Identity() - A).partialPivLu().solve(a_p);
    v_variance += G(0) * G(0) * p.sigma * p.sigma;
    const double tau_gain = g_x.dot(G) + g_p;
    tau_variance += tau_gain * tau_gain * p.sigma * p.sigma;
  }
  // (I − A)⁻¹ amplifies the differences' 1e-7 by 1/(1 − |λ|) ≈ 500: 1e-4 relative.
  EXPECT_LT(Relative(f.bands.v_std.back(), std::sqrt(v_variance)), 1e-4)
      << f.bands.v_std.back() << " vs " << std::sqrt(v_variance);
  EXPECT_LT(Relative(f.bands.tau_std.back(), std::sqrt(tau_variance)), 1e-4)
      << f.bands.tau_std.back() << " vs " << std::sqrt(tau_variance);
}

TEST(MonteCarlo, MatchesTheStationaryCovarianceOnAConstantSlope) {
  // Hard saturation, unsaturated at the equilibrium: the loop is smooth there and the slope's
  // spread (5e-4 rad) is small enough for first order (its nonlinearity is O(σ_θ²)). The sample
  // deviations of the final row agree with the closed form within kStandardErrors.
  ClosedLoop loop;
  const SlopeCase c = ConstantSlope(loop, Saturation::kHard, 20000.0);
  MonteCarloOptions options;
  options.samples = 4000;
  const MonteCarloResult r = RunMonteCarlo(c.plan, loop, c.start, SlopeOnly(), options);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.saturated_fraction.back(), 0.0);
  const Stationary truth = StationarySpread(loop, Saturation::kHard, c.start.v, c.start.I,
                                            c.plan.vlim[0], c.theta, 1.0, 5e-4);
  const double n = static_cast<double>(options.samples);
  const DistributionSummary v = Summarize(r.final_v);
  const DistributionSummary tau = Summarize(r.final_tau);
  EXPECT_LT(Relative(v.std, truth.v_std), kStandardErrors / std::sqrt(2 * n))
      << v.std << " vs " << truth.v_std;
  EXPECT_LT(Relative(tau.std, truth.tau_std), kStandardErrors / std::sqrt(2 * n))
      << tau.std << " vs " << truth.tau_std;
  EXPECT_NEAR(v.mean, c.start.v, kStandardErrors * truth.v_std / std::sqrt(n));
  // Final values of a linear recursion driven by normal noise are normal.
  EXPECT_GT(v.jarque_bera_p, 1e-3);
  EXPECT_GT(tau.jarque_bera_p, 1e-3);
}

TEST(FirstOrder, NominalIsTheThesisFormWithTheSmoothSaturation) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {10000.0, 3000.0, 1.0});
  ClosedLoop loop;
  loop.model = DriverModel::kModel2;
  InitialState start;
  start.v = plan.vlim.front() - 2.0;
  start.I = IntegratorFromPower(loop, 1e5, 2.0);
  const FirstOrderResult f = PropagateFirstOrder(plan, loop, start);
  ASSERT_TRUE(f.ok()) << f.message;
  ThesisIntegratorOptions options;
  options.saturation = Saturation::kSmooth;
  Prediction p;
  ASSERT_TRUE(PredictThesisForm(plan, loop, start, &p, options).ok());
  ASSERT_EQ(f.nominal.rows(), p.rows());
  for (std::size_t i = 0; i < p.rows(); ++i) {
    // The Jet's scalar parts round a division as a·(1/b): 1e-12 relative.
    ASSERT_NEAR(f.nominal.v[i], p.v[i], 1e-12 * p.v[i]) << "row " << i;
    ASSERT_NEAR(f.nominal.tau[i], p.tau[i], 1e-9 * (std::abs(p.tau[i]) + 1.0)) << "row " << i;
  }
  EXPECT_EQ(f.bands.v_std[0], 0.47);
}

// ---- the two methods on the default road -----------------------------------------------------

// Rows count as unsaturated where no Monte Carlo sample has |p| ≥ p_max at that row or within the
// kSettling metres before it: after the loop leaves the limit its transient decays at the loop's
// rate ρ ≈ 0.02–0.03 1/m, so 300 m (6–10 e-folds) leaves less than 1 % of it, while each sample
// leaves the limit at its own position, a spread the linearization about the nominal cannot see.
constexpr double kSettling = 300.0;  // [m]
// The bound on |σ_linear/σ_MC − 1| where unsaturated. The Monte Carlo's own standard
// error of σ is 1/√(2·2000) = 1.6 %; the rest is what first order leaves out (products of the
// perturbations, e.g. CdAf's 27 % spread times the wind's in ½ CdAf ρ (v − W)², a few per cent).
constexpr double kLinearTolerance = 0.10;

TEST(Uncertainty, FirstOrderMatchesMonteCarloWhereUnsaturated) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {0.0, 65000.0, 1.0});
  ClosedLoop loop;
  loop.model = DriverModel::kModel2;
  InitialState start;
  start.v = plan.vlim.front();
  start.I = IntegratorFromPower(loop, 6e4, 0.0);
  MonteCarloOptions options;
  options.samples = 2000;
  options.saturation = Saturation::kSmooth;  // the model of the linearization
  const MonteCarloResult mc = RunMonteCarlo(plan, loop, start, {}, options);
  ASSERT_TRUE(mc.ok()) << mc.message;
  const FirstOrderResult linear = PropagateFirstOrder(plan, loop, start);
  ASSERT_TRUE(linear.ok()) << linear.message;
  ASSERT_EQ(linear.bands.rows(), mc.bands.rows());

  const std::size_t rows = plan.s.size();
  const auto settling = static_cast<std::size_t>(kSettling / plan.ds);
  std::size_t unsaturated = 0, since_saturated = rows;
  double worst_v = 0.0, worst_tau = 0.0, worst_saturated_v = 0.0, worst_saturated_tau = 0.0;
  for (std::size_t i = 0; i < rows; ++i) {
    since_saturated = mc.saturated_fraction[i] > 0.0 ? 0 : since_saturated + 1;
    const double v = std::abs(linear.bands.v_std[i] / mc.bands.v_std[i] - 1.0);
    const double tau = std::abs(linear.bands.tau_std[i] / mc.bands.tau_std[i] - 1.0);
    if (since_saturated > settling) {
      ++unsaturated;
      worst_v = std::max(worst_v, v);
      worst_tau = std::max(worst_tau, tau);
      EXPECT_LT(v, kLinearTolerance) << "speed σ at s = " << plan.s[i] << " m";
      EXPECT_LT(tau, kLinearTolerance) << "torque σ at s = " << plan.s[i] << " m";
      if (v >= kLinearTolerance || tau >= kLinearTolerance) break;
    } else {
      worst_saturated_v = std::max(worst_saturated_v, v);
      worst_saturated_tau = std::max(worst_saturated_tau, tau);
    }
  }
  // Most of the road is unsaturated, so the check covers it (70 % of the rows).
  EXPECT_GT(unsaturated, rows * 7 / 10);
  std::printf(
      "unsaturated rows %zu of %zu: worst |σ_linear/σ_MC − 1| v %.3f, τ %.3f; at or "
      "after the limit: v %.3f, τ %.3f\n",
      unsaturated, rows, worst_v, worst_tau, worst_saturated_v, worst_saturated_tau);
}

}  // namespace
}  // namespace longhaul::prediction
