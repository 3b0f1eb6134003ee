// One MHE window (3.17) solved to convergence by each back end, against one RTI step (the
// thesis's real-time iteration: linearize (3.16), one Riccati KKT solve (3.11), update) on the
// same window from the same start, all in this binary so that the ratios come from one run:
//
//   BM_SolveWindow/rti/N        one RTI step, Riccati KKT solver (the baseline)
//   BM_SolveWindow/sqp/N        the Gauss-Newton SQP to convergence (scaled step ≤ 1e-10)
//   BM_SolveWindow/ceres/N      Ceres, exact single shooting, DENSE_QR
//   BM_SolveWindow/ceres-ms/N   Ceres, multiple shooting with process noise, SPARSE_NORMAL_CHOLESKY
//   BM_SolveWindow/ipopt/N      Ipopt, the full NLP, exact Hessian, MUMPS
//   BM_SolveWindow/ipopt-gn/N   Ipopt with the Gauss-Newton Hessian
//
//   build/benchmarks/bench_window_solvers --benchmark_repetitions=5 \
//       --benchmark_report_aggregates_only=true
//
// Realistic state: a rich constructed log with Table 6.3 noise, all three parameters estimated,
// the window at samples 1000..1000+N, the arrival at the Table 6.1 values with q_A = 0.5, every
// solve starting from the window's initial guess (the measurements), as `solve-window` does.
// After the loop the last solve must have converged (the RTI step: succeeded), otherwise the
// benchmark reports an error instead of a time.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "estimation/sqp.h"
#include "estimation/window_solver.h"
#include "problems/constructed.h"
#include "problems/mhe_window.h"

namespace {

using namespace longhaul;

MheWindow MakeBenchmarkWindow(const MeasurementLog& log, int horizon) {
  MheWindow window(
      models::TruckParams{},
      {TruckParameter::kRollingResistance, TruckParameter::kDragArea, TruckParameter::kWind},
      horizon, log.dt(), NoiseDeviations{});
  window.SetMeasurements(log, 1000);
  ParameterVector prior(3);
  prior << 0.0048, 4.77, 5.0;
  window.SetArrival(ArrivalCost::OnParameters(prior, ParameterVector::Constant(3, 0.5)));
  return window;
}

const MeasurementLog& Log() {
  static const MeasurementLog log = ConstructData(models::TruckParams{}, ConstructOptions{});
  return log;
}

void BM_RtiStep(benchmark::State& state) {
  const int horizon = static_cast<int>(state.range(0));
  const MheWindow window = MakeBenchmarkWindow(Log(), horizon);
  const MheVariables start = window.InitialGuess();
  SqpSolver solver(horizon, 3);
  MheVariables z = start;
  SolverSummary summary;
  for (auto _ : state) {
    z = start;  // copies into the same storage: no allocation
    summary = solver.Iterate(window, &z, 1);
    benchmark::DoNotOptimize(z.rho.data());
  }
  if (!summary.usable()) state.SkipWithError(summary.BriefReport().c_str());
  state.counters["N"] = horizon;
}

void BM_Solve(benchmark::State& state, WindowSolverKind kind, IpoptHessian hessian) {
  const int horizon = static_cast<int>(state.range(0));
  const MheWindow window = MakeBenchmarkWindow(Log(), horizon);
  const MheVariables start = window.InitialGuess();
  WindowSolverOptions options;
  options.ipopt.hessian = hessian;
  const std::unique_ptr<WindowSolver> solver = MakeWindowSolver(kind, horizon, 3, options);
  MheVariables z = start;
  SolverSummary summary;
  for (auto _ : state) {
    z = start;
    summary = solver->Solve(window, &z);
    benchmark::DoNotOptimize(z.rho.data());
  }
  if (!summary.converged()) state.SkipWithError(summary.BriefReport().c_str());
  state.counters["N"] = horizon;
  state.counters["iterations"] = summary.iterations;
}

BENCHMARK(BM_RtiStep)
    ->Name("BM_SolveWindow/rti")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Solve, sqp, WindowSolverKind::kSqp, IpoptHessian::kExact)
    ->Name("BM_SolveWindow/sqp")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Solve, ceres, WindowSolverKind::kCeres, IpoptHessian::kExact)
    ->Name("BM_SolveWindow/ceres")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Solve, ceres_ms, WindowSolverKind::kCeresMultipleShooting,
                  IpoptHessian::kExact)
    ->Name("BM_SolveWindow/ceres-ms")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Solve, ipopt, WindowSolverKind::kIpopt, IpoptHessian::kExact)
    ->Name("BM_SolveWindow/ipopt")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Solve, ipopt_gn, WindowSolverKind::kIpopt, IpoptHessian::kGaussNewton)
    ->Name("BM_SolveWindow/ipopt-gn")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
