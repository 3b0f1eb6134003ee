#include "estimation/kkt_layout.h"

namespace longhaul::internal {

KktLayout::KktLayout(int horizon, int num_parameters)
    : horizon_(horizon),
      num_parameters_(num_parameters),
      stage_(4 + num_parameters),
      variables_(horizon * (4 + num_parameters) + 2),
      constraints_(2 * horizon + num_parameters * (horizon - 1)) {}

void KktLayout::ForEachEntry(const WindowQp& qp,
                             const std::function<void(int, int, double)>& add) const {
  const int np = num_parameters_;
  // H: the stage weights, then Π on (x_0, ρ_0).
  for (int k = 0; k <= horizon_; ++k) {
    for (int i = 0; i < 2; ++i) add(state(k) + i, state(k) + i, qp.state_weight(i));
    if (k < horizon_) {
      for (int i = 0; i < 2; ++i) add(input(k) + i, input(k) + i, qp.input_weight(i));
    }
  }
  auto xi_index = [&](int a) { return a < 2 ? state(0) + a : parameter(0) + (a - 2); };
  for (int a = 0; a < 2 + np; ++a) {
    for (int b = 0; b < 2 + np; ++b) add(xi_index(a), xi_index(b), qp.arrival_information(a, b));
  }
  // ∇g and ∇gᵀ.
  auto both = [&](int row, int col, double value) {
    add(row, col, value);
    add(col, row, value);
  };
  for (int k = 0; k < horizon_; ++k) {
    const StageLinearization& stage = qp.dynamics[k];
    for (int i = 0; i < 2; ++i) {
      const int row = dynamics_row(k) + i;
      both(row, state(k + 1) + i, 1.0);
      for (int j = 0; j < 2; ++j) both(row, state(k) + j, -stage.A(i, j));
      for (int j = 0; j < 2; ++j) both(row, input(k) + j, -stage.B(i, j));
      for (int j = 0; j < np; ++j) both(row, parameter(k) + j, -stage.E(i, j));
    }
  }
  for (int k = 0; k + 1 < horizon_; ++k) {
    for (int j = 0; j < np; ++j) {
      both(tie_row(k) + j, parameter(k + 1) + j, 1.0);
      both(tie_row(k) + j, parameter(k) + j, -1.0);
    }
  }
}

void KktLayout::RightHandSide(const WindowQp& qp, Eigen::VectorXd* rhs) const {
  rhs->setZero(size());
  for (int k = 0; k <= horizon_; ++k) {
    rhs->segment<2>(state(k)) = -qp.state_gradient[k];
    if (k < horizon_) rhs->segment<2>(input(k)) = -qp.input_gradient[k];
  }
  rhs->segment<2>(state(0)) -= qp.arrival_gradient.head<2>();
  rhs->segment(parameter(0), num_parameters_) -= qp.arrival_gradient.tail(num_parameters_);
  // g_k = x_{k+1} − F(x_k, u_k, ρ) = −defect, and the right-hand side is −g.
  for (int k = 0; k < horizon_; ++k) rhs->segment<2>(dynamics_row(k)) = qp.dynamics[k].defect;
}

void KktLayout::Unpack(const Eigen::VectorXd& solution, WindowStep* step) const {
  step->dx.resize(horizon_ + 1);
  step->du.resize(horizon_);
  step->lambda.resize(horizon_);
  for (int k = 0; k <= horizon_; ++k) {
    step->dx[k] = solution.segment<2>(state(k));
    if (k < horizon_) {
      step->du[k] = solution.segment<2>(input(k));
      step->lambda[k] = solution.segment<2>(dynamics_row(k));
    }
  }
  step->drho = solution.segment(parameter(0), num_parameters_);
}

void KktLayout::Hessian(const WindowQp& qp, Eigen::MatrixXd* hessian) const {
  hessian->setZero(variables_, variables_);
  ForEachEntry(qp, [&](int row, int col, double value) {
    if (row < variables_ && col < variables_) (*hessian)(row, col) += value;
  });
}

void KktLayout::ConstraintJacobian(const WindowQp& qp, Eigen::MatrixXd* jacobian) const {
  jacobian->setZero(constraints_, variables_);
  ForEachEntry(qp, [&](int row, int col, double value) {
    if (row >= variables_ && col < variables_) (*jacobian)(row - variables_, col) += value;
  });
}

}  // namespace longhaul::internal
