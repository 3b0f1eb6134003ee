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
//
// Implementation (issue 14). The number of estimated parameters n_ρ ∈ {1, 2, 3} is a template
// argument chosen once at construction, so every block has its size at compile time. The products
// with Â and B̂ are taken block by block on P = [P_xx P_xρ; P_ρx P_ρρ] (the zero and identity blocks
// of Â, B̂ are never multiplied):
//   M = P_xx B,  N = P_xx E + P_xρ,
//   Q_uu = H_u + BᵀM,  Q_uξ = [MᵀA, BᵀN],
//   Q_ξξ = H_ξ + [AᵀP_xxA, AᵀN; ·, EᵀN + P_xρᵀE + P_ρρ],  r_x = p_x + P_xx c,  r_ρ = p_ρ + P_xρᵀc,
// and Q_uu = LLᵀ (a 2×2 Cholesky written out) gives W = L⁻¹Q_uξ, w = L⁻¹q_u and
//   P_k = Q_ξξ − WᵀW,  p_k = q_ξ − Wᵀw,  K_k = −L⁻ᵀW,  k_k = −L⁻ᵀw.
// The transposes Aᵀ, Bᵀ, Eᵀ, Wᵀ and P_ρx are stored, so that every product is a sum of columns
// times scalars (Eigen then needs no horizontal additions: 14 % fewer instructions, callgrind).
// Only the upper triangle of P_k is formed; it is mirrored, so P_k is symmetric exactly.
// Nothing is allocated after construction.
#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "estimation/kkt.h"

namespace longhaul::internal {
namespace {

template <int Np>
class RiccatiKktSolver final : public KktSolver {
 public:
  static constexpr int kNx = 2 + Np;
  using Xi = Eigen::Matrix<double, kNx, 1>;
  using XiMatrix = Eigen::Matrix<double, kNx, kNx>;
  using Gain = Eigen::Matrix<double, 2, kNx>;
  using Rho = Eigen::Matrix<double, Np, 1>;
  using RhoMatrix = Eigen::Matrix<double, Np, Np>;
  using Coupling = Eigen::Matrix<double, 2, Np>;
  using RhoCoupling = Eigen::Matrix<double, Np, 2>;
  using GainT = Eigen::Matrix<double, kNx, 2>;

  explicit RiccatiKktSolver(int horizon)
      : horizon_(horizon), feedback_(horizon, Gain::Zero()), feedforward_(horizon) {}

  KktBackend backend() const override { return KktBackend::kRiccati; }

  KktStatus Solve(const WindowQp& qp, WindowStep* step) override {
    const KktStatus status = Backward(qp);
    if (status != KktStatus::kOk) return status;
    // Δξ_0 from the information on ξ_0.
    const Eigen::LLT<XiMatrix> llt(information_);
    if (llt.info() != Eigen::Success) return KktStatus::kSingular;
    const Xi dxi0 = -llt.solve(linear_);
    if (!dxi0.allFinite()) return KktStatus::kNonFinite;
    const Rho drho = dxi0.template tail<Np>();
    step->drho = drho;
    step->lambda.clear();
    Eigen::Vector2d dx = dxi0.template head<2>();
    for (int k = 0; k < horizon_; ++k) {
      step->dx[k] = dx;
      const Eigen::Vector2d du = feedback_[k].template leftCols<2>() * dx +
                                 feedback_[k].template rightCols<Np>() * drho + feedforward_[k];
      step->du[k] = du;
      const StageLinearization& stage = qp.dynamics[k];
      dx = stage.A * dx + Eigen::Map<const Coupling>(stage.E.data()) * drho + stage.B * du +
           stage.defect;
    }
    step->dx[horizon_] = dx;
    if (!dx.allFinite()) return KktStatus::kNonFinite;
    return KktStatus::kOk;
  }

  KktStatus ParameterCovariance(const WindowQp& qp, ParameterMatrix* covariance) override {
    const KktStatus status = Backward(qp);
    if (status != KktStatus::kOk) return status;
    const Eigen::LLT<XiMatrix> llt(information_);
    if (llt.info() != Eigen::Success) return KktStatus::kSingular;
    const XiMatrix inverse = llt.solve(XiMatrix::Identity());
    covariance->resize(Np, Np);
    for (int j = 0; j < Np; ++j) {
      for (int i = 0; i < Np; ++i) (*covariance)(i, j) = inverse(2 + i, 2 + j);
    }
    if (!covariance->allFinite()) return KktStatus::kNonFinite;
    return KktStatus::kOk;
  }

