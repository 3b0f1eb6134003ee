#include "estimation/sqp.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "formats/errors.h"

namespace longhaul {
namespace {

using Clock = std::chrono::steady_clock;

double Microseconds(Clock::time_point start) {
  return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
}

// Typical magnitude of each parameter in the window's units, the unit of its step in the
// convergence test (m: one window unit, 10⁴ kg).
double ParameterScale(TruckParameter parameter) {
  switch (parameter) {
    case TruckParameter::kRollingResistance:
      return 1e-3;
    case TruckParameter::kMass:
    case TruckParameter::kDragArea:
    case TruckParameter::kWind:
      break;
  }
  return 1.0;
}

SolverStatus FromKkt(KktStatus status) {
  return status == KktStatus::kNonFinite ? SolverStatus::kNonFinite : SolverStatus::kSingularKkt;
}

}  // namespace

bool SqpOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (!(step_tolerance > 0.0)) return fail("step_tolerance must be positive");
  if (!(defect_tolerance > 0.0)) return fail("defect_tolerance must be positive");
  if (!(armijo > 0.0 && armijo < 0.5)) return fail("armijo must be in (0, 0.5)");
  if (!(backtracking_factor > 0.0 && backtracking_factor < 1.0)) {
    return fail("backtracking_factor must be in (0, 1)");
  }
  if (max_backtracks < 1) return fail("max_backtracks must be at least 1");
  return true;
}

SqpSolver::SqpSolver(int horizon, int num_parameters, const SqpOptions& options)
    : options_(options), horizon_(horizon), num_parameters_(num_parameters) {
  std::string why;
  if (!options_.IsValid(&why)) throw OptionError("SQP options: " + why);
  kkt_ = MakeKktSolver(options_.kkt, horizon, num_parameters);
  qp_.horizon = horizon;
  qp_.num_parameters = num_parameters;
  qp_.dynamics.resize(horizon);
  for (StageLinearization& stage : qp_.dynamics) stage.E.setZero(2, num_parameters);
  qp_.state_gradient.assign(horizon + 1, Eigen::Vector2d::Zero());
  qp_.input_gradient.assign(horizon, Eigen::Vector2d::Zero());
  step_.Resize(horizon, num_parameters);
  step_.lambda.reserve(horizon);
  trial_.x.assign(horizon + 1, Eigen::Vector2d::Zero());
  trial_.u.assign(horizon, Eigen::Vector2d::Zero());
  trial_.rho = ParameterVector::Zero(num_parameters);
}

bool SqpSolver::ComputeStep(const MheWindow& window, const MheVariables& z,
                            SolverSummary* summary) {
  const auto start = Clock::now();
  window.Linearize(z, &qp_);
  const auto solve = Clock::now();
  summary->linearize_us += std::chrono::duration<double, std::micro>(solve - start).count();
  const KktStatus status = kkt_->Solve(qp_, &step_);
  summary->kkt_us += Microseconds(solve);
  if (status != KktStatus::kOk) {
    summary->status = FromKkt(status);
    summary->message = KktStatusName(status);
    return false;
  }
  return true;
}

double SqpSolver::ScaledStepNorm(const MheWindow& window) const {
  const NoiseDeviations& sigma = window.sigma();
  // max_k |a_k| / σ = (max_k |a_k|) / σ exactly (rounded division by σ > 0 is monotone), so the
  // maxima are taken first and each divided once.
  double s = 0.0, v = 0.0, tau = 0.0, theta = 0.0;
  for (int k = 0; k <= horizon_; ++k) {
    s = std::max(s, std::abs(step_.dx[k](0)));
    v = std::max(v, std::abs(step_.dx[k](1)));
  }
  for (int k = 0; k < horizon_; ++k) {
    tau = std::max(tau, std::abs(step_.du[k](0)));
    theta = std::max(theta, std::abs(step_.du[k](1)));
  }
  double norm = std::max({s / sigma.s, v / sigma.v, tau / sigma.tau, theta / sigma.theta});
  for (int j = 0; j < num_parameters_; ++j) {
    norm = std::max(norm, std::abs(step_.drho(j)) / ParameterScale(window.estimated()[j]));
  }
  return norm;
}

void SqpSolver::ApplyStep(double gamma, const MheVariables& from, MheVariables* to) const {
  for (int k = 0; k <= horizon_; ++k) {
    to->x[k] = from.x[k] + gamma * step_.dx[k];
    if (k < horizon_) to->u[k] = from.u[k] + gamma * step_.du[k];
  }
  to->rho = from.rho + gamma * step_.drho;
}

SolverSummary SqpSolver::Solve(const MheWindow& window, MheVariables* z) {
  return Run(window, z, options_.max_iterations,
             options_.globalization == Globalization::kBacktracking, "sqp");
}

SolverSummary SqpSolver::Iterate(const MheWindow& window, MheVariables* z, int steps) {
  return Run(window, z, steps, false, "rti");
}

