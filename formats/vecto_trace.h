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
  // VECTO 3.x's variable steps ("dt [s]"; empty for a uniform 2.x trace): row k is the step
  // [time_k − dt_k/2, time_k + dt_k/2], `speed` and `wheel_power` its means, `distance` the
  // position at its end.
  std::vector<double> step;
  std::string source;
};

// How far a step's start may lie from the previous step's end [s]: VECTO prints times and steps
// with 4 decimals, so three rounded values (time_k, time_{k−1}, the dt's) differ by ≤ 1.5e-4 s;
// a dt column that disagrees with its times is off by a step's fraction (≥ 0.01 s).
inline constexpr double kVectoStepTolerance = 1e-3;  // [s]

// Throws InputError naming the file if it cannot be read or lacks one of the columns.
VectoTrace ReadVectoTrace(const std::filesystem::path& path);
// The same from a file's text; `source` names it in errors. Every field the trace uses is a
// finite number or VECTO's "-" (read as 0); otherwise an InputError at its line and column.
// A variable-step trace (a `dt [s]` column) is checked too, each at its line and column: every
// step ≥ 0 (VECTO prints a step below 5e-5 s as 0; it is merged into the previous one), each time the middle of its step (time_k − time_{k−1} = (dt_{k−1} + dt_k)/2 within
// kVectoStepTolerance: the dt column agrees with the times), and the distance not decreasing.
// `v_targ` is read with or without its unit (VECTO 3.0.1 writes none).
VectoTrace ParseVectoTrace(std::string_view text, const std::string& source);

// The trace as a measurement log (docs/formats.md, "Measurement log"), the columns that
// `longhaul evaluate` and `fit-predictor` read: t [s], s [m] (dist), v [m/s] (v_act), p [W]
// (Pwheel), gear (Gear), and, where the trace has them, vref [m/s] (v_targ) and theta [rad]
// (atan(grad/100)). t is VECTO's time less the first row's (VECTO writes the middle of each 1 s
// step), so the log starts at 0 with VECTO's uniform step.
MeasurementLog VectoTraceToLog(const VectoTrace& trace);

// The trace as a measurement log on a uniform step `dt` [s] (`longhaul vecto-log`), for any
// trace (VECTO 3.x's variable steps, or a uniform one). The rule (docs/formats.md, "VECTO
// traces"): VECTO's steps give the position s(t) at every step boundary (the distance at each
// step's end; the first step's start at dist_0 − v_0 dt_0) and the wheel energy E(t) = ∫ P dt
// (each step's P its mean), both linear within a step (a constant mean speed and power). Row j is
// t_j = j·dt from the first step's start, while t_j ≤ the last step's end:
//   s_j = s(t_j)                                      (the position at the instant t_j)
//   v_j = (D(b) − D(a))/(b − a),  p_j = (E(b) − E(a))/(b − a)   over [a, b] = [t_j − dt/2,
//         t_j + dt/2] ∩ the trace (the means over the row's centred step of VECTO's v_act, D(t) =
//         ∫ v_act dt, and of its Pwheel); VECTO's dist and its v_act·dt disagree at a few steps
//         (9.5 m against 3.6 m at 543.9 s of the RegionalDelivery run): s keeps dist, v keeps v_act
//   tau_j = r_wheel (E(b) − E(a))/(D(b) − D(a)) = p_j r_wheel / v_j, the mean wheel force over
//         the distance, and 0 where v_j < 1 mm/s (at rest VECTO's Pwheel is 0)
//   gear, vref (v_targ), theta (atan(grad/100)): the values of the VECTO step holding t_j.
// So s is monotone and exact at every instant (the distance of the last row is VECTO's at that
// time), Σ p_j dt the wheel energy; the log's sampling line is `v=step_mean, s=instant`.
// `r_wheel` > 0 [m]; `dt` in [0.01, 10] s (an std::invalid_argument otherwise).
MeasurementLog ResampleVectoTrace(const VectoTrace& trace, double dt, double r_wheel);

// τ = p r_wheel / v for the rows of VectoTraceToLog's log (0 where v < 1 mm/s), as its `tau`
// column; the log's sampling line v=step_mean, s=step_end (VECTO's time is the step's middle,
// dist its end).
void AddVectoTorque(double r_wheel, MeasurementLog* log);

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
