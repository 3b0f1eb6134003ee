// The back ends that solve one MHE window (3.17) to convergence, behind one interface, so that the
// same window can be handed to each and the answers compared (`solve-window`, `compare`, the
// moving-horizon runner).
//
//  - kSqp: the hand-rolled Gauss-Newton SQP with the Riccati (or dense, sparse) KKT solver
//    (estimation/sqp.h), the reference.
//  - kCeres: Ceres, exact single shooting: the states eliminated by forward simulation,
//    x_{k+1} = F(x_k, u_k, ρ) from x_0, so the unconstrained problem in (x_0, u, ρ) is (3.17)
//    exactly (estimation/ceres/ceres_window_solver.h).
//  - kCeresMultipleShooting: Ceres, multiple shooting with process noise: the states are
//    variables and the defects x_{k+1} − F(x_k, u_k, ρ) are residuals weighted by a process-noise
//    deviation σ_w; its optimum tends to the exact one as σ_w → 0.
//  - kIpopt: the full NLP (3.16)–(3.17) with the thesis's decision vector and constraints, by
//    Ipopt's interior-point method with MUMPS (estimation/ipopt/ipopt_window_solver.h).
// Every Solve() returns a SolverSummary; a failure is a status, never an exception.
#pragma once

#include <memory>
#include <string>

#include "estimation/solver_summary.h"
#include "estimation/sqp.h"
#include "problems/mhe_window.h"

namespace longhaul {

enum class WindowSolverKind {
  kSqp,                    // "sqp"
  kCeres,                  // "ceres"
  kCeresMultipleShooting,  // "ceres-ms"
  kIpopt,                  // "ipopt"
};

// The command-line name ("sqp", "ceres", "ceres-ms", "ipopt").
const char* WindowSolverName(WindowSolverKind kind);
// Throws OptionError naming the allowed values.
WindowSolverKind ParseWindowSolver(const std::string& name);
// Every kind, in the order of the list above.
inline constexpr WindowSolverKind kAllWindowSolvers[] = {
    WindowSolverKind::kSqp, WindowSolverKind::kCeres, WindowSolverKind::kCeresMultipleShooting,
    WindowSolverKind::kIpopt};

enum class CeresFormulation {
  kSingleShooting,    // "ceres": states by forward simulation, exact
  kMultipleShooting,  // "ceres-ms": states as variables, defects as weighted residuals
};

struct CeresOptions {
  // Which formulation (MakeWindowSolver sets it from the kind).
  CeresFormulation formulation = CeresFormulation::kSingleShooting;
  // ceres-ms: the deviations of the process noise w_k in x_{k+1} = F(x_k, u_k, ρ) + w_k, per step
  // [m], [m/s]. The defect residuals are w_k / σ_w. Smaller values are closer to (3.17) and
  // worse conditioned.
  double process_noise_s = 1e-3;
  double process_noise_v = 1e-4;
  // ceres-ms: start from the states simulated from x_0 with the initial u and ρ (defects zero)
  // instead of the given ones. Measured states carry defects of the order of the noise
  // (σ_s / σ_ws = 7000 deviations of the process noise), far outside the region where the
  // penalized problem is well modelled by its Gauss-Newton approximation.
  bool simulate_initial_states = true;
  // Levenberg-Marquardt iterations before Ceres reports NO_CONVERGENCE.
  int max_iterations = 200;
  // Ceres' convergence tests (Solver::Options): relative cost decrease, projected gradient
  // (∞-norm, in the units of the variables), relative step. Tight, so that the optimum agrees
  // with the SQP's to 1e-6 in the estimates.
  double function_tolerance = 1e-15;
  double gradient_tolerance = 1e-13;
  double parameter_tolerance = 1e-13;
  // Lower bounds C_roll ≥ 0, CdAf ≥ 0 and m ≥ 0 through Ceres' parameter bounds (W is free).
  bool bound_parameters = true;

  bool IsValid(std::string* why) const;
};

enum class IpoptHessian {
  kExact,          // ∇²L from nested automatic differentiation (Jet of Jet) of F
  kGaussNewton,    // the objective's Hessian only (constraint curvature dropped)
  kLimitedMemory,  // Ipopt's L-BFGS ("hessian_approximation limited-memory")
};
// "exact", "gauss-newton", "limited-memory"; ParseIpoptHessian throws OptionError.
const char* IpoptHessianName(IpoptHessian hessian);
IpoptHessian ParseIpoptHessian(const std::string& name);

struct IpoptOptions {
  // How the Hessian of the Lagrangian is formed.
  IpoptHessian hessian = IpoptHessian::kExact;
  // Ipopt's "tol" (its scaled NLP error) and the constraint violation allowed at the end
  // ("constr_viol_tol") [m, m/s].
  double tolerance = 1e-10;
  double constraint_tolerance = 1e-10;
  // Ipopt's "max_iter".
  int max_iterations = 500;
  // Lower bounds C_roll ≥ 0, CdAf ≥ 0 and m ≥ 0 as variable bounds (as for Ceres).
  bool bound_parameters = true;
  // Scale every variable and constraint by its deviation (σ of the noise, a typical magnitude
  // of each parameter) for Ipopt ("nlp_scaling_method user-scaling"); false: Ipopt's own
  // gradient-based scaling.
  bool user_scaling = true;

  bool IsValid(std::string* why) const;
};

// The options of every back end; MakeWindowSolver uses the part its kind needs.
struct WindowSolverOptions {
  SqpOptions sqp;
  CeresOptions ceres;
  IpoptOptions ipopt;

  bool IsValid(std::string* why) const;
};

class WindowSolver {
 public:
  virtual ~WindowSolver() = default;
  virtual WindowSolverKind kind() const = 0;
  // Solves `window` to convergence from *z (for kCeres only x_0, u and ρ of *z are used). On
  // success *z holds the solution (kCeres: with the simulated states); on failure the last
  // point the back end reached if it is finite, else *z unchanged. `window` must have the
  // horizon and number of parameters the solver was made for.
  virtual SolverSummary Solve(const MheWindow& window, MheVariables* z) = 0;
};

// Sizes all memory for windows of this horizon and number of parameters. Throws OptionError if
// the options are invalid.
std::unique_ptr<WindowSolver> MakeWindowSolver(WindowSolverKind kind, int horizon,
                                               int num_parameters,
                                               const WindowSolverOptions& options = {});

}  // namespace longhaul