SolverSummary SqpSolver::Run(const MheWindow& window, MheVariables* z, int max_steps,
                             bool line_search, const char* name) {
  const auto start = Clock::now();
  SolverSummary summary;
  summary.solver = name;
  summary.backend.name = KktBackendName(options_.kkt);
  summary.initial_cost = window.Objective(*z);
  summary.final_cost = summary.initial_cost;
  summary.status = SolverStatus::kMaxIterations;
  if (!std::isfinite(summary.initial_cost)) {
    summary.status = SolverStatus::kNonFinite;
    summary.message = "the objective at the initial guess is not finite";
    summary.time_us = Microseconds(start);
    return summary;
  }
  merit_penalty_ = 0.0;
  // max defect of the current z, once evaluated (the convergence test and the summary share it).
  bool defect_known = false;
  double defect = 0.0;
  for (int iteration = 0; iteration < max_steps; ++iteration) {
    if (!ComputeStep(window, *z, &summary)) break;
    summary.last_step = ScaledStepNorm(window);
    double gamma = 1.0;
    if (line_search) {
      // ℓ1 merit φ(z) = ½J(z) + μ‖g(z)‖₁ and its directional derivative along Δz.
      double gradient_step = 0.0, curvature = 0.0, defect_norm = 0.0;
      for (int k = 0; k <= horizon_; ++k) {
        gradient_step += qp_.state_gradient[k].dot(step_.dx[k]);
        curvature += step_.dx[k].dot(qp_.state_weight.cwiseProduct(step_.dx[k]));
        if (k < horizon_) {
          gradient_step += qp_.input_gradient[k].dot(step_.du[k]);
          curvature += step_.du[k].dot(qp_.input_weight.cwiseProduct(step_.du[k]));
          defect_norm += qp_.dynamics[k].defect.lpNorm<1>();
        }
      }
      AugmentedVector dxi(2 + num_parameters_);
      dxi << step_.dx[0], step_.drho;
      gradient_step += qp_.arrival_gradient.dot(dxi);
      curvature += dxi.dot(qp_.arrival_information * dxi);
      if (defect_norm > 0.0) {
        merit_penalty_ =
            std::max(merit_penalty_, (gradient_step + 0.5 * curvature) / (0.5 * defect_norm) + 1.0);
      }
      const double derivative = gradient_step - merit_penalty_ * defect_norm;
      auto merit = [&](const MheVariables& v) {
        double defects = 0.0;
        for (int k = 0; k < horizon_; ++k) {
          defects +=
              (window.StageTransition<double>(k, v.x[k], v.u[k](0), v.u[k](1), v.rho.data()) -
               v.x[k + 1])
                  .lpNorm<1>();
        }
        return 0.5 * window.Objective(v) + merit_penalty_ * defects;
      };
      const double merit0 = 0.5 * summary.final_cost + merit_penalty_ * defect_norm;
      bool accepted = false;
      for (int backtrack = 0; backtrack < options_.max_backtracks; ++backtrack) {
        ApplyStep(gamma, *z, &trial_);
        const double trial_merit = merit(trial_);
        if (std::isfinite(trial_merit) &&
            trial_merit <= merit0 + options_.armijo * gamma * std::min(derivative, 0.0)) {
          accepted = true;
          break;
        }
        gamma *= options_.backtracking_factor;
      }
      if (!accepted) {
        // At a converged point the merit cannot decrease measurably: that is success.
        if (summary.last_step <= options_.step_tolerance) {
          summary.status = SolverStatus::kConverged;
        } else {
          summary.status = SolverStatus::kLineSearchFailed;
          summary.message = "no step length decreased the merit function";
        }
        break;
      }
    } else {
      ApplyStep(1.0, *z, &trial_);
    }
    const double cost = window.Objective(trial_);
    if (!std::isfinite(cost) || !trial_.rho.allFinite()) {
      summary.status = SolverStatus::kNonFinite;
      summary.message = "the step led to non-finite values; the last good estimate is kept";
      break;
    }
    std::swap(z->x, trial_.x);
    std::swap(z->u, trial_.u);
    std::swap(z->rho, trial_.rho);
    summary.final_cost = cost;
    summary.iterations = iteration + 1;
    defect_known = false;
    if (summary.last_step * gamma <= options_.step_tolerance) {
      defect = window.MaxDefect(*z);
      defect_known = true;
      if (defect <= options_.defect_tolerance) {
        summary.status = SolverStatus::kConverged;
        break;
      }
    }
  }
  summary.max_defect = defect_known ? defect : window.MaxDefect(*z);
  summary.time_us = Microseconds(start);
  return summary;
}

KktStatus SqpSolver::Covariance(const MheWindow& window, const MheVariables& z,
                                ParameterMatrix* covariance) {
  window.Linearize(z, &qp_);
  return kkt_->ParameterCovariance(qp_, covariance);
}

}  // namespace longhaul
