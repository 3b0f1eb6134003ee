// VECTO's own outputs, read and validated: the modal trace (.vmod, one row per simulated second)
// and the summary (.vsum, one row per cycle and loading). The comparison of the reference plant
// with them is problems/vecto_comparison.h.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "formats/measurement_log.h"

namespace longhaul {

// The columns of a .vmod that the comparison uses, in SI.
struct VectoTrace {
  std::vector<double> time;          // [s] ("time [s]", the middle of each 1 s step)
  std::vector<double> distance;      // [m] ("dist [m]")
  std::vector<double> speed;         // [m/s] ("v_act [km/h]" / 3.6)
  std::vector<double> gear;          // ("Gear [-]", 0 = neutral or shifting)
  std::vector<double> wheel_power;   // [W] ("Pwheel [kW]" · 1000)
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

}  // namespace longhaul
