// Model evaluation and one-step integration: the cost of one step of the truck model (2.4) by
// forward Euler (2.5, the thesis's choice, the baseline) and by RK4, on realistic states.
//
//   build/benchmarks/bench_models --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <stdexcept>

#include "models/closed_loop.h"
#include "models/integrators.h"
#include "models/truck.h"

namespace {

using longhaul::models::ClosedLoopSpaceDynamics;
using longhaul::models::DriverModel;
using longhaul::models::DriverParams;
using longhaul::models::Integrator;
using longhaul::models::Saturation;
using longhaul::models::SpaceLoopState;
using longhaul::models::TruckParams;

// One kilometre of closed loop #1 (5.3) in space, ds = 1 m, on a rolling road.
template <Integrator kMethod>
void BM_ClosedLoopKilometre(benchmark::State& state) {
  const TruckParams truck;
  const DriverParams driver;
  const double ds = 1.0;
  for (auto _ : state) {
    SpaceLoopState<double> y(21.0, 0.01, 0.0);
    for (int i = 0; i < 1000; ++i) {
      const double theta = 0.01 * ((i / 100) % 2 == 0 ? 1.0 : -1.0);
      const auto f = [&](double, const SpaceLoopState<double>& x) {
        return ClosedLoopSpaceDynamics(truck, driver, DriverModel::kModel1, Saturation::kHard, x,
                                       22.0, theta);
      };
      y = longhaul::models::Step(kMethod, f, y, ds);
    }
    benchmark::DoNotOptimize(y);
    if (!(y(0) > 15.0 && y(0) < 30.0)) state.SkipWithError("closed loop left the speed range");
  }
  state.SetItemsProcessed(state.iterations() * 1000);
}
BENCHMARK(BM_ClosedLoopKilometre<Integrator::kEuler>)->Name("BM_ClosedLoopKilometre/euler");
BENCHMARK(BM_ClosedLoopKilometre<Integrator::kRk4>)->Name("BM_ClosedLoopKilometre/rk4");

}  // namespace

BENCHMARK_MAIN();
