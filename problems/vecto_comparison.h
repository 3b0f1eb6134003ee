// The reference plant's drive against VECTO's own outputs (docs/results.md), and seeded noise on a
// log converted from a VECTO trace. The comparison figures:
//   mean |v − v_VECTO| over distance (both speeds interpolated every 10 m on the common length,
//   standing rows dropped), trip time, positive wheel energy ∫ max(P_wheel, 0) dt, rolling and
//   air energy (the .vsum's Eroll, Eair), and the top gear's share of the moving time (v > 0).
#pragma once

#include <cstdint>

#include "formats/measurement_log.h"
#include "formats/vecto_trace.h"
#include "problems/measurement_noise.h"
#include "problems/plant.h"

namespace longhaul {

// `log` with seeded normal noise on its measured columns: s, v, theta (where present) by
// `deviations` (Table 6.3) and p by `power_deviation` [W]; other columns unchanged. Same seed,
// same noise. Rows keep their order (a noisy s may then step back; readers by position drop the
// rows that do not advance).
MeasurementLog AddMeasurementNoise(const MeasurementLog& log, const NoiseDeviations& deviations,
                                   double power_deviation, std::uint64_t seed);

struct VectoComparison {
  double mean_speed_difference = 0;  // [m/s]
  double duration = 0;               // ours [s]
  double vecto_duration = 0;
  double wheel_positive = 0;        // ours [J]
  double vecto_wheel_positive = 0;  // from the trace, Σ max(P_wheel, 0) · 1 s
  double roll = 0;
  double vecto_roll = 0;
  double air = 0;
  double vecto_air = 0;
  double top_gear_share = 0;  // of the moving time [-]
  double vecto_top_gear_share = 0;
};

// Our drive (its log and summary, top gear = `top_gear`) against VECTO's.
VectoComparison CompareWithVecto(const PlantResult& ours, int top_gear, const VectoTrace& trace,
                                 const VectoSums& sums);

}  // namespace longhaul
