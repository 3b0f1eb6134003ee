// Driver identification data and the open-loop fit problem of driver model #1 (Section 4.1.1).
//
// Constructed closed-loop data: the truck (4.2) driven by driver #1 (4.3)–(4.5) in time (or, with
// DriverDataOptions::model, by driver #2 (4.13)–(4.16), closed loop (4.18), I then in watts),
// forward Euler (2.5) at the log's step on the state (s, v, I):
//   e_k = v_ref,k − v_k,  p_k = K_p e_k + K_i I_k,  p_sat,k = sat(p_k),
//   I_{k+1} = I_k + Δt·(e_k if |p_k| < p_max else 0),  v_{k+1} = v_k + Δt·v̇(p_sat,k, θ_k),
// with stepwise speed limits and hills (so that the power saturates uphill and is negative —
// braking — downhill), Gaussian noise on the measured wheel power (2 kW) and optionally on the
// speed, and optional gross dips of the measured power where the truck accelerates. Columns
// t,s,v,tau,theta,p,vref and the truth s_true,v_true,tau_true,theta_true,p_true, I_true.
//
// The open-loop fit (4.11) of samples k in a time range:
//   p̂_k = K_p e^m_k + K_i (I_0 + Σ_{j<k} ē_j Δt),                                    (4.7), (4.9)
//   ē_j = 0 where the measured power is saturated, else e^m_j                          (4.8)
//   η_k = 1 where 0 < p^m_k < p_max (not saturated), else 0                             (4.10)
//   min over (K_p, K_i, I_0) of Σ_k η_k Φ((p̂_k − p^m_k)/a)·a²                         (4.11)
// with Φ the Huber penalty (4.12) and a its scale [W]. "Saturated" is recognized with a margin
// for the power noise: |p^m| ≥ p_max − margin (default margin: 3 × 2 kW), never by an exact
// comparison; a gap of one or two samples inside a saturated run counts as saturated (noise).
//
// Segments. The integral in (4.9) remembers every misjudged sample for ever: a sample just below
// p_max taken for saturated freezes the fit's integral while the driver's goes on, and the offset
// K_i·δI stays in every later prediction (on the constructed data one saturation event already
// leaves ≈ 0.05 m, i.e. 14 kW). The data are therefore cut into segments at every end of a
// saturated run, and the fit can give each segment its own integrator offset (a linear term), so
// that what happened at a saturation boundary does not bias the gains. The thesis's single I_0
// is the same fit with one segment.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "formats/measurement_log.h"
#include "formats/road.h"
#include "models/closed_loop.h"
#include "models/driver.h"
#include "models/truck.h"

namespace longhaul {

struct DriverDataOptions {
  double duration = 900.0;        // [s]
  double dt = 0.1;                // [s]
  std::uint64_t seed = 1;         // seed of the noise
  double power_noise = 2000.0;    // σ of the measured wheel power [W]
  double speed_noise = 0.0;       // σ of the measured speed [m/s]
  double outlier_fraction = 0.0;  // share of all samples with a gross dip, placed where the
                                  // truck accelerates (e > 0.05 m/s), as gear shifts are
  double outlier_depth = 1.0e5;   // mean depth of a dip [W] (uniform in [0.5, 1.5] × this)
  // Which driver closes the loop and how it saturates. Driver #2 with the smooth saturation
  // (4.17) is the thesis's closed-loop identification setup (Fig. 6.19: data from the same model
  // as the MHE's).
  models::DriverModel model = models::DriverModel::kModel1;
  models::Saturation saturation = models::Saturation::kHard;

  bool IsValid(std::string* why) const;
};

// The options of the thesis's closed-loop identification data (Fig. 6.19): driver #2 with the
// smooth saturation (the MHE's own model) and speed noise 0.05 m/s; the rest at the defaults.
DriverDataOptions Fig619DataOptions();

// The constructed closed-loop log (#1 unless options.model says #2). Throws OptionError for invalid
// options.
MeasurementLog ConstructDriverData(const models::TruckParams& truck,
                                   const models::DriverParams& driver,
                                   const DriverDataOptions& options);

// The road a constructed driver log was driven on, for predictions along it: the points are the
// rows where the truck advances (s_true), vlim = vref there, and the altitude integrated from the
// slope, alt_{k+1} = alt_k + (s_{k+1} − s_k)·tan θ_k, so that the road plan (5.2.1) gives back
// θ to within the slope's change over one sample (≈ 2 m). Throws InputError naming the log if a
// column is missing or the truck never moves.
Road RoadOfDriverLog(const MeasurementLog& log);

// The samples of one open-loop fit, prepared from a log (columns t, v, p, vref).
struct DriverFitData {
  double dt = 0.0;
  std::vector<double> error;     // e^m_k = v_ref − v [m/s]
  std::vector<double> integral;  // Σ_{j<k} ē_j Δt, from 0 at the first sample [m]
  std::vector<double> power;     // p^m_k [W]
  std::vector<bool> fitted;      // η_k
  std::vector<bool> saturated;   // |p^m_k| ≥ p_max − margin
  std::vector<int> segment;      // 0, 1, …: a new one after every saturated run
  int segments = 0;
  double first_time = 0.0;  // t of the first sample [s]
};

// Rows with from ≤ t ≤ to (all rows when from > to). Throws InputError naming the log if fewer
// than 10 samples remain or no sample has η = 1.
DriverFitData PrepareDriverFit(const MeasurementLog& log, double p_max, double margin, double from,
                               double to);

// Does --pmax fit the log's power? The fit masks |p| ≥ p_max − margin as saturated; a p_max the
// data do not have either masks nothing at the real limit (the saturated samples then enter (4.11)
// and bias K_p, K_i) or masks free samples. Two lines at most, none when the limit fits:
// - more than kPowerCheckShare of the samples with |p| > p_max + margin: the limit is higher than
//   stated (a real limit bounds |p| within the noise);
// - the log's largest |p| below p_max − margin and more than kPowerCheckShare of the samples
//   within 2·margin of it (a plateau, as a hard limit with noise of margin/3 leaves; a single peak
//   of free driving does not): the limit is there, p_max misses it; the median of the plateau is
//   the --pmax suggested.
inline constexpr double kPowerCheckShare = 0.02;
std::vector<std::string> PowerLimitWarnings(const DriverFitData& data, double p_max, double margin);

// The four kinds of window of the thesis's open-loop study (Figs. 6.15–6.18), found in a log with
// columns t, p and gear. In a window of `length` seconds, "saturated" is |p| ≥ p_max − margin,
// a saturated run lasts ≥ 2 s, a long negative run ≥ 60 s, and a shift is a change of `gear`:
//   kUnsaturated:      ≥ 80 % positive power, no saturated run, no shift        (Fig. 6.15)
//   kLongNegative:     a long negative-power run, no saturated run              (Fig. 6.16)
//   kSaturation:       exactly one saturated run                                (Fig. 6.17)
//   kTwoSaturations:   two or more saturated runs and two or more shifts        (Fig. 6.18)
enum class DriverWindowKind { kUnsaturated, kLongNegative, kSaturation, kTwoSaturations };
const char* DriverWindowName(DriverWindowKind kind);

struct DriverWindow {
  DriverWindowKind kind;
  double from = 0.0;  // [s]
  double to = 0.0;    // [s]
};

// The first window of each kind, scanning in steps of length/10; kinds not found are missing.
std::vector<DriverWindow> FindDriverWindows(const MeasurementLog& log, double p_max, double margin,
                                            double length);

}  // namespace longhaul
