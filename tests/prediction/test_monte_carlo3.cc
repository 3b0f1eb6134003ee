// The Monte Carlo of closed loop #3 (prediction/monte_carlo3.h): every sample is the driver #3
// prediction under that sample's perturbations (SampleDriver3Loop, SamplePlan), the result is the
// same to the bit for 1 and 2 threads, its mean final speed agrees with an independent
// large-sample run within the standard error, and the sample loop allocates nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "formats/powertrain_file.h"
#include "prediction/monte_carlo3.h"
#include "tests/prediction/prediction_testing.h"
#include "tests/support/allocation_counter.h"

namespace longhaul::prediction {
namespace {

Driver3Loop VectoLoop() {
  const PlantTruck truck =
      ReadPlantTruck(std::string(LONGHAUL_SOURCE_DIR) + "/data/trucks/vecto-40t-reference.json");
  Driver3Loop loop;
  loop.truck = truck.truck.params;
  loop.has_powertrain = true;
  loop.powertrain = truck.powertrain.params;
  loop.shift = ShiftRulesOf(truck.powertrain.shift);
  return loop;
}

// A 1.2 km stretch with a 4 % climb (downshifts) and a drop of the limit (the preview).
RoadPlan Stretch() {
  return MakeRoadPlan(
      testing::MakeRoad({{0, 22, 0}, {300, 22, 0}, {800, 22, 20}, {1100, 18, 20}, {1600, 18, 20}}),
      {0.0, 1200.0, 1.0});
}

const InitialState kStart{21.0, 8e4, 0.0};

TEST(MonteCarloDriver3, EachSampleIsADriver3Prediction) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = Stretch();
  MonteCarloOptions options;
  options.samples = 130;  // three chunks, the last one short
  options.seed = 7;
  options.threads = 1;
  const MonteCarloResult r = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.final_v.size(), options.samples);
  Driver3Loop sample_loop;
  InitialState sample_start;
  RoadPlan sample_plan;
  Prediction out;
  Driver3Trace trace;
  std::vector<double> sum_v(plan.s.size(), 0.0);
  std::size_t shifts_min = 1000, shifts_max = 0;
  for (std::size_t k = 0; k < options.samples; ++k) {
    SampleDriver3Loop(loop, kStart, {}, options.seed, k, &sample_loop, &sample_start);
    SamplePlan(plan, {}, options.seed, k, &sample_plan);
    Driver3Integrator integrator;
    ASSERT_TRUE(integrator.Predict(sample_plan, sample_loop, sample_start, &out, &trace).ok());
    // The same code on the same numbers: the same bits.
    EXPECT_EQ(r.final_v[k], out.v.back()) << "sample " << k;
    EXPECT_EQ(r.final_tau[k], out.tau.back()) << "sample " << k;
    for (std::size_t i = 0; i < out.rows(); ++i) sum_v[i] += out.v[i] - r.nominal.v[i];
    shifts_min = std::min(shifts_min, trace.shifts);
    shifts_max = std::max(shifts_max, trace.shifts);
  }
  EXPECT_GT(shifts_max, 0u) << "the climb should make the samples shift";
  // The bands: the same sums in another grouping (chunks of 64): 130 additions of deviations of
  // at most a few m/s, each rounded to 1 ulp of 25 m/s, so 1e-12 m/s bounds the difference.
  for (std::size_t i = 0; i < plan.s.size(); i += 97) {
    EXPECT_NEAR(r.bands.v_mean[i], r.nominal.v[i] + sum_v[i] / options.samples, 1e-12) << i;
  }
  // The spread is there: σ_v0 = 0.47 m/s at the start.
  EXPECT_NEAR(r.bands.v_std[0], 0.47, 0.47 * 4.0 / std::sqrt(2.0 * options.samples));
}

TEST(MonteCarloDriver3, SameBytesForOneAndTwoThreads) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = Stretch();
  MonteCarloOptions options;
  options.samples = 200;
  options.seed = 3;
  options.threads = 1;
  const MonteCarloResult one = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
  options.threads = 2;
  const MonteCarloResult two = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
  ASSERT_TRUE(one.ok() && two.ok());
  EXPECT_EQ(two.threads, 2);
  const auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
  };
  EXPECT_TRUE(same(one.final_v, two.final_v));
  EXPECT_TRUE(same(one.final_tau, two.final_tau));
  EXPECT_TRUE(same(one.bands.v_mean, two.bands.v_mean));
  EXPECT_TRUE(same(one.bands.v_std, two.bands.v_std));
  EXPECT_TRUE(same(one.bands.tau_mean, two.bands.tau_mean));
  EXPECT_TRUE(same(one.bands.tau_std, two.bands.tau_std));
  EXPECT_TRUE(same(one.saturated_fraction, two.saturated_fraction));
}

