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
// Q_uu⁻¹ = adj(Q_uu)/det, adj(Q_uu) = [q_11 −q_10; −q_10 q_00], det = q_00 q_11 − q_10²,
//   K_k = −Q_uu⁻¹Q_uξ,  k_k = −Q_uu⁻¹q_u,  P_k = Q_ξξ + Q_uξᵀK_k,  p_k = q_ξ + Q_uξᵀk_k,
// StageRiccatiSolver's formulas, with one division on the path from P_{k+1} to P_k (a Cholesky
// factor puts two square roots and two divisions in series).
//
// Issue 14 (the speed of the RTI step): in the AVX2 + FMA version the recursion runs on vectors
// of four doubles (the columns of P, W = [A B]ᵀP and Q, padded to whole vectors; G's three rows
// by a 4 × 4 transpose of A's and B's columns), every product a multiply-add of a column by an
// entry broadcast from memory (loads, not shuffles: the shuffles were Zen 3's bottleneck):
// Q = H + W[A B], q = g + Wc + [A B]ᵀp, then P_k = Q_ξξ − Q_ξu(adj(Q_uu)Q_uξ)/det column by
// column (the division last on the path). Every column of Q and P is formed whole, so they are
// symmetric to rounding (P_0 leaves by its upper triangle: symmetric exactly). The baseline
// version (any x86-64) is the scalar recursion of before, by the products above on upper
// triangles (P_k mirrored: symmetric exactly; on SSE2 the vectors' shuffles cost more than they
// save). The forward pass is StageRiccatiSolver's, its Δρ terms (the same at every stage) off
// the path from Δx_k to Δx_{k+1}; P_0 (the information on ξ_0, for the covariance) is
// StageRiccatiSolver's. Both passes are compiled for AVX2 + FMA (x86-64-v3) and for the baseline,
// and the first is chosen at run time where the CPU has both (DriverRiccatiSolver(true): the
// baseline, for tests). Nothing allocated after the first solve of a size; O(N). Other shapes
// (not 3 + n_ρ states and 2 inputs) go to StageRiccatiSolver.
#pragma once

#include <vector>

#include "estimation/stage_riccati.h"

namespace longhaul {

class DriverRiccatiSolver {
 public:
  // baseline_version: the baseline version of the passes even where the CPU has AVX2 and FMA.
  explicit DriverRiccatiSolver(bool baseline_version = false);

  static constexpr int kDynamicStates = 3;
  static constexpr int kInputs = 2;

  // Solves `qp` into *step (resized if its sizes differ). kSingular if a Q_uu or P_0 is not
  // positive definite, kNonFinite on a NaN or an infinity.
  KktStatus Solve(const StageQp& qp, StageStep* step);

  // After a successful Solve: P_0, the information on ξ_0.
  const StageStateMatrix& initial_information() const { return information_; }

  // The version of the passes that Solve runs: "avx2, fma" or "baseline".
  const char* instruction_set() const { return avx2_fma_ ? "avx2, fma" : "baseline"; }

 private:
  template <int Np>
  KktStatus SolveFixed(const StageQp& qp, StageStep* step);

  StageRiccatiSolver general_;  // other shapes
  std::vector<double> gains_;   // K_k by rows, k_k, stage by stage (padded to vectors)
  StageStateMatrix information_;
  bool avx2_fma_;  // the AVX2 + FMA version of the passes
};

}  // namespace longhaul
