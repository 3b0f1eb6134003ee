// One RTI step of the closed-loop driver MHE (linearize (4.18) by the model's closed-form partials,
// solve the stage QP by DriverRiccatiSolver, update, J and the max defect at the new iterate) with
// the Riccati recursion, against the same step with the stage QP solved by a dense LU of the whole
// KKT matrix (the thesis's layout and factorization) as the baseline in the same binary, and the
// path before issue 14 (DriverSqpOptions::reference_path: Jet linearization, run-time sized
// recursion); the KKT solve alone (DriverRiccatiSolver's two versions against the run-time sized
// recursion); and the whole 900 s Fig. 6.19 run.
//
//   build/benchmarks/bench_driver_mhe --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
//
// Realistic state: the Fig. 6.19 data (closed loop #2, speed noise 0.05 m/s, power noise 2 kW), K_p
// and K_i estimated, the window at t = 100 s warm-started from a converged solution.
#include <benchmark/benchmark.h>

#include "estimation/driver_mhe.h"
#include "estimation/driver_riccati.h"
#include "estimation/stage_riccati.h"
#include "problems/driver_data.h"

namespace {

using namespace longhaul;

MeasurementLog Fig619Data() {
  return ConstructDriverData(models::TruckParams{}, models::DriverParams{}, Fig619DataOptions());
}

DriverMheSigma DataSigma() { return DriverMheSigma::ForConstructedData(0.05); }

struct Fixture {
  MeasurementLog log = Fig619Data();
  DriverMheData data = DriverMheData::FromLog(log);
  DriverMheWindow window;
  DriverMheVariables warm;

  explicit Fixture(int horizon)
      : window(models::TruckParams{}, models::DriverParams{},
               {DriverParameter::kKp, DriverParameter::kKi}, DriverMheMethod::kAugmented, horizon,
               0.1, DataSigma()) {
    window.SetMeasurements(data, 1000);
    DriverArrival arrival;
    arrival.mean = StageStateVector::Zero(5);
    arrival.mean << data.s[1000], data.v[1000], log.Column("I_true")[1000] / 1e4, 1.0, 1.0;
    arrival.information = StageStateMatrix::Identity(5, 5);
    window.SetArrival(arrival);
    warm = window.Rollout(arrival.mean.head<3>(), ParameterVector::Ones(2));
    DriverSqpSolver().Solve(window, &warm);
    for (auto& x : warm.x) x(1) += 0.01;  // as a shifted window: not yet fitted
  }
};

void BM_DriverRtiStep(benchmark::State& state, bool dense, bool reference_path) {
  const int horizon = static_cast<int>(state.range(0));
  Fixture fixture(horizon);
  DriverSqpOptions options;
  options.reference_path = reference_path;
  DriverSqpSolver solver(options);
  StageQp qp = fixture.window.MakeQp();
  StageStep step;
  DriverMheVariables z = fixture.warm;
  SolverSummary summary;
  // The timed loop is the step alone: the iterations continue from each other (the work of a step
  // does not depend on the values), as BM_RtiStep's do; copying the warm start into z on every
  // iteration, as this loop did before, allocated two vectors per step and timed them.
  for (auto _ : state) {
    if (dense) {
      fixture.window.Linearize(z, &qp);
      if (SolveStageQpDense(qp, &step) != KktStatus::kOk) {
        state.SkipWithError("the dense KKT solve failed");
        break;
      }
      for (int k = 0; k <= horizon; ++k) z.x[k] += step.dxi[k].head<3>();
      for (int k = 0; k < horizon; ++k) z.u[k] += step.du[k];
      z.rho += step.dxi[0].tail(z.rho.size());
    } else {
      summary = solver.Iterate(fixture.window, &z, 1);
    }
    benchmark::DoNotOptimize(z.rho.data());
  }
  if (!dense && !summary.usable()) state.SkipWithError(summary.BriefReport().c_str());
  state.counters["N"] = horizon;
}
BENCHMARK_CAPTURE(BM_DriverRtiStep, dense, true, false)->Arg(50)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DriverRtiStep, riccati, false, false)
    ->Arg(50)
    ->Arg(200)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DriverRtiStep, reference, false, true)->Arg(50)->Unit(benchmark::kMicrosecond);

// The KKT solve alone on the fixture's window linearized at the warm start: DriverRiccatiSolver's
// version for this CPU (AVX2 + FMA where it has them) and its baseline version, against the
// run-time sized recursion of before issue 14 (StageRiccatiSolver::SolveDynamic) in the same
// binary. The QP does not change between iterations: the solve alone is timed.
enum class KktVersion { kDispatched, kBaseline, kReference };

void BM_DriverKktSolve(benchmark::State& state, KktVersion version) {
  const int horizon = static_cast<int>(state.range(0));
  Fixture fixture(horizon);
  StageQp qp = fixture.window.MakeQp();
  fixture.window.Linearize(fixture.warm, &qp);
  DriverRiccatiSolver solver(version == KktVersion::kBaseline);
  StageRiccatiSolver reference;
  StageStep step;
  for (auto _ : state) {
    const KktStatus status = version == KktVersion::kReference ? reference.SolveDynamic(qp, &step)
                                                               : solver.Solve(qp, &step);
    if (status != KktStatus::kOk) {
      state.SkipWithError("the driver window's KKT solve failed");
      break;
    }
    benchmark::DoNotOptimize(step.dxi[0].data());
  }
  state.SetLabel(version == KktVersion::kReference ? "run-time sized" : solver.instruction_set());
  state.counters["N"] = horizon;
}
BENCHMARK_CAPTURE(BM_DriverKktSolve, riccati, KktVersion::kDispatched)
    ->Arg(50)
    ->Arg(200)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DriverKktSolve, baseline, KktVersion::kBaseline)
    ->Arg(50)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DriverKktSolve, reference, KktVersion::kReference)
    ->Arg(50)
    ->Unit(benchmark::kMicrosecond);

// The whole Fig. 6.19 run: 8951 windows of N = 50, one RTI step each, with covariance and arrival.
void BM_DriverMheRun(benchmark::State& state) {
  const MeasurementLog log = Fig619Data();
  DriverMheOptions options;
  options.initial.Kp *= 0.9;
  options.initial.Ki *= 0.9;
  options.sigma = DataSigma();
  for (auto _ : state) {
    benchmark::DoNotOptimize(RunDriverMhe(log, models::TruckParams{}, options).converged);
  }
}
BENCHMARK(BM_DriverMheRun)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
