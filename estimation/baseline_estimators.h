// The estimators researchers compare the MHE against, on the same problem: the same log columns
// t,s,v,tau,theta, the same noise deviations (Table 6.3), the same initial values and prior weight,
// the same model (MheWindow::Transition, forward Euler (2.5) of (2.4)), and the same result type as
// the MHE (MheResult: per sample the estimate, its σ and its covariance), so that every consumer
// (CLI, study runner, metrics) treats them alike.
//
// The stochastic model behind all of them is the one whose MAP estimate the MHE objective (3.13)
// is:
//   x_{k+1} = F(x_k, u^m_k − e^u_k, ρ),   e^u_k ~ N(0, diag(σ_τ², σ_θ²))   (measured inputs are
//   noisy) y_k     = x_k + e^x_k,                 e^x_k ~ N(0, diag(σ_s², σ_v²)) ρ_0     ~ N(ρ̄,
//   diag(1/q_A))           (the arrival weight of (3.13) is the prior information) ρ_{k+1} = ρ_k +
//   e^ρ_k,                 e^ρ_k ~ N(0, Δt·diag(σ_rw²))     (default σ_rw = 0: constant)
//
//  - EKF on the augmented state ξ = (s, v, ρ): ξ̂_0 = (y_0, ρ̄), P_0 = diag(σ_s², σ_v², 1/q_A).
//    Prediction  ξ⁻ = (F(x̂, u^m, ρ̂), ρ̂),  P⁻ = Φ P Φᵀ + Γ Σ_u Γᵀ + Q_ρ,
//      Φ = [∂F/∂x ∂F/∂ρ; 0 I], Γ = [∂F/∂u; 0] from automatic differentiation (ceres::Jet) of F.
//    Update with y_{k+1} (H = [I₂ 0], R = diag(σ_s², σ_v²)) in Joseph form
//      K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹,  ξ = ξ⁻ + K(y − Hξ⁻),  P = (I − KH)P⁻(I − KH)ᵀ + KRKᵀ.
//  - UKF on the same model: the prediction by the scaled unscented transform (Julier 2002, Wan and
//    van der Merwe 2000) of the augmented vector (ξ, e^u) of dimension L = 2 + n_ρ + 2, with
//    λ = α²(L + κ) − L, sigma points ξ̂ ± √(L + λ)·(columns of the Cholesky factor), weights
//    W^m_0 = λ/(L + λ), W^c_0 = W^m_0 + 1 − α² + β, W_i = 1/(2(L + λ)). Defaults α = 1, β = 2
//    (optimal for a Gaussian prior), κ = 0: λ = 0, so no weight is negative and the covariance
//    stays positive semi-definite. The measurement is linear, so the update is the Kalman update
//    above (exact; the unscented transform of a linear map is the map).
//    Both filters are exact for a linear-Gaussian model, where they equal the Kalman filter, and
//    their final ρ̂ and P_ρρ equal the batch estimate (ρ is constant, so its filtered and smoothed
//    posteriors at the last sample coincide).
//  - Batch MAP: the full-information estimate, one MHE window (3.17) spanning the whole log
//    (horizon = rows − 1) with the arrival cost on ρ only, solved to convergence (by default the
//    Gauss-Newton SQP with the Riccati KKT solver, linear in the log's length; any window back end
//    can be named), its covariance (3.33) at the solution. ρ is constant, so the estimate and σ
//    are the same at every sample; the result holds one sample per log row k ≥ 1, all equal.
//  - RLS with multiple forgetting on the linear-in-parameters form of (2.4) (m known):
//      τ/r − m g sin θ − M v̇ = C_roll·φ_C + CdAf·[φ_A + W·φ_AW + W²·φ_AW2]
//    with the regressors read off models::ResistanceForce (it is affine in C_roll and CdAf and
//    quadratic in W, so φ_C = R(1,0,0) − R(0,0,0), φ_A = R(0,1,0) − R(0,0,0), and the W terms from
//    R(0,1,±1), exactly; test_baseline_estimators checks the identity).
//    Acceleration: never differentiated. The regression is summed over the L transitions of a
//    sliding window, Σ_j M v̇_j Δt = M (v_k − v_{k−L}) for the Euler data, i.e. both sides of the
//    equation filtered by the same boxcar of L samples (exact on noise-free data); the speed noise
//    then enters as √2·M·σ_v/(L Δt), independent between neighbouring rows.
//    How W enters: the quadratic in (v − W) expanded; the unknowns β are C_roll (regressor φ_C),
//    CdAf (φ_A, or φ_A + Wφ_AW + W²φ_AW2 when W is known), CdAf·W (φ_AW) when W is estimated
//    (with the truck's CdAf when CdAf is not), and the constant CdAf·W²·φ_AW2, which is nearly
//    collinear with φ_C = m g cos θ: it is lumped into C_roll's coefficient when C_roll is
//    estimated (bias ≤ ½ρ_a CdAf W² (1 − cos θ_max)/(m g) on C_roll) and a nuisance unknown
//    otherwise. ρ is recovered from β (W = β_AW / CdAf, C_roll = β_C − CdAf W² φ_AW2/φ_C|θ=0),
//    its covariance by the delta method (autodiff of that map).
//    Forgetting: one factor λ_j per unknown (multiple forgetting in the sense of Vahidi,
//    Stefanopoulou and Peng 2005: parameters that drift at different rates): before each update
//    P ← Λ^{-1/2} P Λ^{-1/2}; then K = Pφ/(σ_e² + φᵀPφ), β ← β + K(y − φᵀβ), P ← P − KφᵀP,
//    where P is the covariance of β and σ_e² the variance of the regression error propagated from
//    Table 6.3 (speed noise dominant). λ = 1 (the default) is recursive least squares, equal to the
//    batch least-squares solution of the regression.
//    With the mass estimated (issue 21) the left side above holds the unknown M = m + J_wheel/r²,
//    so the regression is (2.4) divided by M, with the measured acceleration on the left and the
//    inverse mass as the unknown of the tractive force, as in Vahidi, Stefanopoulou and Peng
//    (2005): with a = (v_k − v_{k−L})/(LΔt), G = g (C_roll cos θ + sin θ) (C_roll = 0 when
//    estimated), the box means of the rows and j = J_wheel/r²,
//      a + G = (1/M)·[τ/r + j·G − F_air,known] − (C_roll m/M)·g cos θ − (CdAf/M)·φ'_A − …
//    (m/M = 1 − j/M exactly), β = (1/M, C_roll·m/M, CdAf/M, CdAf·W/M, CdAf·W²/M) as the subset
//    needs; ρ from β (M = 1/β₀, m = M − j, C_roll = β_C·M/m, CdAf = β_A·M, W = β_AW/β_A), the
//    covariance by the same delta method. The noisy speed difference stays on the left, where it
//    is equation error, not in a regressor (no errors-in-variables bias); the torque noise enters
//    the regressor of 1/M at σ_τ/r per row, a relative 10⁻³ of τ/r, and is counted in σ_e².
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "estimation/mhe_runner.h"
#include "estimation/window_solver.h"
#include "formats/measurement_log.h"
#include "problems/mhe_window.h"

