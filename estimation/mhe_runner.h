// The moving-horizon estimator over a whole log (Section 3.2, Fig. 3.1).
//
// At every sample K ≥ N the window holds samples K−N..K. The first window starts from the
// measurements and ρ = the initial values; every later window starts from the previous solution
// shifted by one sample (the new last input from the log, the new last state predicted by F).
// Per sample it takes `iterations` full Gauss-Newton steps (RTI, Section 3.3.1; the thesis uses 1)
// or, with `converge`, iterates the SQP to convergence. After the solve the arrival cost of the
// next window is formed (estimation/arrival.h) and the covariance (3.33) of the estimate gives
// its standard deviation. A failed step is reported in the sample's status; the last good
// estimate is kept and the run goes on.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "estimation/arrival.h"
#include "estimation/kkt.h"
#include "estimation/solver_summary.h"
#include "estimation/sqp.h"
#include "estimation/window_solver.h"
#include "formats/measurement_log.h"
#include "problems/mhe_window.h"

namespace longhaul {

struct MheOptions {
  // The parameters estimated, in output order.
  std::vector<TruckParameter> estimated = {TruckParameter::kRollingResistance};
  // N: samples in the window after its first (Table 6.2: 70).
  int horizon = 70;
  // Full Gauss-Newton steps per sample (Table 6.2: 1).
  int iterations = 1;
  // Iterate each window to convergence instead (the `sqp` solver).
  bool converge = false;
  // How the arrival cost is carried forward.
  ArrivalMode arrival = ArrivalMode::kUpdated;
  // q_A per estimated parameter (Table 6.2: 0.5); empty: 0.5 for each. It weighs the window's
  // variable: for m, (m / kMassUnit)², so 0.5 is a prior σ of 14 t (problems/truck_parameters.h).
  ParameterVector arrival_weight;
  // ρ̄ of the first window per estimated parameter [physical units: kg for m]; empty: the truck
  // file's values.
  ParameterVector initial;
  // σ_rw per estimated parameter: the random walk of ρ per √s [unit/√s, kg/√s for m] applied to the
  // updated arrival (estimation/arrival.h; the EKF's KalmanOptions::random_walk); empty: zero
  // (constant parameters). Needs the updated arrival.
  ParameterVector random_walk;
  // The noise deviations behind the stage weights (3.35).
  NoiseDeviations sigma;
  // The KKT back end.
  KktBackend kkt = KktBackend::kRiccati;
  // Who solves each window: kSqp (the default) takes the RTI steps or the SQP above; any other
  // back end (Ceres, Ceres multiple shooting, Ipopt) solves every window to convergence instead
  // (`iterations` and `converge` are then unused), warm-started in the same way. The covariance
  // and the arrival update are formed at that solution in either case.
  WindowSolverKind window_solver = WindowSolverKind::kSqp;
  // Options of the Ceres and Ipopt back ends.
  WindowSolverOptions window_solver_options;

  bool IsValid(std::string* why) const;
};

struct MheSample {
  double t = 0.0;              // time of the window's last sample [s]
  ParameterVector estimate;    // ρ after this sample's solve
  ParameterVector deviation;   // its standard deviation from (3.33) (NaN if unavailable)
  ParameterMatrix covariance;  // the whole covariance (3.33) (NaN if unavailable), for the NEES
  SolverStatus status = SolverStatus::kMaxIterations;
  double step_time_us = 0.0;  // measured wall time of this sample's solve [µs]
};

struct MheResult {
  std::vector<MheSample> samples;
  int failed_steps = 0;        // samples whose solve did not succeed (estimate kept)
  int failed_arrival = 0;      // samples whose arrival update failed (previous arrival kept)
  std::string first_failure;   // the message of the first failure, if any
  double total_time_us = 0.0;  // measured wall time of the whole run [µs]
};

// Runs the estimator over `log` (columns t,s,v,tau,theta). Throws InputError if the log is
// shorter than one window and OptionError for invalid options. `progress`, if given, is called
// with (samples done, samples in all) now and then.
MheResult RunMhe(const MeasurementLog& log, const models::TruckParams& truck,
                 const MheOptions& options,
                 const std::function<void(std::size_t, std::size_t)>& progress = {});

// Median, 90th percentile and maximum of the measured per-sample solve times [µs] (the nearest-
// rank percentile; zeros for an empty result).
TimeStatistics StepTimeStatistics(const MheResult& result);

// How far the estimates of parameter j are from a known truth (constructed data): at the last
// sample and over the last third of the samples.
struct ErrorStatistics {
  double final_error = 0.0;            // estimate − truth at the last sample
  double final_deviation = 0.0;        // the reported σ there
  double mean_error_last_third = 0.0;  // mean of estimate − truth over the last third
  double rms_error_last_third = 0.0;   // root mean square of it
};
ErrorStatistics ErrorAgainstTruth(const MheResult& result, int j, double truth);

// The checks every estimator's options start with (MheOptions, KalmanOptions, RlsOptions,
// BatchOptions): 1 to kMaxEstimated parameters estimated, and no initial values or one finite
// value for each. False with the reason in *why (if not null) otherwise.
bool EstimatedAndInitialAreValid(const std::vector<TruckParameter>& estimated,
                                 const ParameterVector& initial, std::string* why);

// A sample's estimate, σ and covariance from the window's units to the physical ones (kg for m;
// problems/truck_parameters.h). Every Run* function returns physical units.
void SampleToPhysicalUnits(const std::vector<TruckParameter>& estimated, MheSample* sample);

// q_A (window units), ρ̄ (physical units) resolved from the options (defaults filled in) for
// `truck`.
ParameterVector ResolvedArrivalWeights(const MheOptions& options);
ParameterVector ResolvedInitial(const MheOptions& options, const models::TruckParams& truck);

}  // namespace longhaul
