// One MHE window (3.17) solved by Ceres (Levenberg-Marquardt), in one of two formulations
// (estimation/ceres/window_residuals.h has the residuals):
//
//  - single shooting ("ceres", exact): variables x_0, u_0..u_{N−1} and ρ; the states follow from
//    x_{k+1} = F(x_k, u_k, ρ), so the dynamics (3.16) hold exactly and
//      min Σ_k ‖Q_x^{1/2}(x_k(x_0, u, ρ) − x^m_k)‖² + Σ_k ‖Q_u^{1/2}(u_k − u^m_k)‖² + ‖R(ξ_0 − ξ̄)‖²
//    is (3.17) with the states eliminated: its optimum is the SQP's. The Jacobian is dense
//    (x_k depends on every earlier input), solved by DENSE_QR: O(N³) per iteration.
//  - multiple shooting with process noise ("ceres-ms"): variables x_0..x_N, u and ρ; the
//    dynamics become residuals diag(1/σ_w)(x_{k+1} − F(x_k, u_k, ρ)), i.e. the objective gains
//    Σ_k ‖w_k‖²_{diag(1/σ_w²)} for a process noise w_k. Its optimum tends to the exact one as
//    σ_w → 0 (the defects shrink as σ_w², a penalty method). The Jacobian is banded plus the ρ
//    columns, solved by SPARSE_NORMAL_CHOLESKY with SuiteSparse (CHOLMOD): O(N) per iteration.
// Both: R with RᵀR = Π from a pivoted LDLT (Π may be only semi-definite); lower bounds C_roll ≥ 0
// and CdAf ≥ 0 through Ceres' parameter bounds (an initial guess below a bound is moved onto
// it). Ceres projects its steps onto the bounds, which stalls when a bound is active at the
// optimum (the step keeps pointing out of the box); so a parameter that ends on its bound is
// then held there (a SubsetManifold) and the others solved again, and if J decreases into the
// box there (∂J/∂ρ_j < 0, the bound was not active) once more with all free: an active-set
// step that ends on the optimum of the bounded problem. ceres-ms starts, by default, from the
// states simulated from x_0 (CeresOptions::simulate_initial_states). The Ceres problem is built
// once at construction; Solve() copies the window's data and the initial guess in, so the solver
// can be reused for every window of a run.
//
// The summary: initial_cost is J of (3.13) at the point Ceres starts from (single shooting: with
// the simulated states), final_cost is J at the solution (multiple shooting: without the defect
// penalty; max_defect says how far from (3.16) it is). Ceres' TerminationType maps onto the
// status: CONVERGENCE → kConverged, NO_CONVERGENCE → kMaxIterations, FAILURE → kBackendFailure
// (kNonFinite if the objective at the start or the end is not finite); backend.status_text is
// Ceres' message.
#pragma once

#include <memory>

#include "estimation/window_solver.h"

namespace longhaul {

class CeresWindowSolver final : public WindowSolver {
 public:
  // Throws OptionError if the options are invalid.
  CeresWindowSolver(int horizon, int num_parameters, const CeresOptions& options = {});
  ~CeresWindowSolver() override;

  WindowSolverKind kind() const override;
  SolverSummary Solve(const MheWindow& window, MheVariables* z) override;

  const CeresOptions& options() const { return options_; }

 private:
  struct Problem;
  // The problem's variables as a window point (single shooting: with the states it simulates).
  MheVariables Point(const MheWindow& window) const;
  // One Ceres run, its counts added to `summary` and its termination taken as the status.
  void Run(SolverSummary* summary);
  // The parameters that ended on their bound held there and the rest solved again (see above).
  void HoldActiveBounds(const MheWindow& window, SolverSummary* summary);

  CeresOptions options_;
  int horizon_;
  int num_parameters_;
  std::unique_ptr<Problem> problem_;
};

}  // namespace longhaul
