// One MHE window solved as the full NLP (3.16)–(3.17) by Ipopt (interior point, filter line
// search, MUMPS), through the thin TNLP adapter of estimation/ipopt/window_nlp.h.
//
// Ipopt is configured once at construction: "sb yes" and "print_level 0" (silent),
// "linear_solver mumps", "tol" and "constr_viol_tol" from the options, "bound_relax_factor 0"
// (the bounds C_roll ≥ 0, CdAf ≥ 0 exactly, not relaxed by 1e-8), "hessian_approximation" exact
// or limited-memory, and "nlp_scaling_method user-scaling" with every variable and constraint in
// units of its deviation (WindowNlp::get_scaling_parameters): under the strong arrival of a long
// run (Π ≈ 1e7–1e9 on C_roll) Ipopt's default gradient-based scaling leaves round-off in the dual
// infeasibility near tol and stops with Search_Direction_Becomes_Too_Small (38 of 5931 windows
// of a 600 s log); scaled, none does. Each Solve() starts from *z (primal only).
//
// Status: Ipopt's ApplicationReturnStatus onto the common summary —
//   Solve_Succeeded, Solved_To_Acceptable_Level          → kConverged (the latter with a message)
//   Maximum_Iterations_Exceeded, Maximum_CpuTime_Exceeded → kMaxIterations
//   Restoration_Failed, Search_Direction_Becomes_Too_Small → kLineSearchFailed
//   Error_In_Step_Computation                            → kSingularKkt
//   Invalid_Number_Detected                              → kNonFinite
//   anything else (infeasible, diverging, internal errors) → kBackendFailure
// with backend.status_code the ApplicationReturnStatus and backend.status_text its name.
// A failed solve leaves *z at the last point Ipopt reported, if it is finite.
#pragma once

#include <memory>

#include "estimation/window_solver.h"

namespace longhaul {

// The name of an Ipopt ApplicationReturnStatus value ("Solve_Succeeded", ...).
const char* IpoptStatusName(int application_return_status);
// Its mapping onto the common status (above).
SolverStatus FromIpoptStatus(int application_return_status);

class IpoptWindowSolver final : public WindowSolver {
 public:
  // Throws OptionError if the options are invalid or Ipopt rejects them.
  IpoptWindowSolver(int horizon, int num_parameters, const IpoptOptions& options = {});
  ~IpoptWindowSolver() override;

  WindowSolverKind kind() const override { return WindowSolverKind::kIpopt; }
  SolverSummary Solve(const MheWindow& window, MheVariables* z) override;

  const IpoptOptions& options() const { return options_; }

 private:
  struct Application;
  IpoptOptions options_;
  int horizon_;
  int num_parameters_;
  std::unique_ptr<Application> application_;
};

}  // namespace longhaul
