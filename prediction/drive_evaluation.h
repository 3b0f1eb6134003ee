// Any predictor (closed loop #1, #2 or #3) against a measured drive: predictions started from the
// log's own states every `every` metres, compared with the log at the same positions
// (`longhaul evaluate`), and the driver parameters that minimise that prediction error
// (`longhaul fit-predictor`, an output-error fit).
//
// The log (docs/formats.md, "Measurement log") gives the measured t, s, v, p and, where present,
// gear and vref; rows where s does not advance are dropped and the rest read linearly in s.
// Start at s0: v_0 = v(s0), I_0 from p(s0) by (5.9) (#1) or I = p − K_p e (#2, #3) with
// e_0 = vlim(s0) − v_0, t_0 = 0; closed loop #3 starts in the log's gear at s0 where it has one
// (> 0), else in the shift strategy's. Predictions on the plan's grid (thesis form).
// Figures, over the starts that ran (per horizon H in {1, 3, 10 km} ∩ (0, horizon] and H = the
// horizon itself, each on the first H metres of every prediction):
//   v_rmse      sqrt(mean over starts and grid points of (v_pred − v_log)²)           [m/s]
//   tau_rmse    the same for τ = p r_wheel / v (prediction and log alike)               [Nm]
//   tau100_rmse the same for the 100 m means of τ (bins [s0 + 100k, s0 + 100(k+1)))     [Nm]
//   work_error_rms  sqrt(mean over starts of ((W_pred − W_log)/W_ref)²), W = ∫ max(p, 0)/v ds
//               over the horizon (the positive wheel work), W_ref = max(W_log, 0.05 W̄_log)
//               with W̄_log the mean over the starts (a descent's near-zero work is no divisor)
//   yardsticks  v_rmse of v = v_0 ("v0") and of v = vlim(s) ("vlim")
// Skipped (counted): for #1 and #2 (the thesis's cut) starts whose horizon holds a stop (a road
// stop, or the log's speed below 1 m/s); for every driver starts that the road plan cuts (the
// road's end) or that run past the log's end. Closed loop #3 predicts through stops (the plan's
// StopRule::kThrough) and scores every other horizon; its stops' part is `at_stops`
// (StopFigures). τ of the log and the prediction alike is p r_wheel / max(v, 1 m/s) in the
// positive work; the prediction's τ is its own (F_wheel r at low speed, 0 at rest). A prediction
// that fails (speed floor) counts as failed.
#pragma once

#include <string>
#include <vector>

#include "formats/driver_file.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "prediction/driver3_integrator.h"
#include "prediction/prediction.h"
#include "prediction/road_plan.h"

namespace longhaul::prediction {

// A measured drive read by position.
class MeasuredDrive {
 public:
  // From a log with t, s, v, p (and gear, vref where present); InputError (naming the log) if a
  // column is missing or the log has fewer than two advancing rows.
  static MeasuredDrive FromLog(const MeasurementLog& log);

  double SpeedAt(double s) const { return At(v_, s); }
  double PowerAt(double s) const { return At(p_, s); }
  // The log's time at s (its first arrival there) [s].
  double TimeAt(double s) const { return At(t_, s); }
  // The stand nearest to `position` within `reach` metres: where the log comes to rest and
  // stays (rows that do not advance, at most 0.3 m/s); false if none. The arrival and departure
  // are refined between the samples as a constant deceleration to rest and acceleration from it:
  // arrival = t_{k−1} + 2 (s_k − s_{k−1})/v_{k−1}, departure = t_{j+1} − 2 (s_{j+1} − s_j)/v_{j+1}
  // (each clamped to its sample interval), with k the first row at rest and j the last.
  bool StandNear(double position, double reach, double* arrival, double* departure) const;
  // The gear of the row at or before s (0 if the log has none).
  int GearAt(double s) const;
  double start() const { return s_.front(); }
  double end() const { return s_.back(); }
  bool has_gear() const { return !gear_.empty(); }

