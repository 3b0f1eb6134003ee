// The uncertainty of the prediction (Section 5.4, prediction/uncertainty.h). Scenario: closed
// loop #2 with the Fig. 6.20 gains on the default road from its start, 65 km (cut at the road's
// end, 64 km: 64 000 steps of 1 m), v0 = the limit, 60 kW, Table 5.1 perturbations, seed 1.
//
//   BM_MonteCarloScalarLoop/1000/65000  the baseline: the scalar thesis predictor called in a
//                                       loop, one sample after another (SampleClosedLoop,
//                                       SamplePlan, PredictThesisForm), row sums as the MC's
//   BM_MonteCarlo/1000/65000            the batched Monte Carlo (64 lanes, every core), hard
//                                       saturation as Function 1; the same samples
//   BM_MonteCarloOneThread/256/65000    the batched Monte Carlo on one thread, 8 batches: the
//                                       configuration for callgrind's instruction counts
//                                       (docs/benchmarks.md), which are independent of the load
//   BM_MonteCarloSmooth/1000/65000      the same with the smooth saturation (4.17), the model of
//                                       the first-order propagation (its atan is scalar)
//   BM_FirstOrder/65000                 (5.10)–(5.18), smooth saturation
//
// Wall time (UseRealTime: the Monte Carlo runs on several threads). After timing, each checks its
// result: the baseline's final speeds equal the Monte Carlo's samples to 1e-9 (the same draws),
// so the ratio compares equal work; counters give the final σ of v and τ and the sample-steps
// per second.
//
//   build/benchmarks/bench_uncertainty --benchmark_repetitions=5 \
//       --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"
#include "prediction/uncertainty.h"
#include "problems/default_road.h"

