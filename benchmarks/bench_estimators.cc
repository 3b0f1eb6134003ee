// The baseline estimators' cost beside the MHE's: one EKF step (predict with autodiff Jacobians,
// Joseph update) against one RTI step of the MHE (N = 70, Riccati KKT), the baseline in the same
// binary; one UKF and one RLS run over a 600 s log; and the batch MAP estimate of a whole 600 s
// log (6001 samples, one window solved to convergence).
//
//   build/benchmarks/bench_estimators --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
//
// Realistic state: a rich constructed log with Table 6.3 noise, all three parameters estimated.
#include <benchmark/benchmark.h>

#include "estimation/baseline_estimators.h"
#include "estimation/sqp.h"
#include "problems/constructed.h"

namespace {

using namespace longhaul;

const std::vector<TruckParameter> kAll = {TruckParameter::kRollingResistance,
                                          TruckParameter::kDragArea, TruckParameter::kWind};

ParameterVector Initial() {
  ParameterVector initial(3);
  initial << 1.5 * 4.8e-3, 1.5 * 0.53 * 9.0, 0.5 * 5.0;
  return initial;
}

const MeasurementLog& Log() {
  static const MeasurementLog log = ConstructData(models::TruckParams{}, ConstructOptions{});
  return log;
}

void BM_EkfStep(benchmark::State& state) {
  const MeasurementLog& log = Log();
  KalmanOptions options;
  options.estimated = kAll;
  options.initial = Initial();
  ExtendedKalmanFilter filter(models::TruckParams{}, log.dt(), options);
  const auto& s = log.Column("s");
  const auto& v = log.Column("v");
  const auto& tau = log.Column("tau");
  const auto& theta = log.Column("theta");
  filter.Reset({s[0], v[0]});
  std::size_t k = 0;
  bool ok = true;
  // Through the log and around again (a reset every 6000 steps, negligible in the time).
  for (auto _ : state) {
    if (k + 1 == log.rows()) {
      k = 0;
      filter.Reset({s[0], v[0]});
    }
    ok = filter.Step({tau[k], theta[k]}, {s[k + 1], v[k + 1]}) && ok;
    ++k;
    benchmark::DoNotOptimize(filter.state().data());
  }
  if (!ok) state.SkipWithError("an EKF step failed");
}
BENCHMARK(BM_EkfStep)->Unit(benchmark::kMicrosecond);

// The baseline: one RTI step of the MHE as in bench_mhe (warm window at sample 1000).
void BM_MheRtiStep(benchmark::State& state) {
  const int horizon = 70;
  MheWindow window(models::TruckParams{}, kAll, horizon, 0.1, NoiseDeviations{});
  window.SetMeasurements(Log(), 1000);
  ParameterVector prior(3);
  prior << 0.0048, 4.77, 5.0;
  window.SetArrival(ArrivalCost::OnParameters(prior, ParameterVector::Constant(3, 0.5)));
  MheVariables z = window.InitialGuess();
  SqpSolver solver(horizon, 3);
  solver.Solve(window, &z);
  for (auto& x : z.x) x(1) += 0.01;
  SolverSummary summary;
  for (auto _ : state) {
    summary = solver.Iterate(window, &z, 1);
    benchmark::DoNotOptimize(z.rho.data());
  }
  if (!summary.usable()) state.SkipWithError(summary.BriefReport().c_str());
}
BENCHMARK(BM_MheRtiStep)->Unit(benchmark::kMicrosecond);

template <typename Options,
          MheResult (*Run)(const MeasurementLog&, const models::TruckParams&, const Options&)>
void BM_WholeLog(benchmark::State& state) {
  Options options;
  options.estimated = kAll;
  options.initial = Initial();
  MheResult result;
  for (auto _ : state) {
    result = Run(Log(), models::TruckParams{}, options);
    benchmark::DoNotOptimize(result.samples.data());
  }
  if (result.failed_steps > 0) state.SkipWithError(result.first_failure.c_str());
  state.counters["samples"] = static_cast<double>(Log().rows());
}
BENCHMARK(BM_WholeLog<KalmanOptions, RunEkf>)->Name("BM_Ekf600s")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WholeLog<KalmanOptions, RunUkf>)->Name("BM_Ukf600s")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WholeLog<RlsOptions, RunRls>)->Name("BM_Rls600s")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WholeLog<BatchOptions, RunBatch>)
    ->Name("BM_Batch600s")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
