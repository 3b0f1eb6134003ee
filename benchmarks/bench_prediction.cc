// The model integrators of the prediction (Section 6.6.1): the thesis form (Function 1, forward
// Euler at ds = 1 m, closed loop #1; the thesis measured 63.4 µs for 3 km on an i7 3.5 GHz) is
// the baseline; the fast form (RK4 on the road's pieces, prediction/fast_integrator.h) writes the
// same rows (BM_PredictFast) or only its own steps (BM_PredictFastSteps). Road: the default road
// (data/roads/default.csv), from 10 km for the 3 km horizon and from 0 for 65 km (cut at its
// end, 64 km), Fig. 6.20 gains, starting 3 m/s below the limit at 60 kW (a saturation and a
// sliding stretch follow). After timing, each benchmark checks that the run succeeded and
// reports its error against the thesis form at ds = 0.01 m (counters v_err, tau_err: max abs),
// so a faster run is also shown to be as accurate.
//
//   build/benchmarks/bench_prediction --benchmark_repetitions=5 \
//       --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "formats/powertrain_file.h"
#include "prediction/driver3_integrator.h"
#include "prediction/fast_integrator.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"
#include "problems/default_road.h"

namespace {

using longhaul::prediction::ClosedLoop;
using longhaul::prediction::FastIntegrator;
using longhaul::prediction::FastIntegratorOptions;
using longhaul::prediction::FastOutput;
using longhaul::prediction::InitialState;
using longhaul::prediction::Prediction;
using longhaul::prediction::RoadPlan;

struct Scenario {
  RoadPlan plan;       // ds = 1 m
  RoadPlan fine_plan;  // ds = 0.01 m, for the reference
  ClosedLoop loop;
  InitialState start;
  Prediction reference;
};

const Scenario& GetScenario(int horizon) {
  static std::map<int, Scenario> scenarios;
  auto found = scenarios.find(horizon);
  if (found != scenarios.end()) return found->second;
  static const longhaul::Road road = longhaul::DefaultRoad();
  Scenario& s = scenarios[horizon];
  const double s0 = horizon <= 3000 ? 10000.0 : 0.0;
  s.plan = longhaul::prediction::MakeRoadPlan(road, {s0, static_cast<double>(horizon), 1.0});
  s.fine_plan = longhaul::prediction::MakeRoadPlan(road, {s0, static_cast<double>(horizon), 0.01});
  s.start.v = s.plan.vlim.front() - 3.0;
  s.start.I = longhaul::prediction::IntegratorFromPower(s.loop, 6e4, 3.0);
  longhaul::prediction::PredictThesisForm(s.fine_plan, s.loop, s.start, &s.reference);
  return s;
}

// Max abs deviation from the reference, at the rows of `out` (interpolated linearly in the
// 0.01 m reference, whose own error is ~1e-4 m/s and well below those reported).
void ReportAccuracy(benchmark::State& state, const Scenario& s, const Prediction& out) {
  double v_err = 0.0, tau_err = 0.0;
  const Prediction& r = s.reference;
  for (std::size_t i = 0; i < out.rows(); ++i) {
    const double x = (out.s[i] - r.s.front()) / 0.01;
    std::size_t k = static_cast<std::size_t>(std::floor(x));
    if (k + 1 >= r.rows()) k = r.rows() - 2;
    const double w = std::clamp(x - static_cast<double>(k), 0.0, 1.0);
    v_err = std::max(v_err, std::abs(out.v[i] - (r.v[k] * (1 - w) + r.v[k + 1] * w)));
    tau_err = std::max(tau_err, std::abs(out.tau[i] - (r.tau[k] * (1 - w) + r.tau[k + 1] * w)));
  }
  state.counters["v_err"] = v_err;
  state.counters["tau_err"] = tau_err;
  state.counters["rows"] = static_cast<double>(out.rows());
  state.counters["steps"] = static_cast<double>(out.summary.steps);
}

void BM_PredictThesis(benchmark::State& state) {
  const Scenario& s = GetScenario(static_cast<int>(state.range(0)));
  Prediction out;
  for (auto _ : state) {
    longhaul::prediction::PredictThesisForm(s.plan, s.loop, s.start, &out);
    benchmark::DoNotOptimize(out.v.data());
    benchmark::ClobberMemory();
  }
  if (!out.summary.ok() || out.rows() != s.plan.s.size()) {
    state.SkipWithError("the thesis-form prediction failed");
    return;
  }
  ReportAccuracy(state, s, out);
}

void Fast(benchmark::State& state, FastOutput output) {
  const Scenario& s = GetScenario(static_cast<int>(state.range(0)));
  FastIntegratorOptions options;
  options.output = output;
  FastIntegrator fast(options);
  Prediction out;
  for (auto _ : state) {
    fast.Predict(s.plan, s.loop, s.start, &out);
    benchmark::DoNotOptimize(out.v.data());
    benchmark::ClobberMemory();
  }
  const bool rows_ok = output == FastOutput::kSteps ? out.s.back() == s.plan.s.back()
                                                    : out.rows() == s.plan.s.size();
  if (!out.summary.ok() || !rows_ok) {
    state.SkipWithError("the fast prediction failed");
    return;
  }
  ReportAccuracy(state, s, out);
}

void BM_PredictFast(benchmark::State& state) { Fast(state, FastOutput::kGrid); }
void BM_PredictFastSteps(benchmark::State& state) { Fast(state, FastOutput::kSteps); }

// Closed loop #3 (prediction/driver3_integrator.h) on the same plan and start, thesis form at
// ds = 1 m, with the default VECTO 40 t powertrain, its shift strategy and the preview: the
// richer model's cost against BM_PredictThesis (the bound: at most 3x at 3 km).
void BM_PredictDriver3(benchmark::State& state) {
  const Scenario& s = GetScenario(static_cast<int>(state.range(0)));
  const longhaul::Powertrain powertrain = longhaul::DefaultPowertrain();
  longhaul::prediction::Driver3Loop loop;
  loop.truck = s.loop.truck;
  loop.has_powertrain = true;
  loop.powertrain = powertrain.params;
  loop.shift = longhaul::ShiftRulesOf(powertrain.shift);
  InitialState start = s.start;
  start.I = longhaul::prediction::Driver3IntegratorFromPower(loop.driver, 6e4, 3.0);
  longhaul::prediction::Driver3Integrator integrator;
  longhaul::prediction::Driver3Trace trace;
  Prediction out;
  for (auto _ : state) {
    integrator.Predict(s.plan, loop, start, &out, &trace);
    benchmark::DoNotOptimize(out.v.data());
    benchmark::ClobberMemory();
  }
  if (!out.summary.ok() || out.rows() != s.plan.s.size()) {
    state.SkipWithError("the closed loop #3 prediction failed");
    return;
  }
  state.counters["rows"] = static_cast<double>(out.rows());
  state.counters["shifts"] = static_cast<double>(trace.shifts);
}

// The same closed loop #3 on the same plan but with a stop of 30 s in the middle of the horizon
// (the default road's point at 11.5 km made a stop; StopRule::kThrough): braking to rest, the
// stand, the launch through the gears and the time-domain segments around it. The bound:
// at most 1.2x BM_PredictDriver3 at 3 km.
void BM_PredictDriver3Stop(benchmark::State& state) {
  const int horizon = static_cast<int>(state.range(0));
  longhaul::Road road = longhaul::DefaultRoad();
  const double s0 = horizon <= 3000 ? 10000.0 : 0.0;
  const double stop_at = s0 + 0.5 * horizon;
  const auto point = static_cast<std::size_t>(
      std::lower_bound(road.s.begin(), road.s.end(), stop_at) - road.s.begin());
  road.vlim[point] = 0.0;
  road.stop[point] = 30.0;
  longhaul::prediction::RoadPlanOptions options{s0, static_cast<double>(horizon), 1.0};
  options.stops = longhaul::prediction::StopRule::kThrough;
  const RoadPlan plan = longhaul::prediction::MakeRoadPlan(road, options);
  const longhaul::Powertrain powertrain = longhaul::DefaultPowertrain();
  longhaul::prediction::Driver3Loop loop;
  loop.truck = ClosedLoop{}.truck;
  loop.has_powertrain = true;
  loop.powertrain = powertrain.params;
  loop.shift = longhaul::ShiftRulesOf(powertrain.shift);
  InitialState start;
  start.v = plan.vlim.front() - 3.0;
  start.I = longhaul::prediction::Driver3IntegratorFromPower(loop.driver, 6e4, 3.0);
  longhaul::prediction::Driver3Integrator integrator;
  longhaul::prediction::Driver3Trace trace;
  Prediction out;
  for (auto _ : state) {
    integrator.Predict(plan, loop, start, &out, &trace);
    benchmark::DoNotOptimize(out.v.data());
    benchmark::ClobberMemory();
  }
  if (!out.summary.ok() || out.rows() != plan.s.size() || integrator.stops().size() != 1) {
    state.SkipWithError("the closed loop #3 prediction through the stop failed");
    return;
  }
  state.counters["rows"] = static_cast<double>(out.rows());
  state.counters["shifts"] = static_cast<double>(trace.shifts);
  state.counters["time_steps"] = static_cast<double>(integrator.time_steps());
}

BENCHMARK(BM_PredictThesis)->Arg(3000)->Arg(65000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PredictFast)->Arg(3000)->Arg(65000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PredictFastSteps)->Arg(3000)->Arg(65000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PredictDriver3)->Arg(3000)->Arg(65000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PredictDriver3Stop)->Arg(3000)->Arg(65000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
