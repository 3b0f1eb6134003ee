// The Riccati back end: the window's QP as a linear-quadratic problem over the stages with the
// augmented state ξ_k = (s_k, v_k, ρ) (the parameters are states with zero dynamics),
//
//   ξ_{k+1} = Â_k ξ_k + B̂_k u_k + ĉ_k,  Â_k = [A_k E_k; 0 I],  B̂_k = [B_k; 0],  ĉ_k = [defect; 0],
//   stage cost ½ξᵀ diag(Q_x, 0) ξ + ½uᵀQ_u u + gradients, terminal ½x_NᵀQ_x x_N + …, and Π on ξ_0.
//
// Backward (k = N−1..0), with the cost-to-go V_{k+1}(ξ) = ½ξᵀP_{k+1}ξ + p_{k+1}ᵀξ:
//   Q_uu = H_u + B̂ᵀPB̂,  Q_uξ = B̂ᵀPÂ,  Q_ξξ = H_ξ + ÂᵀPÂ,  r = Pĉ + p
//   q_u = g_u + B̂ᵀr,  q_ξ = g_ξ + Âᵀr
//   K_k = −Q_uu⁻¹Q_uξ,  k_k = −Q_uu⁻¹q_u,  P_k = Q_ξξ + Q_uξᵀK_k,  p_k = q_ξ + Q_uξᵀk_k
// then Δξ_0 = −(P_0 + Π)⁻¹(p_0 + Π(ξ_0 − ξ̄)), and forward Δu_k = K_kΔξ_k + k_k,
// Δξ_{k+1} = ÂΔξ_k + B̂Δu_k + ĉ. (P_0 + Π) is the information of ξ_0 with every other variable
// minimized out: its inverse's ρ block is the null-space covariance (3.33).
// Every matrix is fixed-size or bounded-size (≤ 5×5): nothing is allocated after construction.
#include <Eigen/Cholesky>
#include <vector>

#include "estimation/kkt.h"

namespace longhaul::internal {
namespace {

using GainMatrix = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxAugmented>;

class RiccatiKktSolver final : public KktSolver {
 public:
  RiccatiKktSolver(int horizon, int num_parameters)
      : horizon_(horizon),
        nx_(2 + num_parameters),
        feedback_(horizon, GainMatrix::Zero(2, 2 + num_parameters)),
        feedforward_(horizon, Eigen::Vector2d::Zero()) {}

  KktBackend backend() const override { return KktBackend::kRiccati; }

  KktStatus Solve(const WindowQp& qp, WindowStep* step) override {
    const KktStatus status = Backward(qp);
    if (status != KktStatus::kOk) return status;
    // Δξ_0 from the information on ξ_0.
    const Eigen::LLT<AugmentedMatrix> llt(information_);
    if (llt.info() != Eigen::Success) return KktStatus::kSingular;
    AugmentedVector dxi = -llt.solve(linear_);
    if (!dxi.allFinite()) return KktStatus::kNonFinite;
    const int np = nx_ - 2;
    step->drho = dxi.tail(np);
    step->lambda.clear();
    for (int k = 0; k < horizon_; ++k) {
      step->dx[k] = dxi.head<2>();
      const Eigen::Vector2d du = feedback_[k] * dxi + feedforward_[k];
      step->du[k] = du;
      const StageLinearization& stage = qp.dynamics[k];
      Eigen::Vector2d next = stage.A * dxi.head<2>() + stage.E * dxi.tail(np) + stage.B * du +
                             stage.defect;
      dxi.head<2>() = next;
    }
    step->dx[horizon_] = dxi.head<2>();
    if (!dxi.allFinite()) return KktStatus::kNonFinite;
    return KktStatus::kOk;
  }

  KktStatus ParameterCovariance(const WindowQp& qp, ParameterMatrix* covariance) override {
    const KktStatus status = Backward(qp);
    if (status != KktStatus::kOk) return status;
    const Eigen::LLT<AugmentedMatrix> llt(information_);
    if (llt.info() != Eigen::Success) return KktStatus::kSingular;
    const AugmentedMatrix inverse = llt.solve(AugmentedMatrix::Identity(nx_, nx_));
    const int np = nx_ - 2;
    *covariance = inverse.bottomRightCorner(np, np);
    if (!covariance->allFinite()) return KktStatus::kNonFinite;
    return KktStatus::kOk;
  }

 private:
  // The backward recursion; leaves P_0 + Π in information_ and p_0 + Π(ξ_0 − ξ̄) in linear_.
  KktStatus Backward(const WindowQp& qp) {
    const int np = nx_ - 2;
    AugmentedMatrix P = AugmentedMatrix::Zero(nx_, nx_);
    AugmentedVector p = AugmentedVector::Zero(nx_);
    P.topLeftCorner<2, 2>() = qp.state_weight.asDiagonal();
    p.head<2>() = qp.state_gradient[horizon_];
    AugmentedMatrix A_hat = AugmentedMatrix::Identity(nx_, nx_);
    GainMatrix B_hat_t = GainMatrix::Zero(2, nx_);  // B̂ᵀ
    for (int k = horizon_ - 1; k >= 0; --k) {
      const StageLinearization& stage = qp.dynamics[k];
      A_hat.topLeftCorner<2, 2>() = stage.A;
      A_hat.topRightCorner(2, np) = stage.E;
      B_hat_t.leftCols<2>() = stage.B.transpose();
      AugmentedVector r = p;
      r.noalias() += P.leftCols<2>() * stage.defect;
      const GainMatrix BtP = B_hat_t * P;
      Eigen::Matrix2d Quu = BtP * B_hat_t.transpose();
      Quu.diagonal() += qp.input_weight;
      const GainMatrix Qux = BtP * A_hat;
      AugmentedMatrix Qxx = A_hat.transpose() * P * A_hat;
      Qxx.diagonal().head<2>() += qp.state_weight;
      const Eigen::Vector2d qu = qp.input_gradient[k] + B_hat_t * r;
      AugmentedVector qx = A_hat.transpose() * r;
      qx.head<2>() += qp.state_gradient[k];
      const Eigen::LLT<Eigen::Matrix2d> llt(Quu);
      if (llt.info() != Eigen::Success) return KktStatus::kSingular;
      feedback_[k] = -llt.solve(Qux);
      feedforward_[k] = -llt.solve(qu);
      P = Qxx + Qux.transpose() * feedback_[k];
      P = 0.5 * (P + P.transpose()).eval();
      p = qx + Qux.transpose() * feedforward_[k];
      if (!P.allFinite() || !p.allFinite()) return KktStatus::kNonFinite;
    }
    information_ = P + qp.arrival_information;
    linear_ = p + qp.arrival_gradient;
    return KktStatus::kOk;
  }

  int horizon_;
  int nx_;
  std::vector<GainMatrix> feedback_;
  std::vector<Eigen::Vector2d> feedforward_;
  AugmentedMatrix information_;
  AugmentedVector linear_;
};

}  // namespace

std::unique_ptr<KktSolver> MakeRiccatiKktSolver(int horizon, int num_parameters) {
  return std::make_unique<RiccatiKktSolver>(horizon, num_parameters);
}

}  // namespace longhaul::internal
