// One RTI step of the truck-parameter MHE (linearize (3.16), solve (3.11), update) with each KKT
// back end, the dense thesis-form factorization being the baseline in the same binary; and the
// construction of the equality constraints alone (the thesis measured 0.15 ms at N = 50).
//
//   build/benchmarks/bench_mhe --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Realistic state: a rich constructed log with Table 6.3 noise, all three parameters estimated,
// the window warm-started from the converged solution of the previous sample (as in the runner).
#include <benchmark/benchmark.h>

#include "estimation/sqp.h"
#include "problems/constructed.h"
#include "problems/mhe_window.h"

namespace {

using namespace longhaul;

struct Fixture {
  MeasurementLog log;
  MheWindow window;
  MheVariables warm;

  explicit Fixture(int horizon)
      : log(ConstructData(models::TruckParams{}, ConstructOptions{})),
        window(models::TruckParams{},
               {TruckParameter::kRollingResistance, TruckParameter::kDragArea,
                TruckParameter::kWind},
               horizon, 0.1, NoiseDeviations{}) {
    window.SetMeasurements(log, 1000);
    ParameterVector prior(3);
    prior << 0.0048, 4.77, 5.0;
    window.SetArrival(ArrivalCost::OnParameters(prior, ParameterVector::Constant(3, 0.5)));
    warm = window.InitialGuess();
    SqpSolver(horizon, 3).Solve(window, &warm);
    // Perturb as a shifted window would be: the last state predicted, not fitted.
    for (auto& x : warm.x) x(1) += 0.01;
  }
};

void BM_RtiStep(benchmark::State& state, KktBackend backend) {
  const int horizon = static_cast<int>(state.range(0));
  Fixture fixture(horizon);
  SqpOptions options;
  options.kkt = backend;
  SqpSolver solver(horizon, 3, options);
  MheVariables z = fixture.warm;
  SolverSummary summary;
  // The work of a step does not depend on the values, so the iterations continue from each other
  // (no reset, whose own cost would be timed).
  for (auto _ : state) {
    summary = solver.Iterate(fixture.window, &z, 1);
    benchmark::DoNotOptimize(z.rho.data());
  }
  if (!summary.usable()) state.SkipWithError(summary.BriefReport().c_str());
  state.counters["N"] = horizon;
}

void BM_BuildConstraints(benchmark::State& state) {
  const int horizon = static_cast<int>(state.range(0));
  Fixture fixture(horizon);
  WindowQp qp = fixture.window.MakeQp();
  for (auto _ : state) {
    fixture.window.Linearize(fixture.warm, &qp);
    benchmark::DoNotOptimize(qp.dynamics.data());
  }
  if (!qp.dynamics.back().A.allFinite()) state.SkipWithError("non-finite linearization");
}

BENCHMARK_CAPTURE(BM_RtiStep, dense, KktBackend::kDense)
    ->Name("BM_RtiStep/dense")
    ->Arg(50)->Arg(70)->Arg(140)->Arg(280)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, dense_long, KktBackend::kDense)
    ->Name("BM_RtiStep/dense")
    ->Arg(560)->Iterations(2)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, sparse, KktBackend::kSparse)
    ->Name("BM_RtiStep/sparse")
    ->Arg(50)->Arg(70)->Arg(140)->Arg(280)->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, riccati, KktBackend::kRiccati)
    ->Name("BM_RtiStep/riccati")
    ->Arg(50)->Arg(70)->Arg(140)->Arg(280)->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildConstraints)->Arg(50)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