namespace {

using namespace longhaul::prediction;

struct Scenario {
  RoadPlan plan;
  ClosedLoop loop;
  InitialState start;
};

const Scenario& GetScenario(double horizon) {
  static Scenario s = [horizon] {
    Scenario c;
    c.plan = MakeRoadPlan(longhaul::DefaultRoad(), {0.0, horizon, 1.0});
    c.loop.model = longhaul::models::DriverModel::kModel2;
    c.start.v = c.plan.vlim.front();
    c.start.I = IntegratorFromPower(c.loop, 6e4, 0.0);
    return c;
  }();
  return s;
}

// The version of the batch integrator that the dispatch picks here, in the context beside
// machine_context.cc's (docs/benchmarks.md quotes it with every table).
const bool kIsaRegistered = [] {
  benchmark::AddCustomContext("monte_carlo_isa", MonteCarloInstructionSet());
  return true;
}();

void Report(benchmark::State& state, const std::vector<double>& v, const std::vector<double>& tau,
            std::size_t steps) {
  state.counters["v_std"] = Summarize(v).std;
  state.counters["tau_std"] = Summarize(tau).std;
  state.counters["sample_steps"] = benchmark::Counter(
      static_cast<double>(v.size() * steps), benchmark::Counter::kIsIterationInvariantRate);
}

void MonteCarlo(benchmark::State& state, longhaul::models::Saturation saturation, int threads = 0) {
  const Scenario& s = GetScenario(static_cast<double>(state.range(1)));
  MonteCarloOptions options;
  options.samples = static_cast<std::size_t>(state.range(0));
  options.saturation = saturation;
  options.threads = threads;
  MonteCarloResult result;
  for (auto _ : state) {
    result = RunMonteCarlo(s.plan, s.loop, s.start, {}, options);
    benchmark::DoNotOptimize(result.bands.v_std.data());
  }
  if (!result.ok()) {
    state.SkipWithError(result.message.c_str());
    return;
  }
  state.counters["threads"] = result.threads;
  Report(state, result.final_v, result.final_tau, s.plan.steps());
}

void BM_MonteCarlo(benchmark::State& state) {
  MonteCarlo(state, longhaul::models::Saturation::kHard);
}
void BM_MonteCarloOneThread(benchmark::State& state) {
  MonteCarlo(state, longhaul::models::Saturation::kHard, 1);
}
void BM_MonteCarloSmooth(benchmark::State& state) {
  MonteCarlo(state, longhaul::models::Saturation::kSmooth);
}

void BM_MonteCarloScalarLoop(benchmark::State& state) {
  const Scenario& s = GetScenario(static_cast<double>(state.range(1)));
  const std::size_t samples = static_cast<std::size_t>(state.range(0));
  const std::uint64_t seed = MonteCarloOptions{}.seed;
  const std::size_t rows = s.plan.s.size();
  Prediction nominal;
  PredictThesisForm(s.plan, s.loop, s.start, &nominal);
  std::vector<double> sum_v(rows), sum_v2(rows), sum_tau(rows), sum_tau2(rows);
  std::vector<double> final_v(samples), final_tau(samples);
  RoadPlan plan;
  Prediction p;
  bool ok = true;
  for (auto _ : state) {
    std::fill(sum_v.begin(), sum_v.end(), 0.0);
    std::fill(sum_v2.begin(), sum_v2.end(), 0.0);
    std::fill(sum_tau.begin(), sum_tau.end(), 0.0);
    std::fill(sum_tau2.begin(), sum_tau2.end(), 0.0);
    for (std::size_t k = 0; k < samples; ++k) {
      ClosedLoop loop;
      InitialState start;
      SampleClosedLoop(s.loop, s.start, {}, seed, k, &loop, &start);
      SamplePlan(s.plan, {}, seed, k, &plan);
      ok = PredictThesisForm(plan, loop, start, &p).ok() && ok;
      for (std::size_t i = 0; i < p.rows(); ++i) {
        const double dv = p.v[i] - nominal.v[i];
        const double dtau = p.tau[i] - nominal.tau[i];
        sum_v[i] += dv;
        sum_v2[i] += dv * dv;
        sum_tau[i] += dtau;
        sum_tau2[i] += dtau * dtau;
      }
      final_v[k] = p.v.back();
      final_tau[k] = p.tau.back();
    }
    benchmark::DoNotOptimize(sum_v2.data());
  }
  if (!ok) {
    state.SkipWithError("a sample of the scalar loop failed");
    return;
  }
  // The same samples as the batched Monte Carlo (one thread suffices for the check).
  MonteCarloOptions options;
  options.samples = samples;
  const MonteCarloResult mc = RunMonteCarlo(s.plan, s.loop, s.start, {}, options);
  for (std::size_t k = 0; k < samples; ++k) {
    if (!mc.ok() || std::abs(mc.final_v[k] - final_v[k]) > 1e-9 * final_v[k]) {
      state.SkipWithError("the scalar loop and the Monte Carlo disagree");
      return;
    }
  }
  Report(state, final_v, final_tau, s.plan.steps());
}

void BM_FirstOrder(benchmark::State& state) {
  const Scenario& s = GetScenario(static_cast<double>(state.range(0)));
  FirstOrderResult result;
  for (auto _ : state) {
    PropagateFirstOrder(s.plan, s.loop, s.start, {}, {}, &result);
    benchmark::DoNotOptimize(result.bands.v_std.data());
  }
  if (!result.ok()) {
    state.SkipWithError(result.message.c_str());
    return;
  }
  state.counters["v_std"] = result.bands.v_std.back();
  state.counters["tau_std"] = result.bands.tau_std.back();
}

BENCHMARK(BM_MonteCarloScalarLoop)
    ->Args({1000, 65000})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_MonteCarlo)
    ->Args({1000, 65000})
    ->Args({10000, 65000})  // the thesis's sample count and `uncertainty`'s default
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_MonteCarloOneThread)->Args({256, 65000})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MonteCarloSmooth)->Args({1000, 65000})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FirstOrder)->Arg(65000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
