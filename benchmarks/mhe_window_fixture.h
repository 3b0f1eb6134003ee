// The truck window of the MHE benchmarks (bench_mhe, bench_hpipm): a rich constructed log with
// Table 6.3 noise, sample 1000, all three parameters estimated (or the mass as a fourth), the
// window warm-started from the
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

  // with_mass: the mass too (issue 21), ρ = (C_roll, CdAf, W, m), m in the window's units.
  explicit MheWindowFixture(int horizon, bool with_mass = false)
      : log(ConstructData(models::TruckParams{}, ConstructOptions{})),
        window(models::TruckParams{}, Parameters(with_mass), horizon, 0.1, NoiseDeviations{}) {
    window.SetMeasurements(log, 1000);
    const int np = window.num_parameters();
    ParameterVector prior(np);
    prior.head(3) << 0.0048, 4.77, 5.0;
    if (with_mass) prior(3) = 35737.0 / kMassUnit;
    window.SetArrival(ArrivalCost::OnParameters(prior, ParameterVector::Constant(np, 0.5)));
    warm = window.InitialGuess();
    SqpSolver(horizon, np).Solve(window, &warm);
    for (auto& x : warm.x) x(1) += 0.01;
  }

  static std::vector<TruckParameter> Parameters(bool with_mass) {
    std::vector<TruckParameter> list = {TruckParameter::kRollingResistance,
                                        TruckParameter::kDragArea, TruckParameter::kWind};
    if (with_mass) list.push_back(TruckParameter::kMass);
    return list;
  }

  // The window's QP (3.6) at the warm start.
  WindowQp Qp() const {
    WindowQp qp = window.MakeQp();
    window.Linearize(warm, &qp);
    return qp;
  }
};

}  // namespace longhaul::benchmarks
