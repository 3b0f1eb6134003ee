#include "estimation/ipopt/ipopt_window_solver.h"

#include <chrono>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <stdexcept>

#include "estimation/ipopt/window_nlp.h"
#include "formats/errors.h"

namespace longhaul {

const char* IpoptStatusName(int status) {
  switch (static_cast<Ipopt::ApplicationReturnStatus>(status)) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory:
      return "Insufficient_Memory";
    case Ipopt::Internal_Error:
      return "Internal_Error";
  }
  return "unknown Ipopt status";
}

SolverStatus FromIpoptStatus(int status) {
  switch (static_cast<Ipopt::ApplicationReturnStatus>(status)) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      return SolverStatus::kConverged;
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded:
      return SolverStatus::kMaxIterations;
    case Ipopt::Restoration_Failed:
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return SolverStatus::kLineSearchFailed;
    case Ipopt::Error_In_Step_Computation:
      return SolverStatus::kSingularKkt;
    case Ipopt::Invalid_Number_Detected:
      return SolverStatus::kNonFinite;
    default:
      break;
  }
  return SolverStatus::kBackendFailure;
}

struct IpoptWindowSolver::Application {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> ipopt;
  Ipopt::SmartPtr<internal::WindowNlp> nlp;
};

IpoptWindowSolver::IpoptWindowSolver(int horizon, int num_parameters, const IpoptOptions& options)
    : options_(options), horizon_(horizon), num_parameters_(num_parameters) {
  std::string why;
  if (!options_.IsValid(&why)) throw OptionError("Ipopt options: " + why);
  if (horizon < 1 || num_parameters < 1 || num_parameters > kMaxEstimated) {
    throw OptionError("Ipopt window solver: a horizon ≥ 1 and 1 to 3 parameters");
  }
  application_ = std::make_unique<Application>();
  application_->nlp =
      new internal::WindowNlp(horizon, num_parameters, options_.hessian, options_.bound_parameters);
  application_->ipopt = IpoptApplicationFactory();
  Ipopt::SmartPtr<Ipopt::OptionsList> list = application_->ipopt->Options();
  bool ok = list->SetStringValue("sb", "yes") && list->SetIntegerValue("print_level", 0) &&
            list->SetStringValue("linear_solver", "mumps") &&
            list->SetNumericValue("tol", options_.tolerance) &&
            list->SetNumericValue("constr_viol_tol", options_.constraint_tolerance) &&
            list->SetIntegerValue("max_iter", options_.max_iterations) &&
            // The bounds C_roll ≥ 0, CdAf ≥ 0 exactly (Ipopt relaxes them by 1e-8 by default).
            list->SetNumericValue("bound_relax_factor", 0.0) &&
            list->SetStringValue("nlp_scaling_method",
                                 options_.user_scaling ? "user-scaling" : "gradient-based") &&
            list->SetStringValue(
                "hessian_approximation",
                options_.hessian == IpoptHessian::kLimitedMemory ? "limited-memory" : "exact");
  if (!ok) throw OptionError("Ipopt rejected an option");
  const Ipopt::ApplicationReturnStatus status = application_->ipopt->Initialize();
  if (status != Ipopt::Solve_Succeeded) {
    throw OptionError(std::string("Ipopt could not be initialized: ") + IpoptStatusName(status));
  }
}

IpoptWindowSolver::~IpoptWindowSolver() = default;

SolverSummary IpoptWindowSolver::Solve(const MheWindow& window, MheVariables* z) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  if (window.horizon() != horizon_ || window.num_parameters() != num_parameters_ ||
      static_cast<int>(z->x.size()) != horizon_ + 1 || static_cast<int>(z->u.size()) != horizon_ ||
      z->rho.size() != num_parameters_) {
    throw std::invalid_argument("IpoptWindowSolver::Solve: the window's sizes do not match");
  }
  SolverSummary summary;
  summary.solver = "ipopt";
  summary.backend.name = std::string("mumps, ") + IpoptHessianName(options_.hessian) + " Hessian";
  summary.initial_cost = window.Objective(*z);
  summary.final_cost = summary.initial_cost;
  auto elapsed = [&] {
    return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  };
  if (!std::isfinite(summary.initial_cost)) {
    summary.status = SolverStatus::kNonFinite;
    summary.message = "the objective at the initial guess is not finite";
    summary.time_us = elapsed();
    return summary;
  }
  internal::WindowNlp& nlp = *application_->nlp;
  nlp.SetProblem(&window, *z);
  const Ipopt::ApplicationReturnStatus status =
      application_->ipopt->OptimizeTNLP(application_->nlp);
  summary.status = FromIpoptStatus(status);
  summary.backend.status_code = static_cast<int>(status);
  summary.backend.status_text = IpoptStatusName(status);
  if (status == Ipopt::Solved_To_Acceptable_Level) {
    summary.message = "Ipopt stopped at its acceptable level, not at tol";
  } else if (summary.status != SolverStatus::kConverged) {
    summary.message = std::string("Ipopt: ") + IpoptStatusName(status);
  }
  Ipopt::SmartPtr<Ipopt::SolveStatistics> statistics = application_->ipopt->Statistics();
  if (IsValid(statistics)) summary.iterations = statistics->IterationCount();
  if (nlp.has_solution()) {
    const MheVariables& solution = nlp.solution();
    const double cost = window.Objective(solution);
    if (std::isfinite(cost) && solution.rho.allFinite()) {
      *z = solution;
      summary.final_cost = cost;
      summary.max_defect = window.MaxDefect(*z);
    } else if (summary.usable()) {
      summary.status = SolverStatus::kNonFinite;
      summary.message = "Ipopt ended at non-finite values; the initial guess is kept";
    }
  }
  summary.time_us = elapsed();
  return summary;
}

}  // namespace longhaul
