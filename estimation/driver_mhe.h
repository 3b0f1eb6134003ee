// Closed-loop driver identification by moving horizon estimation (Section 4.2.2, Fig. 6.19):
// the Gauss-Newton SQP and its real-time iteration on the driver window
// (problems/driver_mhe_window.h), the arrival cost, and the runner over a whole log.
//
// Each Gauss-Newton step linearizes the window (its stage QP), solves it by the Riccati recursion
// (estimation/driver_riccati.h) and updates z ← z + γΔz.
//  - Iterate(): full steps (γ = 1), one per sample in the RTI of the thesis (Section 3.3.1).
//  - Solve(): to convergence. After each step the states are re-simulated from the updated x_0,
//    inputs and parameters, so every iterate satisfies the dynamics and γ comes from an Armijo
//    backtracking on J alone (Gauss-Newton on the eliminated, single-shooting problem: the
//    Riccati step with zero defects is exactly its Gauss-Newton step).
// Convergence: the step, each variable divided by its measurement deviation (parameters in their
// relative units), is at most step_tolerance in the ∞-norm.
//
// Arrival cost, two forms as for the truck (estimation/arrival.h):
//  - fixed, the thesis form (4.19): ξ̄ = (x_1, ρ) of the previous solution, Π = diag(1/σ_x²,
//    1/σ_ρ²) unchanged: the states pulled towards the previous window's prediction, the
//    parameters towards the previous estimate.
//  - updated (the default of the augmented method): stage 0's information is marginalized into
//    the next window's arrival, an extended Kalman filter step without process noise,
//      C(w) = (ξ_0 − ξ̄)ᵀΠ(ξ_0 − ξ̄) + ‖r_0(w)‖²,  w = (ξ_0, u_0), r_0 linearized at the solution,
//      Π⁺ = (M H⁻¹ Mᵀ + Q_w)⁻¹,  ξ̄⁺ = F(w̄) + M (ŵ − w̄),  M = ∂(x_1, ρ)/∂w,  H ŵ = h,
//    with Q_w an optional random walk of the parameters (`parameter_drift`, default none).
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "estimation/driver_riccati.h"
#include "estimation/solver_summary.h"
#include "formats/measurement_log.h"
#include "problems/driver_mhe_window.h"

namespace longhaul {

struct DriverSqpOptions {
  int max_iterations = 50;
  double step_tolerance = 1e-8;
  double armijo = 1e-4;
  double backtracking_factor = 0.5;
  int max_backtracks = 30;
  // The path before issue 14, kept as the reference of the fast one (tests): the Jet
  // linearization (DriverMheWindow::LinearizeGeneric), the run-time sized recursion
  // (StageRiccatiSolver::SolveDynamic), and Objective and MaxDefect evaluated separately.
  bool reference_path = false;
};

class DriverSqpSolver {
 public:
  explicit DriverSqpSolver(const DriverSqpOptions& options = {}) : options_(options) {}

  // Iterates to convergence from *z (z is first made to satisfy the dynamics).
  SolverSummary Solve(const DriverMheWindow& window, DriverMheVariables* z);
  // Takes `steps` full Gauss-Newton steps from *z (RTI).
  SolverSummary Iterate(const DriverMheWindow& window, DriverMheVariables* z, int steps);
  // The covariance of the estimated (physical) parameters at z: the parameter block of P_0⁻¹.
  KktStatus Covariance(const DriverMheWindow& window, const DriverMheVariables& z,
                       ParameterMatrix* covariance);

  const StageQp& last_qp() const { return qp_; }
  const StageStep& last_step() const { return step_; }

 private:
  // Linearizes at z (J(z) into *cost if not null) and solves the QP into step_.
  bool ComputeStep(const DriverMheWindow& window, const DriverMheVariables& z,
                   SolverSummary* summary, double* cost);
  double ScaledStepNorm(const DriverMheWindow& window) const;
  void ApplyStep(const DriverMheWindow& window, double gamma, const DriverMheVariables& from,
                 bool resimulate, DriverMheVariables* to) const;

