// One window of the truck-parameter MHE (3.17), defined without solving it.
//
// Samples k = K..K+N of the log, N = horizon. Decision variables z: the states x_k = (s_k, v_k),
// k = 0..N, the inputs u_k = (τ_k, θ_k), k = 0..N−1, and the estimated parameters ρ ⊆ {m, C_roll,
// CdAf, W} in window units (m / kMassUnit, the others as they are: problems/truck_parameters.h),
// constant over the window (the thesis writes one ρ_k per stage tied by ρ_{k+1} = ρ_k,
// (3.16); here ρ is stored once, which is the same problem). The parameters not estimated stay at
// the truck file's values.
//
//   Dynamics (3.16), forward Euler (2.5) of (2.4s) with the log's step Δt:
//     x_{k+1} = F_k(x_k, u_k, ρ) = x_k + Δt·f(x_k, τ_k, θ_k; ρ, φ_k)
//   with φ_k the fraction of step k during which the truck rolls (models/truck.h, issue 21: 0
//   where it stands, so that F_k = (s_k + Δt v_k, v_k) carries nothing of ρ), from the log's
//   rolling_fraction column or, without one, the standstill rule (problems/model_sampling.h).
//   Objective (3.13), exactly:
//     J(z) = Σ_{k<N} [(s_k−s^m_k)²/σ_s² + (v_k−v^m_k)²/σ_v² + (τ_k−τ^m_k)²/σ_τ² +
//     (θ_k−θ^m_k)²/σ_θ²]
//            + (s_N−s^m_N)²/σ_s² + (v_N−v^m_N)²/σ_v² + A(ξ_0)
//   with stage weights Q = diag(1/σ²) from the noise deviations (3.35) and the arrival cost
//     A(ξ_0) = (ξ_0 − ξ̄)ᵀ Π (ξ_0 − ξ̄),  ξ_0 = (s_0, v_0, ρ).
//   The thesis form Σ_j q_A (ρ_j − ρ̄_j)² (3.13, (3.36)) is Π = diag(0, 0, q_A): see
//   ArrivalCost::OnParameters. A full Π carries information forward between windows (the
//   "updated" arrival cost, estimation/arrival.h).
//
// Linearize() gives the quadratic subproblem (3.6) of ½J: the Gauss-Newton Hessian (exact here,
// J being quadratic in z), the gradient, and the linearized dynamics with the Jacobians of F from
// the model's own partial derivatives (models::TruckAccelerationWithPartials, one evaluation per
// stage; issue 14 replaced automatic differentiation with ceres::Jet, which the tests keep as the
// reference).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "formats/measurement_log.h"
#include "models/integrators.h"
#include "models/truck.h"
#include "problems/measurement_noise.h"
#include "problems/model_sampling.h"
#include "problems/truck_parameters.h"

namespace longhaul {

inline constexpr int kMaxEstimated = 4;                  // m, C_roll, CdAf, W
inline constexpr int kMaxAugmented = 2 + kMaxEstimated;  // ξ = (s, v, ρ)

// Sized at run time, never larger than their maximum, so they live on the stack.
using ParameterVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxEstimated, 1>;
using ParameterMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxEstimated, kMaxEstimated>;
using AugmentedVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxAugmented, 1>;
using AugmentedMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxAugmented, kMaxAugmented>;
using ParameterJacobian = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxEstimated>;

// Between the physical units of the parameters (kg for m) and the window's (m / kMassUnit): each
// entry j times or divided by WindowUnit(estimated[j]); a covariance entry (i, j) by both factors.
ParameterVector ToWindowUnits(const std::vector<TruckParameter>& estimated,
                              const ParameterVector& physical);
ParameterVector ToPhysicalUnits(const std::vector<TruckParameter>& estimated,
                                const ParameterVector& window);
ParameterMatrix CovarianceToPhysicalUnits(const std::vector<TruckParameter>& estimated,
                                          const ParameterMatrix& window);
ParameterMatrix CovarianceToWindowUnits(const std::vector<TruckParameter>& estimated,
                                        const ParameterMatrix& physical);

// A(ξ_0) = (ξ_0 − ξ̄)ᵀ Π (ξ_0 − ξ̄) on ξ_0 = (s_0, v_0, ρ).
struct ArrivalCost {
  AugmentedVector mean;         // ξ̄
  AugmentedMatrix information;  // Π, symmetric positive semi-definite

  // The thesis form (3.13): Σ_j q_j (ρ_j − ρ̄_j)², nothing on the states.
  static ArrivalCost OnParameters(const ParameterVector& prior, const ParameterVector& weights);
};

// The decision variables z of one window.
struct MheVariables {
  std::vector<Eigen::Vector2d> x;  // (s_k, v_k), k = 0..N
  std::vector<Eigen::Vector2d> u;  // (τ_k, θ_k), k = 0..N−1
  ParameterVector rho;             // the estimated parameters, in the window's order and units
};

// x_{k+1} ≈ F(x̄_k, ū_k, ρ̄) + A Δx_k + B Δu_k + E Δρ, and defect = F(x̄_k, ū_k, ρ̄) − x̄_{k+1}.
struct StageLinearization {
  Eigen::Matrix2d A;    // ∂F/∂x
  Eigen::Matrix2d B;    // ∂F/∂u
  ParameterJacobian E;  // ∂F/∂ρ
  Eigen::Vector2d defect;
};

// The quadratic subproblem (3.6) of ½J at z:  min ½ΔᵀHΔ + gᵀΔ  s.t. the linearized dynamics.
// H is block diagonal (diag(1/σ²) on every stage) plus Π on ξ_0.
struct WindowQp {
  int horizon = 0;
  int num_parameters = 0;
  std::vector<StageLinearization> dynamics;     // k = 0..N−1
  Eigen::Vector2d state_weight;                 // (1/σ_s², 1/σ_v²)
  Eigen::Vector2d input_weight;                 // (1/σ_τ², 1/σ_θ²)
  std::vector<Eigen::Vector2d> state_gradient;  // Q_x (x_k − x^m_k), k = 0..N
  std::vector<Eigen::Vector2d> input_gradient;  // Q_u (u_k − u^m_k), k = 0..N−1
  AugmentedMatrix arrival_information;          // Π
  AugmentedVector arrival_gradient;             // Π (ξ_0 − ξ̄)
};

class MheWindow {
 public:
  // Throws OptionError on a horizon < 1, dt ≤ 0, a non-positive σ, or no/too many parameters.
  MheWindow(const models::TruckParams& truck, std::vector<TruckParameter> estimated, int horizon,
            double dt, const NoiseDeviations& sigma);