namespace longhaul {

enum class EstimatorMethod { kMhe, kEkf, kUkf, kRls, kBatch };
// "mhe", "ekf", "ukf", "rls", "batch"; ParseEstimatorMethod throws OptionError naming them.
const char* EstimatorMethodName(EstimatorMethod method);
EstimatorMethod ParseEstimatorMethod(const std::string& name);

// Options of the EKF and the UKF.
struct KalmanOptions {
  // The parameters estimated, in output order.
  std::vector<TruckParameter> estimated = {TruckParameter::kRollingResistance};
  // ρ̄ per estimated parameter; empty: the truck file's values.
  ParameterVector initial;
  // q_A per estimated parameter, the prior information 1/σ² on ρ (as the MHE's arrival weight,
  // Table 6.2: 0.5); empty: 0.5 each. Must be positive (a filter needs a finite prior).
  ParameterVector prior_weight;
  // σ_rw per estimated parameter: the random-walk deviation of ρ per √s [unit/√s]; empty: zero
  // (constant parameters).
  ParameterVector random_walk;
  // The noise deviations (Table 6.3).
  NoiseDeviations sigma;
  // UKF: the scaling of the sigma points (see above).
  double alpha = 1.0;
  double beta = 2.0;
  double kappa = 0.0;

  bool IsValid(std::string* why) const;
};

struct RlsOptions {
  std::vector<TruckParameter> estimated = {TruckParameter::kRollingResistance};
  ParameterVector initial;       // as KalmanOptions
  ParameterVector prior_weight;  // as KalmanOptions: the prior covariance of ρ is diag(1/q_A)
  NoiseDeviations sigma;         // for σ_e² (see above)
  // L: the transitions summed in each regression row (5 s at Δt = 0.1 s).
  int window = 50;
  // λ per estimated parameter, in (0, 1]; empty: 1 each (no forgetting). The nuisance unknown,
  // if any, takes the smallest.
  ParameterVector forgetting;

