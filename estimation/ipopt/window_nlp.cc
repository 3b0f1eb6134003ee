#include "estimation/ipopt/window_nlp.h"

#include <ceres/jet.h>

#include <cmath>
#include <limits>

namespace longhaul::internal {
namespace {

constexpr int kJetSize = 4 + kMaxEstimated;
using FirstOrderJet = ceres::Jet<double, kJetSize>;
using NestedJet = ceres::Jet<FirstOrderJet, kJetSize>;

// A Jet of Jets that the model's T(constant) conversions accept: the inner part carries the
// first derivatives, the outer part their derivatives, so f.v(i).v(j) = ∂²f/∂w_i∂w_j.
struct HessianJet : NestedJet {
  HessianJet() = default;
  explicit HessianJet(double value) : NestedJet(FirstOrderJet(value)) {}
  HessianJet(const NestedJet& jet) : NestedJet(jet) {}  // NOLINT: results of Jet arithmetic
  // The variable w_i = value.
  static HessianJet Variable(double value, int i) {
    return HessianJet(NestedJet(FirstOrderJet(value, i), i));
  }
};

}  // namespace
}  // namespace longhaul::internal

namespace Eigen {
template <>
struct NumTraits<longhaul::internal::HessianJet> : NumTraits<longhaul::internal::NestedJet> {
  using Real = longhaul::internal::HessianJet;
  using NonInteger = longhaul::internal::HessianJet;
  using Nested = longhaul::internal::HessianJet;
  using Literal = longhaul::internal::HessianJet;
};
}  // namespace Eigen

namespace longhaul::internal {

WindowNlp::WindowNlp(int horizon, int num_parameters, IpoptHessian hessian, bool bound_parameters)
    : horizon_(horizon),
      num_parameters_(num_parameters),
      hessian_(hessian),
      bound_parameters_(bound_parameters),
      variables_(horizon * (4 + num_parameters) + 2),
      constraints_(2 * horizon + num_parameters * (horizon - 1)) {
  predicted_.assign(horizon, Eigen::Vector2d::Zero());
  jacobian_.assign(horizon, StageJacobian::Zero());
  hessian_s_.assign(horizon, StageHessian::Zero());
  hessian_v_.assign(horizon, StageHessian::Zero());
  start_.x.assign(horizon + 1, Eigen::Vector2d::Zero());
  start_.u.assign(horizon, Eigen::Vector2d::Zero());
  start_.rho = ParameterVector::Zero(num_parameters);
  solution_ = start_;
  scratch_ = start_;
}

void WindowNlp::SetProblem(const MheWindow* window, const MheVariables& start) {
  window_ = window;
  start_ = start;
  has_solution_ = false;
  first_order_valid_ = second_order_valid_ = false;
  solver_return_ = Ipopt::UNASSIGNED;
}

int WindowNlp::jacobian_nonzeros() const {
  return 2 * (5 + num_parameters_) * horizon_ + 2 * num_parameters_ * (horizon_ - 1);
}

int WindowNlp::hessian_nonzeros() const {
  return horizon_ * stage_size() * (stage_size() + 1) / 2 + 2;
}

void WindowNlp::Pack(const MheVariables& variables, double* z) const {
  for (int k = 0; k <= horizon_; ++k) {
    z[state_index(k)] = variables.x[k](0);
    z[state_index(k) + 1] = variables.x[k](1);
    if (k == horizon_) break;
    z[input_index(k)] = variables.u[k](0);
    z[input_index(k) + 1] = variables.u[k](1);
    for (int j = 0; j < num_parameters_; ++j) z[parameter_index(k) + j] = variables.rho(j);
  }
}

void WindowNlp::Unpack(const double* z, MheVariables* variables) const {
  variables->x.resize(horizon_ + 1);
  variables->u.resize(horizon_);
  variables->rho.resize(num_parameters_);
  for (int k = 0; k <= horizon_; ++k) {
    variables->x[k] = {z[state_index(k)], z[state_index(k) + 1]};
    if (k < horizon_) variables->u[k] = {z[input_index(k)], z[input_index(k) + 1]};
  }
  for (int j = 0; j < num_parameters_; ++j) variables->rho(j) = z[parameter_index(0) + j];
}

bool WindowNlp::get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                             IndexStyleEnum& index_style) {
  n = variables_;
  m = constraints_;
  nnz_jac_g = jacobian_nonzeros();
  nnz_h_lag = hessian_nonzeros();
  index_style = C_STYLE;
  return true;
}

