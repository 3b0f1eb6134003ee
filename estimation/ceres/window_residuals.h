// The Ceres residuals of one MHE window (3.17), each whitened by its square-root information so
// that Σ r² is the objective J of (3.13) (Ceres minimizes ½Σ r², i.e. ½J).
//
//   state      r = Q_x^{1/2} (x_k − x^m_k)                     block x_k (2)
//   input      r = Q_u^{1/2} (u_k − u^m_k)                     block u_k (2)
//   arrival    r = R (ξ_0 − ξ̄),  RᵀR = Π,  ξ_0 = (s_0, v_0, ρ)   blocks x_0 (2), ρ (n_ρ)
//   defect     r = diag(1/σ_w) (x_{k+1} − F(x_k, u_k, ρ))      blocks x_k, u_k, ρ, x_{k+1}
//              (multiple shooting: the process noise w_k of x_{k+1} = F(x_k, u_k, ρ) + w_k)
//   trajectory r_k = Q_x^{1/2} (x_k − x^m_k), k = 0..N, with x_{k+1} = F(x_k, u_k, ρ) simulated
//              from x_0 (single shooting: the states eliminated, (3.16) holds exactly)
//              blocks x_0 (2), ρ (n_ρ), u_0 .. u_{N−1} (2 each)
// with Q = diag(1/σ²) (3.35) and F the window's Transition (forward Euler (2.5) of (2.4)), called
// with ceres::Jet by automatic differentiation: the one model, never re-derived.
//
// Internal to the Ceres back end (and its tests); every template instantiation of the autodiff
// lives in window_residuals.cc.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>

#include "problems/mhe_window.h"

namespace longhaul::internal {

// What the residuals read; the solver points it at the window it solves before each solve.
struct ResidualContext {
  const MheWindow* window = nullptr;
  // R with RᵀR = Π, (2 + n_ρ) × (2 + n_ρ); rows beyond the rank of Π are zero.
  AugmentedMatrix arrival_root;
  // (1/σ_ws, 1/σ_wv) of the defect residuals [1/m, s/m].
  Eigen::Vector2d defect_weight = Eigen::Vector2d::Ones();
};

// R = D^{1/2} Lᵀ P from the pivoted LDLT factorization Π = Pᵀ L D Lᵀ P, the negative round-off
// in D of a positive semi-definite Π (e.g. diag(0, 0, q_A)) set to zero. Returns false if Π is
// not symmetric positive semi-definite (a pivot below −1e-12 times the largest) or not finite.
bool ArrivalSquareRoot(const AugmentedMatrix& information, AugmentedMatrix* root);

// The cost functions above; the caller (a ceres::Problem) takes ownership. `context` must
// outlive them.
std::unique_ptr<ceres::CostFunction> MakeStateResidual(const ResidualContext* context, int k);
std::unique_ptr<ceres::CostFunction> MakeInputResidual(const ResidualContext* context, int k);
std::unique_ptr<ceres::CostFunction> MakeArrivalResidual(const ResidualContext* context,
                                                         int num_parameters);
// Stage k's defect x_{k+1} − F_k(x_k, u_k, ρ), whitened.
std::unique_ptr<ceres::CostFunction> MakeDefectResidual(const ResidualContext* context, int k,
                                                        int num_parameters);
std::unique_ptr<ceres::CostFunction> MakeTrajectoryResidual(const ResidualContext* context,
                                                            int horizon, int num_parameters);

// The states x_0..x_N that single shooting simulates from x_0, u and ρ.
void SimulateStates(const MheWindow& window, const Eigen::Vector2d& x0,
                    const std::vector<Eigen::Vector2d>& inputs, const ParameterVector& rho,
                    std::vector<Eigen::Vector2d>* states);

}  // namespace longhaul::internal