  DriverSqpOptions options_;
  DriverRiccatiSolver riccati_;
  StageRiccatiSolver reference_riccati_;  // options_.reference_path
  StageQp qp_;
  StageStep step_;
  DriverMheVariables trial_;
  // The saturations of the last end-of-step evaluation (Iterate), for the next linearization at
  // the same or the shifted iterate (the next step, Covariance); unused by the reference path.
  DriverSaturationMemo saturation_memo_;
};

// The thesis's fixed arrival: mean (x_1, ρ) of z, information diag(1/σ_x², weights).
DriverArrival FixedDriverArrival(const DriverMheWindow& window, const DriverMheVariables& z,
                                 const ParameterVector& parameter_information);
// The updated arrival of the window one sample later; false (and *next untouched) if the
// information is singular or not finite. `drift` is Q_w's diagonal on the scaled parameters.
bool UpdatedDriverArrival(const DriverMheWindow& window, const DriverMheVariables& z,
                          const ParameterVector& drift, DriverArrival* next);

enum class DriverArrivalMode { kFixed, kUpdated };

struct DriverMheOptions {
  DriverMheMethod method = DriverMheMethod::kAugmented;
  // The parameters estimated, in output order, and the initial driver (its estimated gains are
  // the first window's prior ρ̄ and the scale of the estimate; the others stay fixed).
  std::vector<DriverParameter> estimated = {DriverParameter::kKp, DriverParameter::kKi};
  models::DriverParams initial;
  int horizon = 50;       // N
  int iterations = 1;     // full Gauss-Newton steps per sample (RTI)
  bool converge = false;  // iterate every window to convergence instead
  // Default: updated for the augmented method, fixed (the thesis form) for the thesis method.
  DriverArrivalMode arrival = DriverArrivalMode::kUpdated;
  bool arrival_given = false;
  // σ of the first window's prior on each estimated parameter, relative to its initial value
  // (the fixed arrival keeps this weight on every window).
  double prior_relative_std = 0.2;
  // Random walk of the parameters per sample, relative σ (updated arrival only).
  double parameter_drift = 0.0;
  DriverMheSigma sigma;
  // Windows whose measured speed falls below this are skipped [m/s] ((4.2) divides by v); the
  // window after them starts afresh from its measurements, the information on the gains kept.
  double speed_floor = 1.0;
  // Every window solved by DriverSqpOptions::reference_path (tests: the fast path against it).
  bool reference_path = false;

  bool IsValid(std::string* why) const;
};

struct DriverMheSample {
  double t = 0.0;             // the window's last sample [s]
  ParameterVector estimate;   // physical K after this sample's solve
  ParameterVector deviation;  // σ from the window's covariance (NaN if unavailable)
  double integrator = 0.0;    // I at the window's end [W]
  SolverStatus status = SolverStatus::kMaxIterations;
  double step_time_us = 0.0;
  bool skipped = false;  // the window came below the speed floor and was not solved
};

struct DriverMheResult {
  std::vector<DriverMheSample> samples;
  int failed_steps = 0;
  int failed_arrival = 0;
  int skipped_windows = 0;  // below the speed floor
  std::string first_failure;
  // Every window solved and the estimates settled: over the last `settle_window` seconds each
  // estimate moved by less than `settle_tolerance` of its final value, and stayed finite.
  bool converged = false;
  double settle_window = 60.0;
  double settle_tolerance = 0.01;

  // The solved windows' step times (skipped windows left out), SummarizeTimes.
  TimeStatistics StepTimes() const;
  // The whitened residuals the fit leaves, r/σ of each channel (s, v, p — or I for the thesis
  // method —, v_ref, θ), at each solved window's newest measured stage N − 1: their RMS over the
  // solved windows. Measurements whose stated σ matches their noise give values near 1 (somewhat
  // below: the window fits part of the noise); far above, the σ is too small for the data (or the
  // model does not fit); far below, it is too large, and the weights of the other channels
  // dominate (DriverMheResidualWarnings says which).
  std::array<double, DriverMheWindow::kStageResiduals> residual_rms{};
  int residual_windows = 0;
};

// The channels of DriverMheResult::residual_rms: "s", "v", "p" (or "I"), "vref", "theta".
std::array<const char*, DriverMheWindow::kStageResiduals> DriverMheResidualNames(
    DriverMheMethod method);

// A line per channel whose residual RMS is above `factor` times its stated σ (a σ too small for
// the data, or a model that does not fit them: factor 3 weights the channel 9× too much), and one
// line naming the channels below 1/factor² of theirs (more exact than stated; the window fits part
// of the noise, so somewhat below 1 is normal), each with the --sigma the residuals suggest; none
// when every channel fits.
std::vector<std::string> DriverMheResidualWarnings(const DriverMheResult& result,
                                                   const DriverMheOptions& options,
                                                   double factor = 3.0);

// Runs the estimator over `log` (columns t, s, v, p, vref, theta). Throws InputError if the log
// is shorter than one window and OptionError for invalid options.
DriverMheResult RunDriverMhe(const MeasurementLog& log, const models::TruckParams& truck,
                             const DriverMheOptions& options,
                             const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace longhaul