 private:
  double At(const std::vector<double>& y, double s) const;
  std::vector<double> s_, v_, p_, gear_, t_;
  std::vector<double> depart_;  // the time of the last row at s_[k] (t_[k] if it moved on)
};

// Which closed loop predicts, with its parameters.
struct Predictor {
  int driver = 1;     // 1, 2 or 3
  ClosedLoop loop;    // #1, #2
  Driver3Loop loop3;  // #3
  double ds = 1.0;    // grid step [m]
  // The start state from the log's mean v and p over the past window [s0 − w, s0] (sampled
  // every metre) instead of their values at s0: a causal filter of a noisy log's states. 0: none.
  double start_window = 0.0;  // w [m]
  double speed_floor = kDefaultSpeedFloor;

  // The parameters as a driver file.
  DriverFile AsDriverFile() const;
  // Sets the driver's parameters from `file` (file.driver must equal `driver`).
  void Apply(const DriverFile& file);
};

struct HorizonFigures {
  double horizon = 0.0;  // [m]
  int starts = 0;
  double v_rmse = 0.0, tau_rmse = 0.0, tau100_rmse = 0.0, work_error_rms = 0.0;
  double v0_rmse = 0.0, vlim_rmse = 0.0;  // yardsticks
};

// The figures over the stretches within kStopReach of a stop (`at_stops`) and the stop and launch
// times: the predicted arrival at rest and departure against the log's (MeasuredDrive::
// StandNear within 10 m of the stop), both from the start's own time (t = 0 at s0). A stop at s0
// itself counts for the departure only (its arrival is 0 in both).
struct StopFigures {
  int stops = 0;           // stops predicted and found in the log
  int unmatched = 0;       // stops predicted with no stand of the log near them
  std::size_t points = 0;  // grid points within kStopReach of a stop
  double v_rmse = 0.0, tau_rmse = 0.0;
  double stop_time_rmse = 0.0;    // RMS of t_pred − t_log at the arrival [s]
  double launch_time_rmse = 0.0;  // at the departure [s]
  double stop_time_mean = 0.0, launch_time_mean = 0.0;  // mean errors (bias) [s]
};
inline constexpr double kStopReach = 300.0;  // [m]

// One start's prediction with the log at its rows (`evaluate --traces`).
struct StartTrace {
  double s0 = 0.0;
  std::vector<double> s, t, v, tau, p, gear, vlim;             // predicted (gear: #3, else 0)
  std::vector<double> t_log, v_log, tau_log, p_log, gear_log;  // the log (t from its time at s0)
};

// One start's figures over the full horizon (for --out starts.csv).
struct StartFigures {
  double s0 = 0.0;
  double v_rmse = 0.0, tau_rmse = 0.0, tau100_rmse = 0.0;
  double work_log = 0.0, work_predicted = 0.0;  // [J]
  std::size_t shifts = 0;
};

struct Evaluation {
  HorizonFigures overall;          // at the requested horizon
  std::vector<HorizonFigures> at;  // at 1, 3, 10 km where ≤ the horizon
  std::vector<StartFigures> per_start;
  StopFigures at_stops;  // closed loop #3: the stretches around its stops
  int skipped_stop = 0;  // #1, #2: horizons holding a stop (or a plan cut, or past the log's
                         // end); #3: only the plan cut by the road's end or past the log's end
  int failed = 0;        // predictions stopped early
};

// The white-noise deviation of a sampled signal x from its second differences, √(mean(Δ²x)²/6):
// the second difference of white noise of deviation σ has variance 6σ², while a smooth signal's is
// about v̈Δt², small at a log's step except at the jumps of the acceleration (gear shifts).
// Measured: the plant's noise-free 0.1 s log 0.0009 m/s, VECTO's 1 s trace 0.028 m/s, the same
// trace with Table 6.3's speed noise 0.50 m/s. Zero for fewer than three samples.
double WhiteNoiseDeviation(const std::vector<double>& x);

// Above this speed noise [m/s] `evaluate` and `fit-predictor` warn that starts from one sample
// (`--start-window 0`) carry it: a fifth of Table 6.3's σ_v, 3.6× VECTO's noise-free figure.
inline constexpr double kNoisySpeed = 0.1;

// The starts s_k = from + k·every with s_k + horizon ≤ to (from/to clamped to the log).
std::vector<double> StartPositions(const MeasuredDrive& drive, double from, double to, double every,
                                   double horizon);

// `reference`, if not null, is the drive the predictions are compared with (e.g. the noise-free
// truth of a noisy log); the starts are always taken from `drive`.
// `traces`, if not null, receives each start's prediction and the log at its rows (in the order
// of per_start).
Evaluation EvaluatePredictor(const Road& road, const Predictor& predictor,
                             const MeasuredDrive& drive, const std::vector<double>& starts,
                             double horizon, const MeasuredDrive* reference = nullptr,
                             std::vector<StartTrace>* traces = nullptr);

// One prediction from the drive's state at plan.s.front(), exactly as EvaluatePredictor makes
// each of its predictions (the start state from the log, the start window, the log's gear for
// #3), into `out` (and, for #3, `trace` if not null). `integrator` runs closed loop #3; #1 and #2
// ignore it. For a figure of one stretch.
const PredictionSummary& PredictFromDrive(const RoadPlan& plan, const Predictor& predictor,
                                          const MeasuredDrive& drive, Driver3Integrator* integrator,
                                          Prediction* out, Driver3Trace* trace = nullptr);

struct PredictorFit {
  Predictor predictor;            // with the fitted parameters
  std::vector<std::string> keys;  // the parameters fitted (driver-file keys)
  std::vector<std::string> held;  // default parameters held because the drive cannot identify them
  double cost = 0.0;              // at the optimum
  int evaluations = 0;
  Evaluation training;  // the evaluation on the training starts
};

// A parameter the fit can free: its driver-file key, fitted as log x (gains) or as x, clamped
// to [low, high], with the initial simplex's step (in log x or x).
struct FitParameter {
  std::string key;
  bool logarithmic = false;
  double low = 0.0, high = 0.0, step = 0.0;
};

// The parameters driver `driver` can fit: #1, #2: Kp, Ki, pmax; #3: Kp, Ki, overspeed,
// coast_deceleration, brake_deceleration, acceleration_limit, preview_distance,
// brake_time_constant.
const std::vector<FitParameter>& FitParameterTable(int driver);
// The parameters fitted when none are named: #1, #2: Kp, Ki, pmax; #3: Kp, Ki, overspeed,
// coast_deceleration, brake_deceleration.
std::vector<std::string> DefaultFitKeys(int driver);

// The lower limits ahead that the training starts' horizons (those that run) hold, each counted
// once, that closed loop #3's preview must slow for over at least one 100 m bin of the torque
// means: a drop v_b → v_a > 0 of the limit with (v_b² − v_a²)/(2 min(a_coast, a_brake)) ≥ 100 m.
// 0 if the preview is off.
int PreviewDrops(const Road& road, const Predictor& predictor, const MeasuredDrive& drive,
                 const std::vector<double>& starts, double horizon);

// Output-error fit by Nelder–Mead of the driver's parameters `keys` (an unknown key is an
// OptionError), the others held as `initial` gives them, to
//   J = (v_rmse / 0.25)² + (tau100_rmse / 550)² + (work_error_rms / 0.025)²
// (each figure scaled by the target for it), from `initial`. With `keys` empty,
// DefaultFitKeys, less what the drive cannot identify: #3's coasting and braking decelerations
// are held (PredictorFit::held) when PreviewDrops is 0 — the cost then depends on them only
// through the small drops and a fit moves them freely (VECTO's first half: 0.5 → 0.96 m/s² for
// a 0.3 % lower cost, and 553 instead of 482 Nm on the second half).
PredictorFit FitPredictor(const Road& road, const Predictor& initial, const MeasuredDrive& drive,
                          const std::vector<double>& starts, double horizon,
                          int max_evaluations = 600, const std::vector<std::string>& keys = {});

}  // namespace longhaul::prediction
