// VECTO's own outputs, for validating the reference plant against it (docs/results.md):
// the modal trace (.vmod, one row per simulated second) and the summary (.vsum, one row per
// cycle and loading), and the comparison figures the issue names:
//   mean |v − v_VECTO| over distance (both speeds interpolated every 10 m on the common length,
//   standing rows dropped), trip time, positive wheel energy ∫ max(P_wheel, 0) dt, rolling and
//   air energy (the .vsum's Eroll, Eair), and the top gear's share of the moving time (v > 0).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "problems/measurement_log.h"
#include "problems/plant.h"

namespace longhaul {

// The columns of a .vmod that the comparison uses, in SI.
struct VectoTrace {
  std::vector<double> time;         // [s] ("time [s]", the middle of each 1 s step)
  std::vector<double> distance;     // [m] ("dist [m]")
  std::vector<double> speed;        // [m/s] ("v_act [km/h]" / 3.6)
  std::vector<double> gear;         // ("Gear [-]", 0 = neutral or shifting)
  std::vector<double> wheel_power;  // [W] ("Pwheel [kW]" · 1000)
  std::vector<double> target_speed;  // [m/s] ("v_targ [km/h]" / 3.6; empty if the trace has none)
  std::vector<double> gradient;      // [rad] (atan of "grad [%]" / 100; empty if none)
  std::string source;
};

// Throws InputError naming the file if it cannot be read or lacks one of the columns.
VectoTrace ReadVectoTrace(const std::filesystem::path& path);
// The same from a file's text; `source` names it in errors. Every field the trace uses is a
// finite number or VECTO's "-" (read as 0); otherwise an InputError at its line and column.
VectoTrace ParseVectoTrace(std::string_view text, const std::string& source);

// The trace as a measurement log (docs/formats.md, "Measurement log"), the columns that
// `longhaul evaluate` and `fit-predictor` read: t [s], s [m] (dist), v [m/s] (v_act), p [W]
// (Pwheel), gear (Gear), and, where the trace has them, vref [m/s] (v_targ) and theta [rad]
// (atan(grad/100)). t is VECTO's time less the first row's (VECTO writes the middle of each 1 s
// step), so the log starts at 0 with VECTO's uniform step.
MeasurementLog VectoTraceToLog(const VectoTrace& trace);

// `log` with seeded normal noise on its measured columns: s, v, theta (where present) by
// `deviations` (Table 6.3) and p by `power_deviation` [W]; other columns unchanged. Same seed,
// same noise. Rows keep their order (a noisy s may then step back; readers by position drop the
// rows that do not advance).
MeasurementLog AddMeasurementNoise(const MeasurementLog& log, const NoiseDeviations& deviations,
                                   double power_deviation, std::uint64_t seed);

// One .vsum row [SI, energies as positive J where VECTO writes them negative].
struct VectoSums {
  double time = 0;            // [s]
  double distance = 0;        // [m]
  double roll = 0;            // -Eroll [J]
  double air = 0;             // -Eair [J]
  double brake = 0;           // -Ebrake [J]
  double wheel_positive = 0;  // PwheelPos [kW] · time [J]
};

// The row of `cycle` (e.g. "Long_Haul.vdri") with loading `loading` [kg]; InputError if none.
VectoSums ReadVectoSums(const std::filesystem::path& path, const std::string& cycle,
                        double loading);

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
