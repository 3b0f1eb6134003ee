// Windows of constructed data (Section 6.1) for the estimation tests.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "formats/errors.h"
#include "problems/constructed.h"
#include "problems/mhe_window.h"

namespace longhaul::testing {

// The four truck parameters, short, as the tests name them in tables of cases.
inline constexpr TruckParameter kM = TruckParameter::kMass;
inline constexpr TruckParameter kC = TruckParameter::kRollingResistance;
inline constexpr TruckParameter kA = TruckParameter::kDragArea;
inline constexpr TruckParameter kW = TruckParameter::kWind;

// A constructed log of `duration` seconds (Table 6.1 truck, Table 6.3 noise unless noise_free).
inline MeasurementLog ConstructedLog(ConstructedKind kind, double duration, std::uint64_t seed,
                                     bool noise_free = false) {
  ConstructOptions options;
  options.kind = kind;
  options.duration = duration;
  options.seed = seed;
  options.add_noise = !noise_free;
  return ConstructData(models::TruckParams{}, options);
}

// The Table 6.1 truck with the estimated parameters moved to `guess` (the file's values are the
// arrival mean and the initial guess).
inline models::TruckParams TruckWithGuess(const std::vector<TruckParameter>& estimated,
                                          const std::vector<double>& guess) {
  models::TruckParams truck;
  for (std::size_t j = 0; j < estimated.size(); ++j) ParameterField(truck, estimated[j]) = guess[j];
  return truck;
}

// A window on rows start..start+N of `log` with the thesis's arrival weights q_A = 0.5 and the
// truck's values as the arrival mean (in the window's units: m / kMassUnit).
inline MheWindow MakeWindow(const MeasurementLog& log, const std::vector<TruckParameter>& estimated,
                            const models::TruckParams& truck, int horizon, std::size_t start = 0,
                            double arrival_weight = 0.5) {
  MheWindow window(truck, estimated, horizon, log.dt(), NoiseDeviations{});
  window.SetMeasurements(log, start);
  ParameterVector prior(static_cast<int>(estimated.size()));
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    prior(static_cast<int>(j)) = ParameterField(truck, estimated[j]) / WindowUnit(estimated[j]);
  }
  window.SetArrival(ArrivalCost::OnParameters(
      prior, ParameterVector::Constant(static_cast<int>(estimated.size()), arrival_weight)));
  return window;
}

// A window of 20 samples on `log` estimating C_roll whose measured speed at k = 5 is NaN.
inline MheWindow WindowWithNonFiniteSpeed(const MeasurementLog& log) {
  MheWindow window = MakeWindow(log, {kC}, models::TruckParams{}, 20);
  std::vector<Eigen::Vector2d> states, inputs;
  for (int k = 0; k <= 20; ++k) states.push_back(window.measured_state(k));
  for (int k = 0; k < 20; ++k) inputs.push_back(window.measured_input(k));
  states[5](1) = std::numeric_limits<double>::quiet_NaN();
  window.SetMeasurements(states, inputs);
  return window;
}

inline double TrueValue(TruckParameter parameter) {
  return ParameterField(models::TruckParams{}, parameter);
}

}  // namespace longhaul::testing
