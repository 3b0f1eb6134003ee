// The thesis's layout of one window's KKT system (3.11), shared by the dense and sparse back ends:
//   z = [x_0 u_0 ρ_0  x_1 u_1 ρ_1  …  x_{N−1} u_{N−1} ρ_{N−1}  x_N],
//   rows of ∇gᵀ: for each k < N, x_{k+1} − F(x_k, u_k, ρ_k) (2 rows), then for k < N−1,
//   ρ_{k+1} − ρ_k (n_ρ rows).
// The unknown is [Δz; λ] and the matrix [[H, ∇g], [∇gᵀ, 0]].
#pragma once

#include <functional>

#include "estimation/kkt.h"

namespace longhaul::internal {

class KktLayout {
 public:
  KktLayout(int horizon, int num_parameters);

  int variables() const { return variables_; }
  int constraints() const { return constraints_; }
  int size() const { return variables_ + constraints_; }

  int state(int k) const { return k * stage_; }             // index of s_k
  int input(int k) const { return k * stage_ + 2; }         // index of τ_k
  int parameter(int k) const { return k * stage_ + 4; }     // index of ρ_k (k < N)
  int dynamics_row(int k) const { return variables_ + 2 * k; }
  int tie_row(int k) const { return variables_ + 2 * horizon_ + num_parameters_ * k; }

  // Calls add(row, col, value) for every entry of the KKT matrix (both triangles), in a fixed
  // order, so a sparse pattern built once matches every later call.
  void ForEachEntry(const WindowQp& qp, const std::function<void(int, int, double)>& add) const;
  // The right-hand side −[f; g].
  void RightHandSide(const WindowQp& qp, Eigen::VectorXd* rhs) const;
  // Unpacks [Δz; λ] into a step.
  void Unpack(const Eigen::VectorXd& solution, WindowStep* step) const;
  // H restricted to z and ∇gᵀ (for the literal null-space formula).
  void Hessian(const WindowQp& qp, Eigen::MatrixXd* hessian) const;
  void ConstraintJacobian(const WindowQp& qp, Eigen::MatrixXd* jacobian) const;

 private:
  int horizon_;
  int num_parameters_;
  int stage_;
  int variables_;
  int constraints_;
};

}  // namespace longhaul::internal
