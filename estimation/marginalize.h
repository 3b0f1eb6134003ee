// The step that carries a window's information forward: marginalization of stage 0, as an
// extended Kalman filter step (estimation/arrival.h for the truck window, estimation/driver_mhe.h
// for the driver window). With the quadratic C(w) = wᵀHw − 2hᵀw + const over w = (ξ_0, u_0) (the
// arrival cost and stage 0's residuals, linearized at w̄) and the dynamics linearized there,
// ξ_1 = M w + (F̄ − M w̄), the cost of reaching ξ_1 is (ξ_1 − ξ̄⁺)ᵀ Π⁺ (ξ_1 − ξ̄⁺) + const with
//   Π⁺ = (M H⁻¹ Mᵀ + Q)⁻¹,  ξ̄⁺ = F̄ + M (ŵ − w̄),  H ŵ = h,
// Q a diagonal process noise on ξ_1 (zero: none). Bounded-size Eigen types: nothing allocated.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/QR>

namespace longhaul {

// False (and the outputs untouched) if H or M H⁻¹ Mᵀ + Q is not positive definite or a result is
// not finite.
template <typename StageMatrix, typename StageVector, typename MapMatrix, typename StateMatrix,
          typename StateVector>
bool MarginalizeStageZero(const StageMatrix& H, const StageVector& h, const MapMatrix& M,
                          const StateVector& f_bar, const StageVector& w_bar,
                          const StateVector& process_noise, StateMatrix* information,
                          StateVector* mean) {
  const Eigen::LLT<StageMatrix> llt(H);
  if (llt.info() != Eigen::Success) return false;
  const StageVector w_hat = llt.solve(h);
  const MapMatrix H_inv_Mt = llt.solve(M.transpose()).transpose();  // (H⁻¹Mᵀ)ᵀ = M H⁻¹
  StateMatrix covariance = H_inv_Mt * M.transpose();                // M H⁻¹ Mᵀ
  covariance.diagonal() += process_noise;
  const Eigen::LLT<StateMatrix> covariance_llt(covariance);
  if (covariance_llt.info() != Eigen::Success) return false;
  const int n = static_cast<int>(f_bar.size());
  StateMatrix next_information = covariance_llt.solve(StateMatrix::Identity(n, n));
  next_information = 0.5 * (next_information + next_information.transpose()).eval();
  const StateVector next_mean = f_bar + M * (w_hat - w_bar);
  if (!next_information.allFinite() || !next_mean.allFinite()) return false;
  *information = next_information;
  *mean = next_mean;
  return true;
}

// The information on the trailing parameters of ξ = (x, ρ) with the leading `States` states
// marginalized out, Π_ρρ − Π_ρx Π_xx⁺ Π_xρ (Π_xx pseudo-inverted where it is singular): what an
// arrival still says about the parameters when its state part is stale.
template <int States, typename Result, typename Matrix>
Result TrailingParameterInformation(const Matrix& information) {
  const int np = static_cast<int>(information.rows()) - States;
  using StateBlock = Eigen::Matrix<double, States, States>;
  using CrossBlock =
      Eigen::Matrix<double, States, Eigen::Dynamic, 0, States, Matrix::MaxColsAtCompileTime>;
  const StateBlock xx = information.template topLeftCorner<States, States>();
  const CrossBlock xr = information.topRightCorner(States, np);
  const Eigen::CompleteOrthogonalDecomposition<StateBlock> pseudo(xx);
  return information.bottomRightCorner(np, np) - xr.transpose() * pseudo.solve(xr);
}

}  // namespace longhaul
