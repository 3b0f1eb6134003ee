// Solvers of the KKT system (3.11) of one MHE window's quadratic subproblem:
//
//   [ H   ∇g ] [Δz]     [ f ]
//   [ ∇gᵀ  0 ] [ λ]  = −[ g ]                                                          (3.11)
//
// Three interchangeable back ends return the same step:
//  - kDense: the thesis's layout z = [x_0 u_0 ρ_0 … x_{N−1} u_{N−1} ρ_{N−1} x_N] with the
//    parameter copies tied by ρ_{k+1} − ρ_k = 0 (3.16), the full KKT matrix assembled and
//    factorized by dense LU with partial pivoting (the baseline, O(N³)).
//  - kSparse: the same KKT matrix in compressed-column form, factorized by UMFPACK (SuiteSparse),
//    whose symbolic analysis is done once per pattern.
//  - kRiccati: a backward Riccati recursion over the stages with the parameters as states of zero
//    dynamics, ξ_k = (s_k, v_k, ρ), then a forward sweep; O(N), no allocation after construction.
// The covariance of the estimated parameters is the null-space formula (3.29)–(3.33),
//   E{Δz Δzᵀ} = 𝒩 (𝒩ᵀ H 𝒩)⁻¹ 𝒩ᵀ,  ∇gᵀ 𝒩 = 0,
// with H the Hessian of ½J, i.e. the weights diag(1/σ²) and Π, so that H⁻¹ is the measurement
// covariance (3.31). Dense evaluates the formula literally; sparse takes the top-left block of the
// inverse KKT matrix, which equals it; Riccati inverts the information on ξ_0 that the backward
// recursion accumulates, which is the same marginal.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "problems/mhe_window.h"

namespace longhaul {

enum class KktBackend { kDense, kSparse, kRiccati };

// "dense", "sparse", "riccati".
const char* KktBackendName(KktBackend backend);
// Throws OptionError naming the allowed values.
KktBackend ParseKktBackend(const std::string& name);

enum class KktStatus {
  kOk,
  kSingular,   // the KKT matrix (or a Riccati block) is singular or indefinite
  kNonFinite,  // the data or the step holds a NaN or an infinity
};
const char* KktStatusName(KktStatus status);

// The step Δz of (3.11) and, where the back end forms them, the multipliers of the dynamics.
struct WindowStep {
  std::vector<Eigen::Vector2d> dx;  // k = 0..N
  std::vector<Eigen::Vector2d> du;  // k = 0..N−1
  ParameterVector drho;
  // λ_k of x_{k+1} − F(x_k, u_k, ρ) = 0 for the Lagrangian ½J + Σ λ_kᵀ g_k (dense and sparse;
  // empty for Riccati).
  std::vector<Eigen::Vector2d> lambda;

  void Resize(int horizon, int num_parameters);
};

class KktSolver {
 public:
  virtual ~KktSolver() = default;
  virtual KktBackend backend() const = 0;

  // Solves (3.11) for the subproblem `qp` (its sizes must match the solver's).
  virtual KktStatus Solve(const WindowQp& qp, WindowStep* step) = 0;

  // The covariance (3.33) of the estimated parameters at the linearization `qp`.
  virtual KktStatus ParameterCovariance(const WindowQp& qp, ParameterMatrix* covariance) = 0;
};

std::unique_ptr<KktSolver> MakeKktSolver(KktBackend backend, int horizon, int num_parameters);

}  // namespace longhaul
