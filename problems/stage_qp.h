// A stage-structured quadratic program: the Gauss-Newton subproblem (3.6) of any moving-horizon
// window whose states, inputs and constant parameters are coupled only stage by stage.
//
// With the augmented state ξ_k = (x_k, ρ) (the parameters are states of zero dynamics, as the
// thesis ties ρ_{k+1} = ρ_k in (3.16) and (4.21)) and the inputs u_k, the subproblem in the steps
// (Δξ, Δu) is
//
//   min  Σ_{k<N} [ ½ w_kᵀ H_k w_k + g_kᵀ w_k ] + ½ Δξ_Nᵀ H_N Δξ_N + g_Nᵀ Δξ_N,  w_k = (Δξ_k, Δu_k)
//   s.t. Δξ_{k+1} = A_k Δξ_k + B_k Δu_k + c_k,  k = 0..N−1,
//
// where H_k = J_kᵀJ_k and g_k = J_kᵀr_k come from the stage residuals r_k(ξ_k, u_k) (dense: a
// residual may couple a state, an input and a parameter, as the driver's power does), the arrival
// cost is part of stage 0, and c_k = F(ξ̄_k, ū_k) − ξ̄_{k+1} is the dynamics defect. The truck
// window (mhe_window.h) is the special case with diagonal weights.
//
// Every block is bounded in size, so a StageQp lives in preallocated vectors and filling it
// allocates nothing.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace longhaul {

inline constexpr int kMaxStageState = 6;  // ξ = (x, ρ): up to 3 states and 3 parameters
inline constexpr int kMaxStageInput = 2;
inline constexpr int kMaxStageVariables = kMaxStageState + kMaxStageInput;

using StageStateVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStageState, 1>;
using StageStateMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStageState, kMaxStageState>;
using StageInputVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStageInput, 1>;
using StageInputMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStageState, kMaxStageInput>;
using StageVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStageVariables, 1>;
using StageMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStageVariables,
                                  kMaxStageVariables>;

struct StageQp {
  int horizon = 0;                     // N
  int state_size = 0;                  // dim ξ
  int input_size = 0;                  // dim u
  std::vector<StageMatrix> hessian;    // H_k over w_k = (Δξ_k, Δu_k), k = 0..N−1
  std::vector<StageVector> gradient;   // g_k
  StageStateMatrix terminal_hessian;   // H_N
  StageStateVector terminal_gradient;  // g_N
  std::vector<StageStateMatrix> A;     // ∂F/∂ξ
  std::vector<StageInputMatrix> B;     // ∂F/∂u
  std::vector<StageStateVector> c;     // defects

  // All blocks sized and zero.
  void Resize(int horizon, int state_size, int input_size) {
    this->horizon = horizon;
    this->state_size = state_size;
    this->input_size = input_size;
    const int nw = state_size + input_size;
    hessian.assign(horizon, StageMatrix::Zero(nw, nw));
    gradient.assign(horizon, StageVector::Zero(nw));
    terminal_hessian = StageStateMatrix::Zero(state_size, state_size);
    terminal_gradient = StageStateVector::Zero(state_size);
    A.assign(horizon, StageStateMatrix::Zero(state_size, state_size));
    B.assign(horizon, StageInputMatrix::Zero(state_size, input_size));
    c.assign(horizon, StageStateVector::Zero(state_size));
  }
};

// The solution of a StageQp: Δξ_k (k = 0..N) and Δu_k (k = 0..N−1).
struct StageStep {
  std::vector<StageStateVector> dxi;
  std::vector<StageInputVector> du;

  void Resize(const StageQp& qp) {
    dxi.assign(qp.horizon + 1, StageStateVector::Zero(qp.state_size));
    du.assign(qp.horizon, StageInputVector::Zero(qp.input_size));
  }
};

}  // namespace longhaul
