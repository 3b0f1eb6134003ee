// The Riccati recursion of estimation/stage_riccati.h specialized to the driver window's stage QP
// (problems/driver_mhe_window.h, issue 14): ξ = (x, ρ) with x the 3 dynamic states and ρ the
// 1 to 3 parameters, whose dynamics are the identity (4.21), and u the 2 inputs:
//
//   A_k = [A_x E; 0 I],  B_k = [B_x; 0],  c_k = (c_x, 0),  G_k = [A_x E B_x] (the x rows of [A B]).
//
// The parameter rows of A, B and c are not read: ρ_{k+1} = ρ_k by definition. With
// P = [P_xx P_xρ; P_ρx P_ρρ] and w = (x, ρ, u), the products of the recursion are
//   [A B]ᵀP[A B] = GᵀP_xxG + (GᵀP_xρ on the ρ columns) + (P_ρxG on the ρ rows) + (P_ρρ at ρ, ρ),
//   [A B]ᵀ(Pc + p) = Gᵀ(P_xx c_x + p_x) + (P_ρx c_x + p_ρ on the ρ rows),
// so one stage costs the products with the 3 × n_w block G instead of the dense (3 + n_ρ) × n_w
// one: Q = H + [A B]ᵀP[A B], q = g + [A B]ᵀ(Pc + p), then with the 2 × 2 inverse written out,
// Q_uu⁻¹ = [q_11 −q_10; −q_10 q_00]/(q_00 q_11 − q_10²) (one division on the path from P_{k+1} to
// P_k, where a Cholesky factor puts two square roots and two divisions in series),
//   K_k = −Q_uu⁻¹Q_uξ,  k_k = −Q_uu⁻¹q_u,  P_k = Q_ξξ + Q_uξᵀK_k,  p_k = q_ξ + Q_uξᵀk_k,
// StageRiccatiSolver's formulas. Only upper triangles of the symmetric Q and P_k are formed (P_k
// mirrored: symmetric exactly). The forward pass and P_0 (the information on ξ_0, for the
// covariance) are StageRiccatiSolver's. Blocks of compile-time size for each n_ρ on plain arrays;
// the backward pass is compiled for the baseline and for x86-64-v3 (AVX2 + FMA) and chosen at
// run time (target_clones). Nothing allocated after the first solve of a size; O(N). Other
// shapes (not 3 + n_ρ states and 2 inputs) go to StageRiccatiSolver.
#pragma once

#include <vector>

#include "estimation/stage_riccati.h"

namespace longhaul {

class DriverRiccatiSolver {
 public:
  static constexpr int kDynamicStates = 3;
  static constexpr int kInputs = 2;

  // Solves `qp` into *step (resized if its sizes differ). kSingular if a Q_uu or P_0 is not
  // positive definite, kNonFinite on a NaN or an infinity.
  KktStatus Solve(const StageQp& qp, StageStep* step);

  // After a successful Solve: P_0, the information on ξ_0.
  const StageStateMatrix& initial_information() const { return information_; }

 private:
  template <int Np>
  KktStatus SolveFixed(const StageQp& qp, StageStep* step);

  StageRiccatiSolver general_;  // other shapes
  std::vector<double> gains_;   // K_k, k_k, stage by stage
  StageStateMatrix information_;
};

}  // namespace longhaul