  // Copies rows start..start+N of the log's t,s,v,tau,theta as the measurements, and φ_k from its
  // rolling_fraction column (or the standstill rule on v). Throws InputError if the window runs
  // past the log's end or the log is not in the model's sampling (v=instant: a log of step means
  // goes through ModelSamples first). Allocates nothing.
  void SetMeasurements(const MeasurementLog& log, std::size_t start);
  // The same from vectors (tests, constructed windows): x^m for k = 0..N, u^m for k = 0..N−1,
  // and φ_k for k = 0..N−1 (empty: rolling throughout, φ_k = 1).
  void SetMeasurements(const std::vector<Eigen::Vector2d>& states,
                       const std::vector<Eigen::Vector2d>& inputs,
                       const std::vector<double>& rolling = {});
  void SetArrival(const ArrivalCost& arrival);

  // F_k of (3.16): one forward Euler step (2.5) of (2.4s) with the parameters ρ (array of
  // num_parameters() values, window units) substituted into the truck's and stage k's rolling
  // fraction φ_k.
  template <typename T>
  models::TruckState<T> StageTransition(int k, const models::TruckState<T>& x, const T& tau,
                                        const T& theta, const T* rho) const {
    return Transition(TruckWith(rho), x, tau, theta, rolling_[k]);
  }
  // The same step for a given rolling fraction (the filters, which hold one stage).
  template <typename T>
  models::TruckState<T> Transition(const models::TruckState<T>& x, const T& tau, const T& theta,
                                   const T* rho, double rolling) const {
    return Transition(TruckWith(rho), x, tau, theta, rolling);
  }
  // The truck's parameters in the scalar T with the estimated ones replaced by ρ, and F with
  // them: Transition(x, τ, θ, ρ, φ) = Transition(TruckWith(ρ), x, τ, θ, φ), the cast done once
  // for many stages.
  template <typename T>
  models::BasicTruckParams<T> TruckWith(const T* rho) const {
    models::BasicTruckParams<T> truck = truck_.Cast<T>();
    for (int j = 0; j < num_parameters(); ++j) {
      ParameterField(truck, estimated_[j]) = rho[j] * T(WindowUnit(estimated_[j]));
    }
    return truck;
  }
  template <typename T>
  models::TruckState<T> Transition(const models::BasicTruckParams<T>& truck,
                                   const models::TruckState<T>& x, const T& tau, const T& theta,
                                   double rolling) const {
    return models::EulerStep(
        [&](double, const models::TruckState<T>& state) {
          return models::TruckDynamicsRolling(truck, state, tau, theta, rolling);
        },
        x, dt_);
  }

  // J(z) of (3.13), exactly as stated above (not halved).
  double Objective(const MheVariables& z) const;
  // max_k ‖x_{k+1} − F(x_k, u_k, ρ)‖∞: how far z is from satisfying the dynamics. F as in
  // Linearize(), with the slope's sine and cosine from models::SlopeSinCos (within an ulp of
  // Transition's library calls).
  double MaxDefect(const MheVariables& z) const;
  // The subproblem at z into *qp (sized by MakeQp); allocates nothing.
  void Linearize(const MheVariables& z, WindowQp* qp) const;

  // z with the measured states and inputs and ρ = the arrival mean's parameters (or the
  // truck's values when no arrival is set).
  MheVariables InitialGuess() const;
  WindowQp MakeQp() const;

  int horizon() const { return horizon_; }
  int num_parameters() const { return static_cast<int>(estimated_.size()); }
  double dt() const { return dt_; }
  const std::vector<TruckParameter>& estimated() const { return estimated_; }
  const models::TruckParams& truck() const { return truck_; }
  const NoiseDeviations& sigma() const { return sigma_; }
  const ArrivalCost& arrival() const { return arrival_; }
  const Eigen::Vector2d& measured_state(int k) const { return measured_states_[k]; }
  const Eigen::Vector2d& measured_input(int k) const { return measured_inputs_[k]; }
  // φ_k of stage k, k = 0..N−1.
  double rolling(int k) const { return rolling_[k]; }
  Eigen::Vector2d state_weight() const;
  Eigen::Vector2d input_weight() const;
  // The truck's current values of the estimated parameters, in window units.
  ParameterVector TruckValues() const;

 private:
  models::TruckParams truck_;
  std::vector<TruckParameter> estimated_;
  int horizon_;
  double dt_;
  NoiseDeviations sigma_;
  std::vector<Eigen::Vector2d> measured_states_;
  std::vector<Eigen::Vector2d> measured_inputs_;
  std::vector<double> rolling_;  // φ_k, k = 0..N−1
  ArrivalCost arrival_;

  // Linearize() with n_ρ = Np known at compile time.
  template <int Np>
  void LinearizeFixed(const MheVariables& z, WindowQp* qp) const;
};

}  // namespace longhaul
