// The arrival cost carried from one window to the next.
//
// Fixed (the thesis form, Section 3.4): ρ̄ = the previous window's estimate, Π = diag(0, 0, q_A)
// unchanged (3.13), so each window sees only its own N samples and a weak pull towards the last
// estimate.
//
// Updated (the default): the information of the sample that leaves the window is kept, as in an
// extended Kalman filter without process noise (equivalently: marginalization of stage 0). With
// w = (ξ_0, u_0) and the previous window's arrival (ξ̄, Π) and stage-0 measurements,
//   C(w) = (ξ_0 − ξ̄)ᵀΠ(ξ_0 − ξ̄) + (x_0 − x^m_0)ᵀQ_x(x_0 − x^m_0) + (u_0 − u^m_0)ᵀQ_u(u_0 − u^m_0),
// and the dynamics linearized at the window's solution w̄, ξ_1 = M w + d, M = [Â_0 B̂_0],
// d = F(w̄) − M w̄, the arrival of the next window is the cost of reaching ξ_1,
//   min_w C(w) s.t. M w + d = ξ_1   =   (ξ_1 − ξ̄⁺)ᵀ Π⁺ (ξ_1 − ξ̄⁺) + const,
//   Π⁺ = (M H⁻¹ Mᵀ)⁻¹,  ξ̄⁺ = M ŵ + d,  H ŵ = h,
// where C(w) = wᵀHw − 2hᵀw + const. For a linear model this makes the moving-horizon estimate
// equal to the full-information (batch) estimate. H is invertible when every q_A > 0 (or Π is
// already positive definite); the update reports failure otherwise and the caller keeps the
// previous arrival.
//
// Random walk of the parameters (optional, MheOptions::random_walk, default none): between the
// sample that leaves the window and the next, ρ_{k+1} = ρ_k + e^ρ_k, e^ρ_k ~ N(0, Q),
// Q = Δt·diag(σ_rw²), the model of the EKF's process noise on ρ (estimation/baseline_estimators.h).
// Applied to the updated arrival in information form (Woodbury), so Π need not be invertible:
//   Π⁺ = (Π⁻¹ + G Q Gᵀ)⁻¹ = Π − Π G (Q⁻¹ + Gᵀ Π G)⁻¹ Gᵀ Π,   ξ̄⁺ = ξ̄,
// G selecting the parameters with σ_rw > 0. The window's own N transitions keep ρ constant.
#pragma once

#include "problems/mhe_window.h"

namespace longhaul {

enum class ArrivalMode {
  kFixed,    // the thesis form
  kUpdated,  // information carried forward
};

// "fixed" / "updated"; ParseArrivalMode throws OptionError naming the allowed values.
const char* ArrivalModeName(ArrivalMode mode);
ArrivalMode ParseArrivalMode(const std::string& name);

// The arrival's information on the parameters alone: Π_ρρ − Π_ρx Π_xx⁻¹ Π_xρ (the states
// marginalized out; Π_xx pseudo-inverted where it is singular), with mean `parameters`. Used when a
// window fails: its state arrival would be stale for the next window, its parameter information
// is not.
ArrivalCost ParameterMarginal(const ArrivalCost& arrival, const ParameterVector& parameters);

// The arrival of the window that starts one sample later, from `window` (its arrival and stage-0
// measurements) linearized at its solution `z`. Returns false (and leaves *next alone) if the
// information is singular or not finite.
bool UpdatedArrival(const MheWindow& window, const MheVariables& z, ArrivalCost* next);

// Adds the random walk of covariance diag(`variance`) (one entry per estimated parameter, ≥ 0) to
// the parameter part of `arrival` (the formula above); the mean is unchanged.
void AddParameterRandomWalk(const ParameterVector& variance, ArrivalCost* arrival);

}  // namespace longhaul