bool WindowNlp::get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                                Number* g_u) {
  // Ipopt's default nlp_lower_bound_inf / nlp_upper_bound_inf mean "no bound".
  constexpr double kNoBound = 1e19;
  for (Index i = 0; i < n; ++i) {
    x_l[i] = -kNoBound;
    x_u[i] = kNoBound;
  }
  if (bound_parameters_) {
    for (int j = 0; j < num_parameters_; ++j) {
      const TruckParameter p = window_->estimated()[j];
      if (p != TruckParameter::kRollingResistance && p != TruckParameter::kDragArea &&
          p != TruckParameter::kMass) {
        continue;
      }
      for (int k = 0; k < horizon_; ++k) x_l[parameter_index(k) + j] = 0.0;
    }
  }
  for (Index i = 0; i < m; ++i) g_l[i] = g_u[i] = 0.0;
  return true;
}

bool WindowNlp::get_starting_point(Index, bool init_x, Number* x, bool init_z, Number*, Number*,
                                   Index, bool init_lambda, Number*) {
  if (init_z || init_lambda) return false;  // only a primal start is available
  if (init_x) Pack(start_, x);
  return true;
}

bool WindowNlp::get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n,
                                       Number* x_scaling, bool& use_g_scaling, Index m,
                                       Number* g_scaling) {
  // Every variable and constraint in units of its own deviation: σ of the noise for the states
  // and inputs (and the dynamics rows), a typical magnitude for each parameter (C_roll 1e-3,
  // CdAf 1 m², W 1 m/s, m one window unit of 10⁴ kg, as the SQP's convergence test). J is already
  // dimensionless.
  const NoiseDeviations& sigma = window_->sigma();
  obj_scaling = 1.0;
  use_x_scaling = use_g_scaling = true;
  for (int k = 0; k <= horizon_; ++k) {
    x_scaling[state_index(k)] = 1.0 / sigma.s;
    x_scaling[state_index(k) + 1] = 1.0 / sigma.v;
    if (k == horizon_) break;
    x_scaling[input_index(k)] = 1.0 / sigma.tau;
    x_scaling[input_index(k) + 1] = 1.0 / sigma.theta;
    for (int j = 0; j < num_parameters_; ++j) {
      x_scaling[parameter_index(k) + j] =
          window_->estimated()[j] == TruckParameter::kRollingResistance ? 1e3 : 1.0;
    }
  }
  for (int k = 0; k < horizon_; ++k) {
    g_scaling[2 * k] = 1.0 / sigma.s;
    g_scaling[2 * k + 1] = 1.0 / sigma.v;
  }
  for (int k = 0; k + 1 < horizon_; ++k) {
    for (int j = 0; j < num_parameters_; ++j) {
      g_scaling[2 * horizon_ + num_parameters_ * k + j] = x_scaling[parameter_index(k) + j];
    }
  }
  (void)n;
  (void)m;
  return true;
}

bool WindowNlp::get_constraints_linearity(Index m, LinearityType* const_types) {
  for (Index i = 0; i < m; ++i) const_types[i] = i < 2 * horizon_ ? NON_LINEAR : LINEAR;
  return true;
}

bool WindowNlp::eval_f(Index, const Number* x, bool, Number& obj_value) {
  // J(z) of (3.13), with ξ_0 = (x_0, ρ_0): the window's own objective on the unpacked z.
  Unpack(x, &scratch_);
  obj_value = window_->Objective(scratch_);
  return std::isfinite(obj_value);
}

