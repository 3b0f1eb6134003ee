// The truck window of the MHE benchmarks (bench_mhe, bench_hpipm): a rich constructed log with
// Table 6.3 noise, sample 1000, all three parameters estimated, the window warm-started from the
// converged solution of the same window with every speed moved by 0.01 m/s (as a shifted window
// whose states are predicted, not fitted).
#pragma once

#include "estimation/sqp.h"
#include "problems/constructed.h"
#include "problems/mhe_window.h"

namespace longhaul::benchmarks {

struct MheWindowFixture {
  MeasurementLog log;
  MheWindow window;
  MheVariables warm;

  explicit MheWindowFixture(int horizon)
      : log(ConstructData(models::TruckParams{}, ConstructOptions{})),
        window(
            models::TruckParams{},
            {TruckParameter::kRollingResistance, TruckParameter::kDragArea, TruckParameter::kWind},
            horizon, 0.1, NoiseDeviations{}) {
    window.SetMeasurements(log, 1000);
    ParameterVector prior(3);
    prior << 0.0048, 4.77, 5.0;
    window.SetArrival(ArrivalCost::OnParameters(prior, ParameterVector::Constant(3, 0.5)));
    warm = window.InitialGuess();
    SqpSolver(horizon, 3).Solve(window, &warm);
    for (auto& x : warm.x) x(1) += 0.01;
  }

  // The window's QP (3.6) at the warm start.
  WindowQp Qp() const {
    WindowQp qp = window.MakeQp();
    window.Linearize(warm, &qp);
    return qp;
  }
};

}  // namespace longhaul::benchmarks
