#include "estimation/driver_riccati.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstddef>

namespace longhaul {
namespace {

void ResizeStep(const StageQp& qp, StageStep* step) {
  if (static_cast<int>(step->dxi.size()) != qp.horizon + 1 ||
      (qp.horizon > 0 && step->du[0].size() != qp.input_size) ||
      step->dxi[0].size() != qp.state_size) {
    step->Resize(qp);
  }
}

}  // namespace

// The backward pass by blocks (see the header), with the transposes Aᵀ, Bᵀ, Eᵀ, Q_uξᵀ, Wᵀ and P_ρx
// stored so that every product is a sum of columns times scalars, as the truck's Riccati back end
// (kkt_riccati.cc) does; then the forward pass.
template <int Np>
KktStatus DriverRiccatiSolver::SolveFixed(const StageQp& qp, StageStep* step) {
  constexpr int Nx = kDynamicStates;
  constexpr int Nxi = Nx + Np;
  constexpr int Nu = kInputs;
  constexpr int Nw = Nxi + Nu;
  using Matrix3 = Eigen::Matrix<double, Nx, Nx>;
  using Vector3 = Eigen::Matrix<double, Nx, 1>;
  using Rho = Eigen::Matrix<double, Np, 1>;
  using RhoMatrix = Eigen::Matrix<double, Np, Np>;
  using RhoCoupling = Eigen::Matrix<double, Np, Nx>;  // P_ρx, Eᵀ, Nᵀ
  using Coupling = Eigen::Matrix<double, Nx, Np>;     // E
  using InputJacobian = Eigen::Matrix<double, Nx, Nu>;
  using Xi = Eigen::Matrix<double, Nxi, 1>;
  using XiMatrix = Eigen::Matrix<double, Nxi, Nxi>;
  using GainT = Eigen::Matrix<double, Nxi, Nu>;
  using Gain = Eigen::Matrix<double, Nu, Nxi>;
  using Hessian = Eigen::Matrix<double, Nw, Nw>;
  using Gradient = Eigen::Matrix<double, Nw, 1>;
  using StateMatrix = Eigen::Matrix<double, Nxi, Nxi>;
  using StateInputMatrix = Eigen::Matrix<double, Nxi, Nu>;
  const int horizon = qp.horizon;
  constexpr std::size_t kStageGain = Nu * Nxi + Nu;
  if (gains_.size() != static_cast<std::size_t>(horizon) * kStageGain) {
    gains_.assign(static_cast<std::size_t>(horizon) * kStageGain, 0.0);
  }
  // P = [P_xx P_xρ; P_ρx P_ρρ] by blocks, P_ρx kept (= P_xρᵀ), and p = (p_x, p_ρ).
  const Eigen::Map<const XiMatrix> terminal(qp.terminal_hessian.data());
  Matrix3 Pxx = terminal.template topLeftCorner<Nx, Nx>();
  RhoCoupling Prx = terminal.template bottomLeftCorner<Np, Nx>();
  RhoMatrix Prr = terminal.template bottomRightCorner<Np, Np>();
  const Eigen::Map<const Xi> terminal_gradient(qp.terminal_gradient.data());
  Vector3 px = terminal_gradient.template head<Nx>();
  Rho pr = terminal_gradient.template tail<Np>();
  for (int k = horizon - 1; k >= 0; --k) {
    const Eigen::Map<const Hessian> H(qp.hessian[k].data());
    const Eigen::Map<const Gradient> g(qp.gradient[k].data());
    const Eigen::Map<const StateMatrix> A_full(qp.A[k].data());
    const Eigen::Map<const StateInputMatrix> B_full(qp.B[k].data());
    const Matrix3 A = A_full.template topLeftCorner<Nx, Nx>();
    const Coupling E = A_full.template topRightCorner<Nx, Np>();
    const InputJacobian B = B_full.template topRows<Nx>();
    const Vector3 c = Eigen::Map<const Xi>(qp.c[k].data()).template head<Nx>();
    const Matrix3 At = A.transpose();
    const Eigen::Matrix<double, Nu, Nx> Bt = B.transpose();
    const RhoCoupling Et = E.transpose();
    // r = Pc + p (c has no parameter rows).
    const Vector3 rx = px + Pxx * c;
    const Rho rr = pr + Prx * c;
    // P_xx A, M = P_xx B and Nᵀ = (P_xx E + P_xρ)ᵀ = EᵀP_xx + P_ρx.
    const Matrix3 PA = Pxx * A;
    const InputJacobian M = Pxx * B;
    const RhoCoupling Nt = Et * Pxx + Prx;
    // Q_uu = H_uu + BᵀP_xxB and its Cholesky factor L = [l00 0; l10 l11].
    const Eigen::Matrix<double, Nu, Nu> Quu = Bt * M;
    const double q00 = Quu(0, 0) + H(Nxi, Nxi);
    const double q10 = 0.5 * (Quu(1, 0) + Quu(0, 1)) + H(Nxi + 1, Nxi);
    const double q11 = Quu(1, 1) + H(Nxi + 1, Nxi + 1);
    if (!(q00 > 0.0)) return q00 == q00 ? KktStatus::kSingular : KktStatus::kNonFinite;
    const double l00 = std::sqrt(q00);
    const double l10 = q10 / l00;
    const double d11 = q11 - l10 * l10;
    if (!(d11 > 0.0)) return d11 == d11 ? KktStatus::kSingular : KktStatus::kNonFinite;
    const double l11 = std::sqrt(d11);
    // Q_uξᵀ = H_ξu + [AᵀM; NᵀB] and q_u = g_u + Bᵀr_x.
    GainT Quxt = H.template topRightCorner<Nxi, Nu>();
    Quxt.template topRows<Nx>().noalias() += At * M;
    Quxt.template bottomRows<Np>().noalias() += Nt * B;
    const Eigen::Matrix<double, Nu, 1> gu = g.template tail<Nu>() + Bt * rx;
    // Wᵀ = (L⁻¹Q_uξ)ᵀ, w = L⁻¹q_u (forward substitution).
    const double inv00 = 1.0 / l00;
    const double inv11 = 1.0 / l11;
    GainT Wt;
    Wt.col(0) = inv00 * Quxt.col(0);
    Wt.col(1) = inv11 * (Quxt.col(1) - l10 * Wt.col(0));
    Eigen::Matrix<double, Nu, 1> w;
    w(0) = inv00 * gu(0);
    w(1) = inv11 * (gu(1) - l10 * w(0));
    // K = −L⁻ᵀW, k = −L⁻ᵀw (back substitution).
    GainT Kt;
    Kt.col(1) = -inv11 * Wt.col(1);
    Kt.col(0) = -inv00 * (Wt.col(0) + l10 * Kt.col(1));
    Eigen::Map<Gain>(gains_.data() + k * kStageGain) = Kt.transpose();
    double* feedforward = gains_.data() + k * kStageGain + Nu * Nxi;
    feedforward[1] = -inv11 * w(1);
    feedforward[0] = -inv00 * (w(0) + l10 * feedforward[1]);
    // P_k = Q_ξξ − WᵀW, p_k = q_ξ − Wᵀw, by blocks.
    XiMatrix WtW;
    WtW.noalias() = Wt * Wt.transpose();
    const Xi Wtw = Wt * w;
    const Matrix3 Pxx_new =
        H.template topLeftCorner<Nx, Nx>() + At * PA - WtW.template topLeftCorner<Nx, Nx>();
    const RhoCoupling Prx_new =
        H.template block<Np, Nx>(Nx, 0) + Nt * A - WtW.template bottomLeftCorner<Np, Nx>();
    const RhoMatrix Prr_new = H.template block<Np, Np>(Nx, Nx) + Nt * E + Et * Prx.transpose() +
                              Prr - WtW.template bottomRightCorner<Np, Np>();
    px = g.template head<Nx>() + At * rx - Wtw.template head<Nx>();
    pr = g.template segment<Np>(Nx) + Et * rx + rr - Wtw.template tail<Np>();
    Pxx = 0.5 * (Pxx_new + Pxx_new.transpose());
    Prx = Prx_new;
    Prr = 0.5 * (Prr_new + Prr_new.transpose());
  }
  XiMatrix P;
  P.template topLeftCorner<Nx, Nx>() = Pxx;
  P.template bottomLeftCorner<Np, Nx>() = Prx;
  P.template topRightCorner<Nx, Np>() = Prx.transpose();
  P.template bottomRightCorner<Np, Np>() = Prr;
  Xi p;
  p << px, pr;
  information_ = P;
  if (!P.allFinite() || !p.allFinite()) return KktStatus::kNonFinite;
  const Eigen::LLT<XiMatrix> llt(P);
  if (llt.info() != Eigen::Success) return KktStatus::kSingular;
  const Xi dxi0 = -llt.solve(p);
  if (!dxi0.allFinite()) return KktStatus::kNonFinite;
  // Forward: Δu_k = K_kΔξ_k + k_k, Δx_{k+1} = AΔx_k + EΔρ + BΔu_k + c_k, Δρ constant.
  const Rho drho = dxi0.template tail<Np>();
  Vector3 dx = dxi0.template head<Nx>();
  for (int k = 0; k < horizon; ++k) {
    Eigen::Map<Xi> dxi(step->dxi[k].data());
    dxi.template head<Nx>() = dx;
    dxi.template tail<Np>() = drho;
    const Eigen::Map<const Gain> K(gains_.data() + k * kStageGain);
    const Eigen::Map<const Eigen::Matrix<double, Nu, 1>> feedforward(gains_.data() +
                                                                     k * kStageGain + Nu * Nxi);
    const Eigen::Matrix<double, Nu, 1> du = K * dxi + feedforward;
    Eigen::Map<Eigen::Matrix<double, Nu, 1>>(step->du[k].data()) = du;
    const Eigen::Map<const StateMatrix> A_full(qp.A[k].data());
    const Eigen::Map<const StateInputMatrix> B_full(qp.B[k].data());
    dx = A_full.template topLeftCorner<Nx, Nx>() * dx +
         A_full.template topRightCorner<Nx, Np>() * drho + B_full.template topRows<Nx>() * du +
         Eigen::Map<const Xi>(qp.c[k].data()).template head<Nx>();
  }
  Eigen::Map<Xi> last(step->dxi[horizon].data());
  last.template head<Nx>() = dx;
  last.template tail<Np>() = drho;
  if (!dx.allFinite()) return KktStatus::kNonFinite;
  return KktStatus::kOk;
}

KktStatus DriverRiccatiSolver::Solve(const StageQp& qp, StageStep* step) {
  ResizeStep(qp, step);
  if (qp.input_size == kInputs && qp.horizon > 0) {
    switch (qp.state_size - kDynamicStates) {
      case 1:
        return SolveFixed<1>(qp, step);
      case 2:
        return SolveFixed<2>(qp, step);
      case 3:
        return SolveFixed<3>(qp, step);
      default:
        break;
    }
  }
  const KktStatus status = general_.Solve(qp, step);
  if (status == KktStatus::kOk) information_ = general_.initial_information();
  return status;
}

}  // namespace longhaul