bool WindowNlp::eval_grad_f(Index n, const Number* x, bool, Number* grad_f) {
  for (Index i = 0; i < n; ++i) grad_f[i] = 0.0;
  const Eigen::Vector2d qx = window_->state_weight(), qu = window_->input_weight();
  for (int k = 0; k <= horizon_; ++k) {
    for (int i = 0; i < 2; ++i) {
      const int s = state_index(k) + i;
      grad_f[s] = 2.0 * qx(i) * (x[s] - window_->measured_state(k)(i));
      if (k < horizon_) {
        const int u = input_index(k) + i;
        grad_f[u] = 2.0 * qu(i) * (x[u] - window_->measured_input(k)(i));
      }
    }
  }
  // 2 Π (ξ_0 − ξ̄), ξ_0 = (s_0, v_0, ρ_0).
  const ArrivalCost& arrival = window_->arrival();
  const int na = 2 + num_parameters_;
  auto xi_index = [&](int a) { return a < 2 ? state_index(0) + a : parameter_index(0) + a - 2; };
  AugmentedVector deviation(na);
  for (int a = 0; a < na; ++a) deviation(a) = x[xi_index(a)] - arrival.mean(a);
  const AugmentedVector gradient = 2.0 * (arrival.information * deviation);
  for (int a = 0; a < na; ++a) grad_f[xi_index(a)] += gradient(a);
  for (Index i = 0; i < n; ++i) {
    if (!std::isfinite(grad_f[i])) return false;
  }
  return true;
}

bool WindowNlp::UpdateFirstOrder(const Number* x, bool new_x) {
  if (new_x) first_order_valid_ = second_order_valid_ = false;
  if (first_order_valid_) return true;
  const int ns = stage_size();
  for (int k = 0; k < horizon_; ++k) {
    const double* w = x + state_index(k);  // (s, v, τ, θ, ρ) of stage k, contiguous
    FirstOrderJet jets[kMaxStage];
    for (int b = 0; b < ns; ++b) jets[b] = FirstOrderJet(w[b], b);
    const models::TruckState<FirstOrderJet> next = window_->StageTransition<FirstOrderJet>(
        k, models::TruckState<FirstOrderJet>(jets[0], jets[1]), jets[2], jets[3], jets + 4);
    for (int i = 0; i < 2; ++i) {
      predicted_[k](i) = next(i).a;
      jacobian_[k].row(i) = next(i).v.transpose();
    }
    if (!predicted_[k].allFinite() || !jacobian_[k].allFinite()) return false;
  }
  first_order_valid_ = true;
  return true;
}

bool WindowNlp::UpdateSecondOrder(const Number* x, bool new_x) {
  if (new_x) first_order_valid_ = second_order_valid_ = false;
  if (second_order_valid_) return true;
  const int ns = stage_size();
  for (int k = 0; k < horizon_; ++k) {
    const double* w = x + state_index(k);
    HessianJet jets[kMaxStage];
    for (int b = 0; b < ns; ++b) jets[b] = HessianJet::Variable(w[b], b);
    const models::TruckState<HessianJet> next = window_->StageTransition<HessianJet>(
        k, models::TruckState<HessianJet>(jets[0], jets[1]), jets[2], jets[3], jets + 4);
    for (int r = 0; r < kMaxStage; ++r) {
      for (int c = 0; c < kMaxStage; ++c) {
        hessian_s_[k](r, c) = next(0).v(r).v(c);
        hessian_v_[k](r, c) = next(1).v(r).v(c);
      }
    }
    if (!hessian_s_[k].allFinite() || !hessian_v_[k].allFinite()) return false;
  }
  second_order_valid_ = true;
  return true;
}

bool WindowNlp::eval_g(Index, const Number* x, bool new_x, Index, Number* g) {
  if (!UpdateFirstOrder(x, new_x)) return false;
  for (int k = 0; k < horizon_; ++k) {
    for (int i = 0; i < 2; ++i) g[2 * k + i] = x[state_index(k + 1) + i] - predicted_[k](i);
  }
  for (int k = 0; k + 1 < horizon_; ++k) {
    for (int j = 0; j < num_parameters_; ++j) {
      g[2 * horizon_ + num_parameters_ * k + j] =
          x[parameter_index(k + 1) + j] - x[parameter_index(k) + j];
    }
  }
  return true;
}

