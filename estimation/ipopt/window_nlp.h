// The Ipopt TNLP adapter of one MHE window: the NLP (3.16)–(3.17) exactly as the thesis writes
// it, mapped onto Ipopt's callbacks and nothing else.
//
//   z = [x_0 u_0 ρ_0  x_1 u_1 ρ_1  …  x_{N−1} u_{N−1} ρ_{N−1}  x_N],   n = N (4 + n_ρ) + 2
//   min f(z) = J(z) of (3.13), with ξ_0 = (x_0, ρ_0) in the arrival cost
//   s.t. g(z) = [ x_{k+1} − F(x_k, u_k, ρ_k)   (2 rows, k = 0..N−1)            (3.16)
//                 ρ_{k+1} − ρ_k                (n_ρ rows, k = 0..N−2) ] = 0,   m = 2N + n_ρ (N − 1)
//   optional bounds C_roll ≥ 0, CdAf ≥ 0, m ≥ 0 on every copy ρ_k.
//
// Derivatives (F is the window's Transition, the one model):
//  - ∇f = 2 Q (z − z^m) + 2 Π (ξ_0 − ξ̄) on ξ_0 (J is quadratic).
//  - ∇g: per stage the dense 2 × (4 + n_ρ) block −∂F/∂(x_k, u_k, ρ_k) from ceres::Jet autodiff, the
//    identity on x_{k+1}, ±1 in the ties: 2 (5 + n_ρ) N + 2 n_ρ (N − 1) non-zeros.
//  - ∇²L = σ_f ∇²f − Σ_k Σ_i λ_{k,i} ∇²F_i(x_k, u_k, ρ_k) (the ties are linear): ∇²F from nested
//    autodiff (a Jet of Jets); the lower triangle of each stage's (4 + n_ρ) block, and the
//    diagonal of x_N: N (4 + n_ρ)(5 + n_ρ)/2 + 2 non-zeros. kGaussNewton keeps σ_f ∇²f only;
//    kLimitedMemory leaves the Hessian to Ipopt (eval_h is not called).
// Scaling (get_scaling_parameters, used with "nlp_scaling_method user-scaling"): states, inputs
// and dynamics rows by 1/σ of the noise, each parameter (and its ties) by 1/typical magnitude
// (C_roll 1e-3, CdAf 1 m², W 1 m/s); J is already in units of deviations.
// Evaluations are cached per point: F and its Jacobian once per new x (shared by eval_g and
// eval_jac_g), ∇²F once per new x.
//
// Internal to the Ipopt back end and its tests.
#pragma once

#include <Eigen/Core>
#include <coin/IpTNLP.hpp>
#include <vector>

#include "estimation/window_solver.h"
#include "problems/mhe_window.h"

namespace longhaul::internal {

class WindowNlp final : public Ipopt::TNLP {
 public:
  using Index = Ipopt::Index;
  using Number = Ipopt::Number;

  WindowNlp(int horizon, int num_parameters, IpoptHessian hessian, bool bound_parameters);

  // The window solved next and the starting point. `window` must outlive the solve.
  void SetProblem(const MheWindow* window, const MheVariables& start);

  // Sizes and layout.
  int variables() const { return variables_; }
  int constraints() const { return constraints_; }
  int jacobian_nonzeros() const;
  int hessian_nonzeros() const;
  int stage_size() const { return 4 + num_parameters_; }
  int state_index(int k) const { return k * stage_size(); }          // s_k
  int input_index(int k) const { return k * stage_size() + 2; }      // τ_k
  int parameter_index(int k) const { return k * stage_size() + 4; }  // ρ_k, k < N
  // z ↔ the window's variables (ρ is read from ρ_0; Pack copies it into every ρ_k).
  void Pack(const MheVariables& variables, double* z) const;
  void Unpack(const double* z, MheVariables* variables) const;

  // After a solve: what finalize_solution received.
  const MheVariables& solution() const { return solution_; }
  bool has_solution() const { return has_solution_; }
  Ipopt::SolverReturn solver_return() const { return solver_return_; }

  // Ipopt::TNLP.
  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override;
  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override;
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override;
  bool get_constraints_linearity(Index m, LinearityType* const_types) override;
  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling,
                              bool& use_g_scaling, Index m, Number* g_scaling) override;
  bool eval_f(Index n, const Number* x, bool new_x, Number& obj_value) override;
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) override;
  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override;
  bool eval_jac_g(Index n, const Number* x, bool new_x, Index m, Index nele_jac, Index* iRow,
                  Index* jCol, Number* values) override;
  bool eval_h(Index n, const Number* x, bool new_x, Number obj_factor, Index m,
              const Number* lambda, bool new_lambda, Index nele_hess, Index* iRow, Index* jCol,
              Number* values) override;
  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number* g, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData* ip_data,
                         Ipopt::IpoptCalculatedQuantities* ip_cq) override;

 private:
  static constexpr int kMaxStage = 4 + kMaxEstimated;  // (s, v, τ, θ, ρ)
  using StageJacobian = Eigen::Matrix<double, 2, kMaxStage>;
  using StageHessian = Eigen::Matrix<double, kMaxStage, kMaxStage>;

  // F and ∂F at every stage of z (once per point).
  bool UpdateFirstOrder(const Number* x, bool new_x);
  // ∇²F_i at every stage of z (once per point).
  bool UpdateSecondOrder(const Number* x, bool new_x);

  int horizon_;
  int num_parameters_;
  IpoptHessian hessian_;
  bool bound_parameters_;
  int variables_;
  int constraints_;
  const MheWindow* window_ = nullptr;
  MheVariables start_;

  bool first_order_valid_ = false;
  bool second_order_valid_ = false;
  std::vector<Eigen::Vector2d> predicted_;           // F(x_k, u_k, ρ_k)
  std::vector<StageJacobian> jacobian_;              // ∂F/∂(x_k, u_k, ρ_k)
  std::vector<StageHessian> hessian_s_, hessian_v_;  // ∇²F_0, ∇²F_1

  MheVariables scratch_;  // eval_f's unpacked z
  MheVariables solution_;
  bool has_solution_ = false;
  Ipopt::SolverReturn solver_return_ = Ipopt::INTERNAL_ERROR;
};

}  // namespace longhaul::internal
