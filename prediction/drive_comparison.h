// Predictions against a reference drive: how well the closed loop (5.3)/(5.6), started from the
// state of a drive (the reference plant's log, problems/plant.h), predicts that drive's speed and
// wheel torque over a horizon; and a PI driver fitted to the drive by that prediction error.
//
// Start at s0: v_0 = v(s0) of the drive, I_0 from its wheel power p(s0) by (5.9) with
// e_0 = vlim(s0) − v_0, t_0 = 0; the road plan (5.2.1) from s0 over the horizon.
// Errors on the plan's grid against the drive read at the same positions (linear in s):
//   RMSE_v = sqrt(mean over all starts and grid points of (v_pred − v_drive)²), the same for τ;
// and two naive predictions as yardsticks: the speed stays v_0, or equals the limit vlim(s).
//
// Fitted driver (FitDriverToDrive): K_p, K_i and p_max of driver #1 that minimize the mean
// squared speed error of the predictions from the training starts (an output-error fit of the
// closed loop, by Nelder–Mead on (log K_p, log K_i, p_max)). The thesis identified driver #1 open
// loop (4.11) on measured power; on a cruise controller that tracks its set speed tightly the
// speed error carries almost no information and that fit is poor (docs/results.md), so the
// study fits what the prediction is for: the speed ahead.
#pragma once

#include <string>
#include <vector>

#include "formats/measurement_log.h"
#include "formats/road.h"
#include "prediction/prediction.h"

namespace longhaul::prediction {

// y at position `at` by linear interpolation between the points (s_k, y_k), s strictly
// increasing, held at the end values outside [s_0, s_n]. The drives' columns along the road.
double InterpolateAlong(const std::vector<double>& s, const std::vector<double>& y, double at);

// A drive sampled in time, read by position (the truth columns of a plant log).
class ReferenceDrive {
 public:
  // From a log with columns s_true, v_true, tau_true, p_true; throws InputError if one is
  // missing. Rows where the truck does not advance are skipped (s must increase).
  static ReferenceDrive FromLog(const MeasurementLog& log);

  double SpeedAt(double s) const { return At(v_, s); }
  double TorqueAt(double s) const { return At(tau_, s); }
  double PowerAt(double s) const { return At(p_, s); }
  double TimeAt(double s) const { return At(t_, s); }
  double start() const { return s_.front(); }
  double end() const { return s_.back(); }

 private:
  double At(const std::vector<double>& y, double s) const;
  std::vector<double> s_, t_, v_, tau_, p_;
};

enum class IntegratorKind {
  kThesis,        // Function 1 with the clamp, as `longhaul predict --integrator thesis`
  kFast,          // the fast form (fast_integrator.h)
  kThesisSmooth,  // Function 1 with the smooth saturation (4.17), for loops identified with it
};

struct TrackingErrors {
  double horizon = 0.0;          // requested [m]
  int starts = 0;                // predictions that ran (a failed one is counted in `failed`)
  int failed = 0;                // predictions stopped by the speed floor or invalid input
  double v_rmse = 0.0;           // [m/s]
  double tau_rmse = 0.0;         // [Nm]
  double v_final_rmse = 0.0;     // at the last point of each prediction [m/s]
  double constant_v_rmse = 0.0;  // yardstick: v = v_0 throughout [m/s]
  double limit_v_rmse = 0.0;     // yardstick: v = vlim(s) [m/s]
};

// The predictions from each start (the road plan cuts each at the road's end or a stop).
TrackingErrors CompareWithDrive(const Road& road, const ClosedLoop& loop,
                                const ReferenceDrive& drive, const std::vector<double>& starts,
                                double horizon, double ds, IntegratorKind integrator);

// One prediction from s0, for figures: rows of the prediction and the drive at the same s.
struct DrivePrediction {
  Prediction predicted;
  std::vector<double> drive_v, drive_tau, drive_p;  // the drive at predicted.s
};
DrivePrediction PredictAlongDrive(const Road& road, const ClosedLoop& loop,
                                  const ReferenceDrive& drive, double s0, double horizon, double ds,
                                  IntegratorKind integrator);

struct DriveFit {
  models::DriverParams driver;  // fitted K_p, K_i, p_max (K_b, smoothness as given)
  double v_rmse = 0.0;          // the training cost's square root [m/s]
  int evaluations = 0;          // cost evaluations (each: one prediction per start)
};

// Fits K_p, K_i, p_max of driver #1 (model forced to #1) to the drive from `initial`.
DriveFit FitDriverToDrive(const Road& road, const ClosedLoop& initial, const ReferenceDrive& drive,
                          const std::vector<double>& starts, double horizon);

}  // namespace longhaul::prediction