bool WindowNlp::eval_jac_g(Index, const Number* x, bool new_x, Index, Index, Index* iRow,
                           Index* jCol, Number* values) {
  const int ns = stage_size();
  if (values == nullptr) {
    // The structure, in the order the values follow.
    int e = 0;
    for (int k = 0; k < horizon_; ++k) {
      for (int i = 0; i < 2; ++i) {
        iRow[e] = 2 * k + i;
        jCol[e++] = state_index(k + 1) + i;
        for (int b = 0; b < ns; ++b) {
          iRow[e] = 2 * k + i;
          jCol[e++] = state_index(k) + b;
        }
      }
    }
    for (int k = 0; k + 1 < horizon_; ++k) {
      for (int j = 0; j < num_parameters_; ++j) {
        const int row = 2 * horizon_ + num_parameters_ * k + j;
        iRow[e] = row;
        jCol[e++] = parameter_index(k + 1) + j;
        iRow[e] = row;
        jCol[e++] = parameter_index(k) + j;
      }
    }
    return true;
  }
  if (!UpdateFirstOrder(x, new_x)) return false;
  int e = 0;
  for (int k = 0; k < horizon_; ++k) {
    for (int i = 0; i < 2; ++i) {
      values[e++] = 1.0;
      for (int b = 0; b < ns; ++b) values[e++] = -jacobian_[k](i, b);
    }
  }
  for (int k = 0; k + 1 < horizon_; ++k) {
    for (int j = 0; j < num_parameters_; ++j) {
      values[e++] = 1.0;
      values[e++] = -1.0;
    }
  }
  return true;
}

bool WindowNlp::eval_h(Index, const Number* x, bool new_x, Number obj_factor, Index,
                       const Number* lambda, bool, Index, Index* iRow, Index* jCol,
                       Number* values) {
  const int ns = stage_size();
  if (values == nullptr) {
    int e = 0;
    for (int k = 0; k < horizon_; ++k) {
      for (int r = 0; r < ns; ++r) {
        for (int c = 0; c <= r; ++c) {
          iRow[e] = state_index(k) + r;
          jCol[e++] = state_index(k) + c;
        }
      }
    }
    for (int i = 0; i < 2; ++i) {
      iRow[e] = jCol[e] = state_index(horizon_) + i;
      ++e;
    }
    return true;
  }
  const bool exact = hessian_ == IpoptHessian::kExact;
  if (exact && !UpdateSecondOrder(x, new_x)) return false;
  const Eigen::Vector2d qx = window_->state_weight(), qu = window_->input_weight();
  // σ_f ∇²f on a stage block: 2 Q on the diagonal (s, v, τ, θ), and 2 Π on ξ_0 at stage 0.
  const AugmentedMatrix& pi = window_->arrival().information;
  auto block_of_xi = [](int a) { return a < 2 ? a : a + 2; };  // ξ_0 index → stage-0 block index
  StageHessian objective = StageHessian::Zero();
  for (int i = 0; i < 2; ++i) {
    objective(i, i) = 2.0 * qx(i);
    objective(2 + i, 2 + i) = 2.0 * qu(i);
  }
  int e = 0;
  for (int k = 0; k < horizon_; ++k) {
    StageHessian block = obj_factor * objective;
    if (k == 0) {
      for (int a = 0; a < 2 + num_parameters_; ++a) {
        for (int b = 0; b < 2 + num_parameters_; ++b) {
          block(block_of_xi(a), block_of_xi(b)) += obj_factor * 2.0 * pi(a, b);
        }
      }
    }
    // g_k = x_{k+1} − F(x_k, u_k, ρ_k): the constraint term is −Σ_i λ_{k,i} ∇²F_i.
    if (exact) block -= lambda[2 * k] * hessian_s_[k] + lambda[2 * k + 1] * hessian_v_[k];
    for (int r = 0; r < ns; ++r) {
      for (int c = 0; c <= r; ++c) values[e++] = block(r, c);
    }
  }
  for (int i = 0; i < 2; ++i) values[e++] = obj_factor * 2.0 * qx(i);
  return true;
}

void WindowNlp::finalize_solution(Ipopt::SolverReturn status, Index, const Number* x, const Number*,
                                  const Number*, Index, const Number*, const Number*, Number,
                                  const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) {
  solver_return_ = status;
  has_solution_ = x != nullptr;
  if (has_solution_) Unpack(x, &solution_);
}

}  // namespace longhaul::internal
