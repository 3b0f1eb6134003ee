// Gauss-Newton SQP (3.6) and real-time iteration (Section 3.3.1) on one MHE window.
//
// Each iteration linearizes the dynamics at z (3.16), takes the Gauss-Newton Hessian of the
// objective (exact for (3.13), which is quadratic in z), solves the KKT system (3.11) with the
// chosen back end, and updates z ← z + γΔz. Solve() iterates to convergence with γ from a
// backtracking line search on the ℓ1 merit function ½J(z) + μ‖g(z)‖₁ (Nocedal & Wright,
// Algorithm 18.3, with μ raised as in their (18.36)), or with full steps. Iterate() takes a fixed
// number of full steps (γ = 1): one per sample is the RTI of the thesis.
//
// Convergence: the step, scaled by the noise deviations for states and inputs and by a typical
// magnitude for each parameter (C_roll 1e-3, CdAf 1 m², W 1 m/s), is at most step_tolerance in
// the ∞-norm, and the dynamics hold to defect_tolerance.
// A failure (singular KKT system, non-finite values) is a status in the summary; z keeps its last
// good value.
#pragma once

#include <memory>
#include <string>

#include "estimation/kkt.h"
#include "estimation/solver_summary.h"
#include "problems/mhe_window.h"

namespace longhaul {

enum class Globalization {
  kFullStep,      // γ = 1 always
  kBacktracking,  // Armijo backtracking on the ℓ1 merit function
};

struct SqpOptions {
  // Iterations of Solve() before it reports kMaxIterations.
  int max_iterations = 100;
  // Converged when the scaled step ‖Δz‖∞ ≤ this (see above).
  double step_tolerance = 1e-10;
  // ... and every dynamics defect ≤ this [m, m/s].
  double defect_tolerance = 1e-9;
  // Step length rule of Solve(); Iterate() always takes full steps.
  Globalization globalization = Globalization::kBacktracking;
  // Sufficient decrease (Armijo) constant and backtracking factor of the line search.
  double armijo = 1e-4;
  double backtracking_factor = 0.5;
  int max_backtracks = 40;
  // Which KKT back end solves (3.11).
  KktBackend kkt = KktBackend::kRiccati;

  // False, with the violated constraint in *why, if a field is out of range.
  bool IsValid(std::string* why) const;
};

class SqpSolver {
 public:
  // Sizes all memory for windows of this horizon and number of parameters. Throws OptionError if
  // the options are invalid.
  SqpSolver(int horizon, int num_parameters, const SqpOptions& options = {});

  // Iterates to convergence from *z.
  SolverSummary Solve(const MheWindow& window, MheVariables* z);
  // Takes `steps` full Gauss-Newton steps from *z (RTI). Status kMaxIterations after all steps,
  // kConverged if the convergence test passes earlier.
  SolverSummary Iterate(const MheWindow& window, MheVariables* z, int steps);

  // The covariance (3.33) of the estimated parameters, linearized at z.
  KktStatus Covariance(const MheWindow& window, const MheVariables& z, ParameterMatrix* covariance);

  const SqpOptions& options() const { return options_; }
  const WindowQp& last_qp() const { return qp_; }
  const WindowStep& last_step() const { return step_; }
  KktSolver& kkt() { return *kkt_; }

 private:
  // One linearize-and-solve; fills step_. Returns false with the status in *summary on failure.
  bool ComputeStep(const MheWindow& window, const MheVariables& z, SolverSummary* summary);
  double ScaledStepNorm(const MheWindow& window) const;
  void ApplyStep(double gamma, const MheVariables& from, MheVariables* to) const;
  SolverSummary Run(const MheWindow& window, MheVariables* z, int max_steps, bool line_search,
                    const char* name);

  SqpOptions options_;
  int horizon_;
  int num_parameters_;
  std::unique_ptr<KktSolver> kkt_;
  WindowQp qp_;
  WindowStep step_;
  MheVariables trial_;
  double merit_penalty_ = 0.0;
};

}  // namespace longhaul