  bool IsValid(std::string* why) const;
};

struct BatchOptions {
  std::vector<TruckParameter> estimated = {TruckParameter::kRollingResistance};
  ParameterVector initial;         // ρ̄ and the starting point; empty: the truck's values
  ParameterVector arrival_weight;  // q_A; empty: 0.5 each
  NoiseDeviations sigma;
  // Who solves the window (kSqp: Gauss-Newton SQP to convergence).
  WindowSolverKind solver = WindowSolverKind::kSqp;
  WindowSolverOptions solver_options;

  bool IsValid(std::string* why) const;
};

// Each runs over the whole log and returns per sample the estimate, σ and covariance of ρ.
// Throws InputError for a log too short (fewer than 2 rows; RLS: fewer than L + 1) and
// OptionError for invalid options. A numerical failure (non-finite values, a singular
// innovation) is a sample status: the last good estimate is kept and the filter restarts from it.
MheResult RunEkf(const MeasurementLog& log, const models::TruckParams& truck,
                 const KalmanOptions& options);
MheResult RunUkf(const MeasurementLog& log, const models::TruckParams& truck,
                 const KalmanOptions& options);
MheResult RunRls(const MeasurementLog& log, const models::TruckParams& truck,
                 const RlsOptions& options);
MheResult RunBatch(const MeasurementLog& log, const models::TruckParams& truck,
                   const BatchOptions& options);

// A named estimator's whole configuration (the `estimate` command, the study runner): the method
// and the options of each; RunEstimator uses the part its method needs.
struct EstimatorConfig {
  EstimatorMethod method = EstimatorMethod::kMhe;
  MheOptions mhe;
  KalmanOptions kalman;  // ekf, ukf
  RlsOptions rls;
  BatchOptions batch;

  // Sets the parts every method shares: the parameters, ρ̄, q_A and the noise deviations.
  void SetCommon(const std::vector<TruckParameter>& estimated, const ParameterVector& initial,
                 const ParameterVector& weight, const NoiseDeviations& sigma);
};
// Throws as the method's Run function does.
MheResult RunEstimator(const EstimatorConfig& config, const MeasurementLog& log,
                       const models::TruckParams& truck);

// One EKF step as a reusable object (the benchmark times Step()); RunEkf is a loop over it.
class ExtendedKalmanFilter {
 public:
  // Throws OptionError for invalid options.
  ExtendedKalmanFilter(const models::TruckParams& truck, double dt, const KalmanOptions& options);
  // ξ̂_0 = (y_0, ρ̄), P_0 as above.
  void Reset(const Eigen::Vector2d& first_measurement);
  // Predicts with the measured input u^m = (τ, θ) over a step of which the truck rolls the
  // fraction `rolling` (2.4s; 0: it stands, the prediction keeps the state and learns nothing of
  // ρ) and updates with y = (s, v) of the next row. Returns false (state unchanged) if a value is
  // not finite or the innovation is singular.
  bool Step(const Eigen::Vector2d& input, const Eigen::Vector2d& measurement, double rolling = 1.0);
  // Sets ρ̂ and its covariance block (a restart after a failed step keeps them). The filter's
  // state and covariance are in the window's units (m / kMassUnit; problems/truck_parameters.h);
  // RunEkf converts its output to physical units.
  void SetParameters(const ParameterVector& rho, const ParameterMatrix& covariance);

  const AugmentedVector& state() const { return state_; }
  const AugmentedMatrix& covariance() const { return covariance_; }
  int num_parameters() const { return window_.num_parameters(); }

 private:
  MheWindow window_;  // for its Transition (one model for every estimator)
  KalmanOptions options_;
  ParameterVector initial_;
  AugmentedMatrix process_parameter_;  // Q_ρ, on the ρ block
  AugmentedVector state_;
  AugmentedMatrix covariance_;
};

}  // namespace longhaul