// The mean final speed of 600 samples (seed 1) against 6000 independent ones (seed 2): their
// difference is normal with σ = √(s₁²/n₁ + s₂²/n₂); 4σ fails by chance once in 16 000.
TEST(MonteCarloDriver3, MeanFinalSpeedAgreesWithALargeSample) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = Stretch();
  MonteCarloOptions options;
  options.samples = 600;
  options.seed = 1;
  options.threads = 2;
  const MonteCarloResult small = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
  options.samples = 6000;
  options.seed = 2;
  const MonteCarloResult large = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
  ASSERT_TRUE(small.ok() && large.ok());
  const DistributionSummary a = Summarize(small.final_v);
  const DistributionSummary b = Summarize(large.final_v);
  ASSERT_GT(a.std, 0.0);
  const double standard_error = std::sqrt(a.std * a.std / 600.0 + b.std * b.std / 6000.0);
  EXPECT_LE(std::abs(a.mean - b.mean), 4.0 * standard_error)
      << a.mean << " vs " << b.mean << ", σ " << standard_error;
  // The bands' last row is the same mean.
  EXPECT_NEAR(large.bands.v_mean.back(), b.mean, 1e-9 * b.mean);
}

// Nothing is allocated per sample: 64 and 640 samples make the same number of allocations.
TEST(MonteCarloDriver3, TheSampleLoopAllocatesNothing) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = Stretch();
  MonteCarloOptions options;
  options.threads = 1;
  const auto allocations = [&](std::size_t samples) {
    options.samples = samples;
    const std::size_t before = testing::AllocationCount();
    const MonteCarloResult r = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
    EXPECT_TRUE(r.ok());
    return testing::AllocationCount() - before;
  };
  EXPECT_EQ(allocations(64), allocations(640));
}

// MonteCarloDriver3Footprint bounds what the workers allocate: the heap a run asks for, in all,
// grows from 1 to 4 threads by the footprint's growth at most, and by at least 98 % of it. What
// the footprint allows for beyond the workers' exact columns, tables and row sums (each thread's
// 512 bytes of bookkeeping, 256 for a failure message, the set-speed drops' bound of 4 entries a
// segment) is under 1.2 kB a worker here, against the worker's 18 columns of 1201 rows (173 kB):
// 0.7 %.
TEST(MonteCarloDriver3, FootprintBoundsWhatTheWorkersAllocate) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = Stretch();
  MonteCarloOptions options;
  options.samples = 4 * kMonteCarlo3ChunkSamples;  // work for 4 threads
  double footprint[5] = {}, allocated[5] = {};
  for (int threads : {1, 4}) {
    options.threads = threads;
    const MonteCarloFootprint f = MonteCarloDriver3Footprint(plan, loop, options);
    EXPECT_EQ(f.threads, threads);
    EXPECT_EQ(f.row_sums, static_cast<std::size_t>(threads) + 1);
    const std::size_t before = testing::AllocatedBytes();
    const MonteCarloResult r = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
    allocated[threads] = static_cast<double>(testing::AllocatedBytes() - before);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.threads, f.threads);
    footprint[threads] = f.bytes;
  }
  const double grown = allocated[4] - allocated[1];
  const double said = footprint[4] - footprint[1];
  EXPECT_LE(grown, said);
  EXPECT_GE(grown, 0.98 * said);
  options.threads = 9;  // no more threads than chunks
  EXPECT_EQ(MonteCarloDriver3Footprint(plan, loop, options).threads, 4);
}

// On the flat from 21 m/s towards a 22 m/s limit the nominal's lowest speed is its start; a floor
// 0.5 m/s under it passes the nominal, and the samples whose v0 is drawn ~1σ low (σ_v0 = 0.47
// m/s; 14 % of them) start below it: the run reports the first such sample, as a status.
TEST(MonteCarloDriver3, ASampleBelowTheFloorIsAReportedStatus) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan =
      MakeRoadPlan(testing::MakeRoad({{0, 22, 0}, {2000, 22, 0}}), {0.0, 500.0, 1.0});
  MonteCarloOptions options;
  options.samples = 64;
  options.speed_floor = kStart.v - 0.5;
  const MonteCarloResult r = RunMonteCarloDriver3(plan, loop, kStart, 0, {}, options);
  EXPECT_EQ(r.status, UncertaintyStatus::kSpeedBelowFloor);
  EXPECT_NE(r.message.find("sample "), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("below the floor"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace longhaul::prediction
