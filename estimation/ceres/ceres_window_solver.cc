#include "estimation/ceres/ceres_window_solver.h"

#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimation/ceres/window_residuals.h"
#include "formats/errors.h"

namespace longhaul {
namespace {

using Clock = std::chrono::steady_clock;

bool IsBounded(TruckParameter parameter) {
  return parameter == TruckParameter::kRollingResistance ||
         parameter == TruckParameter::kDragArea || parameter == TruckParameter::kMass;
}

}  // namespace

// The parameter blocks live here, at fixed addresses, for the lifetime of the ceres::Problem.
struct CeresWindowSolver::Problem {
  internal::ResidualContext context;
  std::vector<Eigen::Vector2d> states;  // x_0..x_N (multiple shooting) or x_0 only
  std::vector<Eigen::Vector2d> inputs;  // u_0..u_{N−1}
  ParameterVector rho;
  ceres::Problem problem;
  ceres::Solver::Options solver_options;
};

CeresWindowSolver::CeresWindowSolver(int horizon, int num_parameters, const CeresOptions& options)
    : options_(options), horizon_(horizon), num_parameters_(num_parameters) {
  std::string why;
  if (!options_.IsValid(&why)) throw OptionError("Ceres options: " + why);
  if (horizon < 1 || num_parameters < 1 || num_parameters > kMaxEstimated) {
    throw OptionError("Ceres window solver: a horizon ≥ 1 and 1 to 3 parameters");
  }
  problem_ = std::make_unique<Problem>();
  Problem& p = *problem_;
  p.context.defect_weight = {1.0 / options_.process_noise_s, 1.0 / options_.process_noise_v};
  p.context.arrival_root = AugmentedMatrix::Zero(2 + num_parameters, 2 + num_parameters);
  const bool multiple = options_.formulation == CeresFormulation::kMultipleShooting;
  p.states.assign(multiple ? horizon + 1 : 1, Eigen::Vector2d::Zero());
  p.inputs.assign(horizon, Eigen::Vector2d::Zero());
  p.rho = ParameterVector::Zero(num_parameters);
  double* rho = p.rho.data();
  for (int k = 0; k < horizon; ++k) {
    p.problem.AddResidualBlock(internal::MakeInputResidual(&p.context, k).release(), nullptr,
                               p.inputs[k].data());
  }
  p.problem.AddResidualBlock(internal::MakeArrivalResidual(&p.context, num_parameters).release(),
                             nullptr, p.states[0].data(), rho);
  if (multiple) {
    for (int k = 0; k <= horizon; ++k) {
      p.problem.AddResidualBlock(internal::MakeStateResidual(&p.context, k).release(), nullptr,
                                 p.states[k].data());
    }
    for (int k = 0; k < horizon; ++k) {
      p.problem.AddResidualBlock(
          internal::MakeDefectResidual(&p.context, k, num_parameters).release(), nullptr,
          p.states[k].data(), p.inputs[k].data(), rho, p.states[k + 1].data());
    }
    p.solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    p.solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else {
    std::vector<double*> blocks = {p.states[0].data(), rho};
    for (int k = 0; k < horizon; ++k) blocks.push_back(p.inputs[k].data());
    p.problem.AddResidualBlock(
        internal::MakeTrajectoryResidual(&p.context, horizon, num_parameters).release(), nullptr,
        blocks);
    // Householder QR of the dense Jacobian, by LAPACK where Ceres has it (faster than Eigen's).
    p.solver_options.linear_solver_type = ceres::DENSE_QR;
    p.solver_options.dense_linear_algebra_library_type =
        ceres::IsDenseLinearAlgebraLibraryTypeAvailable(ceres::LAPACK) ? ceres::LAPACK
                                                                       : ceres::EIGEN;
  }
  p.solver_options.minimizer_type = ceres::TRUST_REGION;
  p.solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  p.solver_options.max_num_iterations = options_.max_iterations;
  p.solver_options.function_tolerance = options_.function_tolerance;
  p.solver_options.gradient_tolerance = options_.gradient_tolerance;
  p.solver_options.parameter_tolerance = options_.parameter_tolerance;
  p.solver_options.num_threads = 1;
  p.solver_options.logging_type = ceres::SILENT;
  p.solver_options.minimizer_progress_to_stdout = false;
}

CeresWindowSolver::~CeresWindowSolver() = default;

WindowSolverKind CeresWindowSolver::kind() const {
  return options_.formulation == CeresFormulation::kMultipleShooting
             ? WindowSolverKind::kCeresMultipleShooting
             : WindowSolverKind::kCeres;
}

MheVariables CeresWindowSolver::Point(const MheWindow& window) const {
  const Problem& p = *problem_;
  MheVariables point;
  point.u = p.inputs;
  point.rho = p.rho;
  if (options_.formulation == CeresFormulation::kMultipleShooting) {
    point.x = p.states;
  } else {
    internal::SimulateStates(window, p.states[0], p.inputs, p.rho, &point.x);
  }
  return point;
}

void CeresWindowSolver::Run(SolverSummary* summary) {
  Problem& p = *problem_;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(p.solver_options, &p.problem, &ceres_summary);
  summary->iterations += ceres_summary.num_successful_steps + ceres_summary.num_unsuccessful_steps;
  summary->linearize_us += 1e6 * (ceres_summary.residual_evaluation_time_in_seconds +
                                  ceres_summary.jacobian_evaluation_time_in_seconds);
  summary->kkt_us += 1e6 * ceres_summary.linear_solver_time_in_seconds;
  summary->backend.status_code = static_cast<int>(ceres_summary.termination_type);
  summary->backend.status_text = ceres::TerminationTypeToString(ceres_summary.termination_type) +
                                 std::string(": ") + ceres_summary.message;
  summary->message.clear();
  switch (ceres_summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      summary->status = SolverStatus::kConverged;
      break;
    case ceres::NO_CONVERGENCE:
      summary->status = SolverStatus::kMaxIterations;
      break;
    case ceres::FAILURE:
    case ceres::USER_FAILURE:
      summary->status = SolverStatus::kBackendFailure;
      summary->message = ceres_summary.message;
      break;
  }
}

// Active bounds (see the header): the parameters that ended on their bound are held there and the
// rest is solved again; if ∂J/∂ρ_j < 0 at a held bound (J decreases into the box: it was not
// active), the problem is solved once more with every parameter free.
void CeresWindowSolver::HoldActiveBounds(const MheWindow& window, SolverSummary* summary) {
  Problem& p = *problem_;
  std::vector<int> held;
  if (options_.bound_parameters && p.rho.allFinite()) {
    for (int j = 0; j < num_parameters_; ++j) {
      if (IsBounded(window.estimated()[j]) && p.rho(j) <= 0.0) held.push_back(j);
    }
  }
  if (!held.empty() && summary->status != SolverStatus::kBackendFailure) {
    if (static_cast<int>(held.size()) == num_parameters_) {
      p.problem.SetParameterBlockConstant(p.rho.data());
    } else {
      p.problem.SetManifold(p.rho.data(), new ceres::SubsetManifold(num_parameters_, held));
    }
    Run(summary);
    p.problem.SetParameterBlockVariable(p.rho.data());
    p.problem.SetManifold(p.rho.data(), nullptr);
    ceres::Problem::EvaluateOptions evaluate;
    evaluate.parameter_blocks = {p.rho.data()};
    double cost = 0.0;
    std::vector<double> gradient;
    bool inactive = false;
    if (p.problem.Evaluate(evaluate, &cost, nullptr, &gradient, nullptr)) {
      for (int j : held) inactive = inactive || gradient[j] < 0.0;
    }
    if (inactive) Run(summary);
    std::string active;
    for (int j : held) {
      if (p.rho(j) <= 0.0) active += std::string(" ") + ParameterName(window.estimated()[j]);
    }
    if (!active.empty()) {
      summary->message += (summary->message.empty() ? "" : "; ") +
                          ("bound active at the solution:" + active + " = 0");
    }
  }
}

SolverSummary CeresWindowSolver::Solve(const MheWindow& window, MheVariables* z) {
  const auto start = Clock::now();
  if (window.horizon() != horizon_ || window.num_parameters() != num_parameters_ ||
      static_cast<int>(z->x.size()) != horizon_ + 1 || static_cast<int>(z->u.size()) != horizon_ ||
      z->rho.size() != num_parameters_) {
    throw std::invalid_argument("CeresWindowSolver::Solve: the window's sizes do not match");
  }
  Problem& p = *problem_;
  const bool multiple = options_.formulation == CeresFormulation::kMultipleShooting;
  SolverSummary summary;
  summary.solver = WindowSolverName(kind());
  summary.backend.name = multiple ? "SPARSE_NORMAL_CHOLESKY (SuiteSparse)"
                                  : std::string("DENSE_QR (") +
                                        ceres::DenseLinearAlgebraLibraryTypeToString(
                                            p.solver_options.dense_linear_algebra_library_type) +
                                        ")";
  auto elapsed = [&] {
    return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  };

  p.context.window = &window;
  if (!internal::ArrivalSquareRoot(window.arrival().information, &p.context.arrival_root)) {
    summary.status = SolverStatus::kBackendFailure;
    summary.message = "the arrival information Π is not symmetric positive semi-definite";
    summary.time_us = elapsed();
    return summary;
  }
  // The start, projected onto the bounds.
  for (int k = 0; k < static_cast<int>(p.states.size()); ++k) p.states[k] = z->x[k];
  for (int k = 0; k < horizon_; ++k) p.inputs[k] = z->u[k];
  p.rho = z->rho;
  for (int j = 0; j < num_parameters_; ++j) {
    const bool bounded = options_.bound_parameters && IsBounded(window.estimated()[j]);
    if (bounded) {
      p.rho(j) = std::max(p.rho(j), 0.0);
      p.problem.SetParameterLowerBound(p.rho.data(), j, 0.0);
    } else {
      p.problem.SetParameterLowerBound(p.rho.data(), j, -std::numeric_limits<double>::max());
    }
  }
  if (multiple && options_.simulate_initial_states) {
    internal::SimulateStates(window, p.states[0], p.inputs, p.rho, &p.states);
  }
  // J at the start (single shooting: with the states it simulates).
  MheVariables point = Point(window);
  summary.initial_cost = window.Objective(point);
  summary.final_cost = summary.initial_cost;
  if (!std::isfinite(summary.initial_cost)) {
    summary.status = SolverStatus::kNonFinite;
    summary.message = "the objective at the initial guess is not finite";
    summary.time_us = elapsed();
    return summary;
  }

  Run(&summary);

  HoldActiveBounds(window, &summary);

  // The point reached, unless it is not finite.
  point = Point(window);
  const double cost = window.Objective(point);
  if (!std::isfinite(cost) || !point.rho.allFinite()) {
    summary.status = SolverStatus::kNonFinite;
    summary.message = "Ceres ended at non-finite values; the initial guess is kept";
  } else {
    std::swap(z->x, point.x);
    std::swap(z->u, point.u);
    z->rho = point.rho;
    summary.final_cost = cost;
    summary.max_defect = window.MaxDefect(*z);
  }
  summary.time_us = elapsed();
  return summary;
}

}  // namespace longhaul
