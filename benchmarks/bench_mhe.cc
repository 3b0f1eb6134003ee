// One RTI step of the truck-parameter MHE (linearize (3.16), solve (3.11), update) with each KKT
// back end, the dense thesis-form factorization being the baseline in the same binary; and the
// construction of the equality constraints alone (the thesis measured 0.15 ms at N = 50).
//
//   build/benchmarks/bench_mhe --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Realistic state: a rich constructed log with Table 6.3 noise, all three parameters estimated
// (BM_RtiStep/riccati_four: the mass too, issue 21), the window warm-started from the converged
// solution of the previous sample (as in the runner).
#include <benchmark/benchmark.h>

#include "benchmarks/mhe_window_fixture.h"
#include "estimation/sqp.h"
#include "problems/constructed.h"
#include "problems/mhe_window.h"

namespace {

using namespace longhaul;

using Fixture = benchmarks::MheWindowFixture;

void BM_RtiStep(benchmark::State& state, KktBackend backend, bool with_mass = false) {
  const int horizon = static_cast<int>(state.range(0));
  Fixture fixture(horizon, with_mass);
  SqpOptions options;
  options.kkt = backend;
  SqpSolver solver(horizon, fixture.window.num_parameters(), options);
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

// The KKT solve (3.11) alone on the window's QP at the warm start (issue 14): the same QP that
// bench_hpipm hands to HPIPM.
void BM_KktSolve(benchmark::State& state, KktBackend backend) {
  const int horizon = static_cast<int>(state.range(0));
  const Fixture fixture(horizon);
  const WindowQp qp = fixture.Qp();
  auto solver = MakeKktSolver(backend, horizon, 3);
  WindowStep step;
  step.Resize(horizon, 3);
  KktStatus status = KktStatus::kOk;
  for (auto _ : state) {
    status = solver->Solve(qp, &step);
    benchmark::DoNotOptimize(step.drho.data());
  }
  if (status != KktStatus::kOk) state.SkipWithError(KktStatusName(status));
  state.counters["N"] = horizon;
}

BENCHMARK_CAPTURE(BM_KktSolve, riccati, KktBackend::kRiccati)
    ->Name("BM_KktSolve/riccati")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_KktSolve, sparse, KktBackend::kSparse)
    ->Name("BM_KktSolve/sparse")
    ->Arg(70)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, dense, KktBackend::kDense)
    ->Name("BM_RtiStep/dense")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, dense_long, KktBackend::kDense)
    ->Name("BM_RtiStep/dense")
    ->Arg(560)
    ->Iterations(2)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, sparse, KktBackend::kSparse)
    ->Name("BM_RtiStep/sparse")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, riccati, KktBackend::kRiccati)
    ->Name("BM_RtiStep/riccati")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Unit(benchmark::kMicrosecond);
// Issue 21: the step with the mass as a fourth parameter, against the three-parameter step above
// (target: ≤ 1.5× BM_RtiStep/riccati/70).
BENCHMARK_CAPTURE(BM_RtiStep, riccati_mass, KktBackend::kRiccati, true)
    ->Name("BM_RtiStep/riccati_four")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RtiStep, sparse_mass, KktBackend::kSparse, true)
    ->Name("BM_RtiStep/sparse_four")
    ->Arg(70)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildConstraints)->Arg(50)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
