#include "estimation/window_solver.h"

#include <cmath>

#include "estimation/ceres/ceres_window_solver.h"
#include "estimation/ipopt/ipopt_window_solver.h"
#include "formats/errors.h"

namespace longhaul {
namespace {

// The SQP solver of estimation/sqp.h to convergence, behind the common interface.
class SqpWindowSolver final : public WindowSolver {
 public:
  SqpWindowSolver(int horizon, int num_parameters, const SqpOptions& options)
      : solver_(horizon, num_parameters, options) {}
  WindowSolverKind kind() const override { return WindowSolverKind::kSqp; }
  SolverSummary Solve(const MheWindow& window, MheVariables* z) override {
    return solver_.Solve(window, z);
  }

 private:
  SqpSolver solver_;
};

}  // namespace

const char* WindowSolverName(WindowSolverKind kind) {
  switch (kind) {
    case WindowSolverKind::kSqp:
      return "sqp";
    case WindowSolverKind::kCeres:
      return "ceres";
    case WindowSolverKind::kCeresMultipleShooting:
      return "ceres-ms";
    case WindowSolverKind::kIpopt:
      break;
  }
  return "ipopt";
}

WindowSolverKind ParseWindowSolver(const std::string& name) {
  for (WindowSolverKind kind : kAllWindowSolvers) {
    if (name == WindowSolverName(kind)) return kind;
  }
  throw OptionError("unknown window solver '" + name + "' (allowed: sqp, ceres, ceres-ms, ipopt)");
}

const char* IpoptHessianName(IpoptHessian hessian) {
  switch (hessian) {
    case IpoptHessian::kExact:
      return "exact";
    case IpoptHessian::kGaussNewton:
      return "gauss-newton";
    case IpoptHessian::kLimitedMemory:
      break;
  }
  return "limited-memory";
}

IpoptHessian ParseIpoptHessian(const std::string& name) {
  for (IpoptHessian h :
       {IpoptHessian::kExact, IpoptHessian::kGaussNewton, IpoptHessian::kLimitedMemory}) {
    if (name == IpoptHessianName(h)) return h;
  }
  throw OptionError("unknown Ipopt Hessian '" + name +
                    "' (allowed: exact, gauss-newton, limited-memory)");
}

bool CeresOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(process_noise_s > 0.0 && std::isfinite(process_noise_s)) ||
      !(process_noise_v > 0.0 && std::isfinite(process_noise_v))) {
    return fail("the process-noise deviations must be positive and finite");
  }
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    return fail("the Ceres tolerances must be non-negative");
  }
  return true;
}

bool IpoptOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(tolerance > 0.0)) return fail("the Ipopt tolerance must be positive");
  if (!(constraint_tolerance > 0.0)) return fail("the Ipopt constraint tolerance must be positive");
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  return true;
}

bool WindowSolverOptions::IsValid(std::string* why) const {
  return sqp.IsValid(why) && ceres.IsValid(why) && ipopt.IsValid(why);
}

std::unique_ptr<WindowSolver> MakeWindowSolver(WindowSolverKind kind, int horizon,
                                               int num_parameters,
                                               const WindowSolverOptions& options) {
  switch (kind) {
    case WindowSolverKind::kSqp:
      return std::make_unique<SqpWindowSolver>(horizon, num_parameters, options.sqp);
    case WindowSolverKind::kCeres:
    case WindowSolverKind::kCeresMultipleShooting: {
      CeresOptions ceres = options.ceres;
      ceres.formulation = kind == WindowSolverKind::kCeres ? CeresFormulation::kSingleShooting
                                                           : CeresFormulation::kMultipleShooting;
      return std::make_unique<CeresWindowSolver>(horizon, num_parameters, ceres);
    }
    case WindowSolverKind::kIpopt:
      break;
  }
  return std::make_unique<IpoptWindowSolver>(horizon, num_parameters, options.ipopt);
}

}  // namespace longhaul