 private:
  // The backward recursion; leaves P_0 + Π in information_ and p_0 + Π(ξ_0 − ξ̄) in linear_.
  KktStatus Backward(const WindowQp& qp) {
    const Eigen::Vector2d qx = qp.state_weight;
    const Eigen::Vector2d qu = qp.input_weight;
    // P and p by blocks; P_ρx = P_xρᵀ is kept (the products below then need no transposes).
    Eigen::Matrix2d Pxx = qx.asDiagonal();
    RhoCoupling Prx = RhoCoupling::Zero();
    RhoMatrix Prr = RhoMatrix::Zero();
    Eigen::Vector2d px = qp.state_gradient[horizon_];
    Rho pr = Rho::Zero();
    for (int k = horizon_ - 1; k >= 0; --k) {
      const StageLinearization& stage = qp.dynamics[k];
      const Eigen::Matrix2d& A = stage.A;
      const Eigen::Matrix2d& B = stage.B;
      const Eigen::Map<const Coupling> E(stage.E.data());
      const Eigen::Vector2d& c = stage.defect;
      // Transposes stored, so that every product is a sum of columns times scalars.
      const Eigen::Matrix2d At = A.transpose();
      const Eigen::Matrix2d Bt = B.transpose();
      const RhoCoupling Et = E.transpose();
      // r = Pĉ + p.
      const Eigen::Vector2d rx = px + Pxx * c;
      const Rho rr = pr + Prx * c;
      // P_xx A, M = P_xx B and Nᵀ = (P_xx E + P_xρ)ᵀ = EᵀP_xx + P_ρx.
      const Eigen::Matrix2d PA = Pxx * A;
      const Eigen::Matrix2d M = Pxx * B;
      const RhoCoupling Nt = Et * Pxx + Prx;
      // Q_uu = H_u + BᵀP_xxB and its Cholesky factor L = [l00 0; l10 l11].
      const Eigen::Matrix2d Quu = Bt * M;
      const double q00 = Quu(0, 0) + qu(0);
      const double q10 = 0.5 * (Quu(1, 0) + Quu(0, 1));
      const double q11 = Quu(1, 1) + qu(1);
      if (!(q00 > 0.0)) return q00 == q00 ? KktStatus::kSingular : KktStatus::kNonFinite;
      const double l00 = std::sqrt(q00);
      const double l10 = q10 / l00;
      const double d11 = q11 - l10 * l10;
      if (!(d11 > 0.0)) return d11 == d11 ? KktStatus::kSingular : KktStatus::kNonFinite;
      const double l11 = std::sqrt(d11);
      // Q_uξᵀ = [AᵀM; NᵀB] and q_u = g_u + Bᵀr_x.
      GainT Quxt;
      Quxt.template topRows<2>().noalias() = At * M;
      Quxt.template bottomRows<Np>().noalias() = Nt * B;
      const Eigen::Vector2d gu = qp.input_gradient[k] + Bt * rx;
      // Wᵀ = (L⁻¹Q_uξ)ᵀ, w = L⁻¹q_u (forward substitution).
      const double inv00 = 1.0 / l00;
      const double inv11 = 1.0 / l11;
      GainT Wt;
      Wt.col(0) = inv00 * Quxt.col(0);
      Wt.col(1) = inv11 * (Quxt.col(1) - l10 * Wt.col(0));
      Eigen::Vector2d w;
      w(0) = inv00 * gu(0);
      w(1) = inv11 * (gu(1) - l10 * w(0));
      // K = −L⁻ᵀW, k = −L⁻ᵀw (back substitution).
      GainT Kt;
      Kt.col(1) = -inv11 * Wt.col(1);
      Kt.col(0) = -inv00 * (Wt.col(0) + l10 * Kt.col(1));
      feedback_[k] = Kt.transpose();
      Eigen::Vector2d& kff = feedforward_[k];
      kff(1) = -inv11 * w(1);
      kff(0) = -inv00 * (w(0) + l10 * kff(1));
      // P_k = Q_ξξ − WᵀW, p_k = q_ξ − Wᵀw, by blocks.
      XiMatrix WtW;
      WtW.noalias() = Wt * Wt.transpose();
      const Xi Wtw = Wt * w;
      Eigen::Matrix2d Pxx_new = At * PA - WtW.template topLeftCorner<2, 2>();
      Pxx_new(0, 0) += qx(0);
      Pxx_new(1, 1) += qx(1);
      const RhoCoupling Prx_new = Nt * A - WtW.template bottomLeftCorner<Np, 2>();
      const RhoMatrix S = Et * Prx.transpose();
      RhoMatrix Prr_new = Nt * E + S + Prr - WtW.template bottomRightCorner<Np, Np>();
      px = qp.state_gradient[k] + At * rx - Wtw.template head<2>();
      pr = Et * rx + rr - Wtw.template tail<Np>();
      Pxx(0, 0) = Pxx_new(0, 0);
      Pxx(1, 1) = Pxx_new(1, 1);
      Pxx(0, 1) = Pxx(1, 0) = 0.5 * (Pxx_new(0, 1) + Pxx_new(1, 0));
      Prx = Prx_new;
      if constexpr (Np == 1) {
        Prr = Prr_new;
      } else {
        Prr = 0.5 * (Prr_new + Prr_new.transpose());
      }
    }
    const Coupling Pxr = Prx.transpose();
    information_.template topLeftCorner<2, 2>() = Pxx;
    information_.template topRightCorner<2, Np>() = Pxr;
    information_.template bottomLeftCorner<Np, 2>() = Pxr.transpose();
    information_.template bottomRightCorner<Np, Np>() = Prr;
    information_ += Eigen::Map<const XiMatrix>(qp.arrival_information.data());
    linear_.template head<2>() = px;
    linear_.template tail<Np>() = pr;
    linear_ += Eigen::Map<const Xi>(qp.arrival_gradient.data());
    if (!information_.allFinite() || !linear_.allFinite()) return KktStatus::kNonFinite;
    return KktStatus::kOk;
  }

  int horizon_;
  std::vector<Gain> feedback_;
  std::vector<Eigen::Vector2d> feedforward_;
  XiMatrix information_;
  Xi linear_;
};

}  // namespace

std::unique_ptr<KktSolver> MakeRiccatiKktSolver(int horizon, int num_parameters) {
  switch (num_parameters) {
    case 1:
      return std::make_unique<RiccatiKktSolver<1>>(horizon);
    case 2:
      return std::make_unique<RiccatiKktSolver<2>>(horizon);
    case 3:
      return std::make_unique<RiccatiKktSolver<3>>(horizon);
    default:
      break;
  }
  throw std::invalid_argument("MakeRiccatiKktSolver: between 1 and 3 estimated parameters");
}

}  // namespace longhaul::internal
