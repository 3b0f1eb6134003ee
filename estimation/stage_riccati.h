// Solvers of the stage-structured QP (problems/stage_qp.h): the Riccati recursion that the RTI
// uses, and a dense reference that assembles the whole KKT system for tests.
//
// Backward (k = N−1..0), with the cost-to-go V_{k+1}(ξ) = ½ξᵀP_{k+1}ξ + p_{k+1}ᵀξ, P_N = H_N,
// p_N = g_N, and H_k = [H_ξξ H_ξu; H_uξ H_uu], g_k = (g_ξ, g_u):
//   r = P c + p,  Q_uu = H_uu + BᵀPB,  Q_uξ = H_uξ + BᵀPA,  Q_ξξ = H_ξξ + AᵀPA
//   q_u = g_u + Bᵀr,  q_ξ = g_ξ + Aᵀr
//   K_k = −Q_uu⁻¹Q_uξ,  k_k = −Q_uu⁻¹q_u,  P_k = Q_ξξ + Q_uξᵀK_k,  p_k = q_ξ + Q_uξᵀk_k
// then Δξ_0 = −P_0⁻¹p_0 and forward Δu_k = K_kΔξ_k + k_k, Δξ_{k+1} = AΔξ_k + BΔu_k + c_k.
// P_0 is the information on ξ_0 with every other variable minimized out; its inverse is the
// covariance of ξ_0, whose parameter block is the null-space covariance (3.33) of the estimate.
// This is the same recursion as the truck window's Riccati back end (kkt_riccati.cc), written for
// dense stage blocks; O(N), nothing allocated after construction.
// Two inputs and 4 to 6 states (the driver window: (s, v, I) and 1 to 3 gains) take a path whose
// blocks have their sizes at compile time (issue 14: the dynamic-size blocks cost 6x the
// instructions); other sizes the same recursion with run-time sized blocks. Both are the same
// algebra in the same order, so they agree to rounding (tests/estimation/test_driver_mhe.cc).
#pragma once

#include <vector>

#include "estimation/kkt.h"
#include "problems/stage_qp.h"

namespace longhaul {

// Sizes *step for qp's stages unless it already has their sizes (a solve then allocates nothing).
inline void ResizeStepFor(const StageQp& qp, StageStep* step) {
  if (static_cast<int>(step->dxi.size()) != qp.horizon + 1 ||
      (qp.horizon > 0 && step->du[0].size() != qp.input_size) ||
      step->dxi[0].size() != qp.state_size) {
    step->Resize(qp);
  }
}

class StageRiccatiSolver {
 public:
  StageRiccatiSolver() = default;

  // Solves `qp` into *step (resized if its sizes differ). kSingular if a Q_uu or P_0 is not
  // positive definite, kNonFinite on a NaN or an infinity.
  KktStatus Solve(const StageQp& qp, StageStep* step);

  // The recursion with run-time sized blocks (any sizes; the reference of the fixed-size path).
  KktStatus SolveDynamic(const StageQp& qp, StageStep* step);

  // After a successful Solve: P_0, the information on ξ_0.
  const StageStateMatrix& initial_information() const { return information_; }

 private:
  KktStatus Backward(const StageQp& qp);
  template <int Nx>
  KktStatus SolveFixed(const StageQp& qp, StageStep* step);

  std::vector<StageMatrix> feedback_;  // K_k (input rows × state columns, in a StageMatrix)
  std::vector<StageInputVector> feedforward_;
  StageStateMatrix information_;
  StageStateVector linear_;
  std::vector<double> gains_;  // the fixed-size path's K_k, k_k, stage by stage
};

// The reference: the KKT matrix of the whole QP, variables (ξ_0, u_0, …, u_{N−1}, ξ_N) and one
// multiplier per dynamics row, factorized by dense LU with partial pivoting (the thesis's
// baseline). O(N³); for tests and the benchmark's baseline.
KktStatus SolveStageQpDense(const StageQp& qp, StageStep* step);

}  // namespace longhaul
