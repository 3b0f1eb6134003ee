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
//
// Euler stages (issue 14, third round). The truck's forward Euler step has A = [1 h; 0 a] and zero
// rows of s in B and E, so B̂ = e_v βᵀ has rank one, Q_uu = H_u + P_vv ββᵀ is a rank-one update of
// the diagonal H_u, Q_uξ = βπ with π the row of v in PÂ, and the gain K_k = −κπ has rank one.
// Sherman–Morrison then needs one division and no square root per stage, P_k is a rank-one
// downdate of ÂᵀPÂ + H_ξ, and ÂᵀPÂ costs only the products with the stage's non-trivial entries
// (EulerStages below, with the bound that keeps its one subtraction accurate). Any other stage
// takes the general form above; both give the same step to rounding (test_rti_fixed_size).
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

  // (κ, π) of a rank-one gain K = −κπ (Euler stages).
  using RankOneGain = Eigen::Matrix<double, 2 + kNx, 1>;

  explicit RiccatiKktSolver(int horizon)
      : horizon_(horizon),
        feedback_(horizon, Gain::Zero()),
        rank_one_gain_(horizon, RankOneGain::Zero()),
        rank_one_(horizon, 0),
        feedforward_(horizon) {}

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
      const StageLinearization& stage = qp.dynamics[k];
      if (rank_one_[k]) {
        // Δu = k_k − κ (π·Δξ), Δx' = (Δs + hΔv, aΔv + e·Δρ + β·Δu) + c (Euler stage).
        const RankOneGain& g = rank_one_gain_[k];
        double projection = g(2) * dx(0) + g(3) * dx(1);
        double coupling = 0.0;
        for (int m = 0; m < Np; ++m) {
          projection += g(4 + m) * drho(m);
          coupling += stage.E(1, m) * drho(m);
        }
        const Eigen::Vector2d du(feedforward_[k](0) - g(0) * projection,
                                 feedforward_[k](1) - g(1) * projection);
        step->du[k] = du;
        const double next_s = dx(0) + stage.A(0, 1) * dx(1) + stage.defect(0);
        dx(1) = stage.A(1, 1) * dx(1) + coupling + stage.B(1, 0) * du(0) + stage.B(1, 1) * du(1) +
                stage.defect(1);
        dx(0) = next_s;
        continue;
      }
      const Eigen::Vector2d du = feedback_[k].template leftCols<2>() * dx +
                                 feedback_[k].template rightCols<Np>() * drho + feedforward_[k];
      step->du[k] = du;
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
  // The cost-to-go V_k(ξ) = ½ξᵀP_kξ + p_kᵀξ by blocks; P_ρx = P_xρᵀ is kept (the products below
  // then need no transposes).
  struct CostToGo {
    Eigen::Matrix2d Pxx;
    RhoCoupling Prx;
    RhoMatrix Prr;
    Eigen::Vector2d px;
    Rho pr;
  };

  // The backward recursion; leaves P_0 + Π in information_ and p_0 + Π(ξ_0 − ξ̄) in linear_.
  KktStatus Backward(const WindowQp& qp) {
    CostToGo V;
    V.Pxx = qp.state_weight.asDiagonal();
    V.Prx.setZero();
    V.Prr.setZero();
    V.px = qp.state_gradient[horizon_];
    V.pr.setZero();
    // The Euler stages' Sherman–Morrison form needs H_u = diag(input_weight) positive definite.
    const bool positive_inputs = qp.input_weight(0) > 0.0 && qp.input_weight(1) > 0.0 &&
                                 std::isfinite(qp.input_weight(0) + qp.input_weight(1));
    const Eigen::Vector2d inverse_input_weight = qp.input_weight.cwiseInverse();
    for (int k = horizon_ - 1; k >= 0; --k) {
      if (positive_inputs) {
        k = EulerStages(qp, k, inverse_input_weight, &V);
        if (k < 0) break;
      }
      rank_one_[k] = 0;
      const KktStatus status = GeneralStage(qp, k, &V);
      if (status != KktStatus::kOk) return status;
    }
    const Coupling Pxr = V.Prx.transpose();
    information_.template topLeftCorner<2, 2>() = V.Pxx;
    information_.template topRightCorner<2, Np>() = Pxr;
    information_.template bottomLeftCorner<Np, 2>() = Pxr.transpose();
    information_.template bottomRightCorner<Np, Np>() = V.Prr;
    information_ += Eigen::Map<const XiMatrix>(qp.arrival_information.data());
    linear_.template head<2>() = V.px;
    linear_.template tail<Np>() = V.pr;
    linear_ += Eigen::Map<const Xi>(qp.arrival_gradient.data());
    if (!information_.allFinite() || !linear_.allFinite()) return KktStatus::kNonFinite;
    return KktStatus::kOk;
  }

  // Whether the stage has the structure of the truck's forward Euler step, x_{k+1} = (s + h v,
  // a v + β·u + e·ρ) + c: A = [1 h; 0 a], B = [0 0; βᵀ], E = [0; eᵀ].
  static bool IsEulerStage(const StageLinearization& stage) {
    bool structured = stage.A(0, 0) == 1.0 && stage.A(1, 0) == 0.0 && stage.B(0, 0) == 0.0 &&
                      stage.B(0, 1) == 0.0;
    for (int j = 0; j < Np; ++j) structured = structured && stage.E(0, j) == 0.0;
    return structured;
  }

  // Backward steps on the Euler stages k, k − 1, … (IsEulerStage) with H_u = D =
  // diag(input_weight) > 0: the recursion above with B̂ = e_v βᵀ of rank one (e_v the unit vector
  // of v). With π = e_vᵀPÂ (the row of v in PÂ), Q_uu = D + P_vv ββᵀ and Q_uξ = βπ, so by
  // Sherman–Morrison, with δ = D⁻¹β, s = βᵀδ and d = 1 + P_vv s,
  //   κ = Q_uu⁻¹β = δ/d,  σ = βᵀQ_uu⁻¹β = s/d,  βᵀQ_uu⁻¹q_u = δᵀq_u/d,
  //   Q_uu⁻¹q_u = D⁻¹q_u − κ P_vv δᵀq_u,
  //   K_k = −κπ (stored as κ and π),  k_k = −Q_uu⁻¹q_u,
  //   P_k = ÂᵀPÂ + H_ξ − σ πᵀπ,  p_k = Âᵀr + g_ξ − (βᵀQ_uu⁻¹q_u) πᵀ,
  // and ÂᵀPÂ by the zeros and ones of Â (upper triangle, mirrored). One division per stage and
  // no square root (the general stage has two of each on its critical path). Q_uu is positive
  // definite iff d > 0. The one subtraction, in Q_uu⁻¹q_u, cancels at most a factor d of its
  // terms, so a stage is taken only for d ≤ 2 (at most one bit lost; the truck windows have
  // P_vv s ≈ 1e-3). Returns the first stage not taken (not Euler, d ∉ (0, 2], or NaN), −1 after
  // stage 0; *V then holds the cost-to-go after the last stage taken.
  int EulerStages(const WindowQp& qp, int k, const Eigen::Vector2d& inverse_input_weight,
                  CostToGo* V) {
    // The cost-to-go in locals (registers), the upper triangle of P_ρρ only.
    double P00 = V->Pxx(0, 0), P01 = V->Pxx(0, 1), P11 = V->Pxx(1, 1);
    double P0r[Np], P1r[Np], Prr[Np][Np], pr[Np];
    for (int m = 0; m < Np; ++m) {
      P0r[m] = V->Prx(m, 0);
      P1r[m] = V->Prx(m, 1);
      pr[m] = V->pr(m);
      for (int n = 0; n <= m; ++n) Prr[n][m] = V->Prr(n, m);
    }
    double px0 = V->px(0), px1 = V->px(1);
    const double iw0 = inverse_input_weight(0), iw1 = inverse_input_weight(1);
    const double qx0 = qp.state_weight(0), qx1 = qp.state_weight(1);
    for (; k >= 0; --k) {
      const StageLinearization& stage = qp.dynamics[k];
      if (!IsEulerStage(stage)) break;
      const double b0 = stage.B(1, 0);
      const double b1 = stage.B(1, 1);
      const double delta0 = iw0 * b0;
      const double delta1 = iw1 * b1;
      const double s = b0 * delta0 + b1 * delta1;
      const double d = 1.0 + P11 * s;
      if (!(d > 0.0 && d <= 2.0)) break;
      const double inverse_d = 1.0 / d;
      const double h = stage.A(0, 1);
      const double a = stage.A(1, 1);
      const double c0 = stage.defect(0);
      const double c1 = stage.defect(1);
      double e[Np];
      for (int m = 0; m < Np; ++m) e[m] = stage.E(1, m);
      // r = Pĉ + p.
      const double r0 = px0 + P00 * c0 + P01 * c1;
      const double r1 = px1 + P01 * c0 + P11 * c1;
      // π = e_vᵀPÂ = (P_sv, h P_sv + a P_vv, e_m P_vv + P_vρ_m); x0 = e_sᵀPÂ past its first entry.
      const double pi0 = P01;
      const double pi1 = h * P01 + a * P11;
      const double x01 = h * P00 + a * P01;
      double pir[Np], x0r[Np];
      for (int m = 0; m < Np; ++m) {
        pir[m] = e[m] * P11 + P1r[m];
        x0r[m] = e[m] * P01 + P0r[m];
      }
      // q_u = g_u + β r_v, κ, σ, βᵀQ_uu⁻¹q_u and k_k.
      const double gu0 = qp.input_gradient[k](0) + b0 * r1;
      const double gu1 = qp.input_gradient[k](1) + b1 * r1;
      const double kappa0 = delta0 * inverse_d;
      const double kappa1 = delta1 * inverse_d;
      const double sigma = s * inverse_d;
      const double t = delta0 * gu0 + delta1 * gu1;
      const double tau = t * inverse_d;
      const double pt = P11 * t;
      feedforward_[k](0) = kappa0 * pt - iw0 * gu0;
      feedforward_[k](1) = kappa1 * pt - iw1 * gu1;
      RankOneGain& gain = rank_one_gain_[k];
      gain(0) = kappa0;
      gain(1) = kappa1;
      gain(2) = pi0;
      gain(3) = pi1;
      for (int m = 0; m < Np; ++m) gain(4 + m) = pir[m];
      rank_one_[k] = 1;
      // p_k = Âᵀr + g_ξ − (βᵀQ_uu⁻¹q_u) πᵀ, with r_ρ = p_ρ + P_ρx c.
      const Eigen::Vector2d& g = qp.state_gradient[k];
      for (int m = 0; m < Np; ++m) {
        pr[m] = e[m] * r1 + (pr[m] + P0r[m] * c0 + P1r[m] * c1) - tau * pir[m];
      }
      px0 = g(0) + r0 - tau * pi0;
      px1 = g(1) + (h * r0 + a * r1) - tau * pi1;
      // P_k = ÂᵀPÂ + H_ξ − σ πᵀπ: (ÂᵀPÂ)_ss = P_ss, _sv = x01, _sρ = x0r, _vv = h x01 + a π_v,
      // _vρ = h x0r + a π_ρ, _ρρ(n, m) = e_n π_ρm + e_m P_ρn,v + P_ρρ(n, m).
      double spr[Np];
      for (int m = 0; m < Np; ++m) spr[m] = sigma * pir[m];
      for (int m = 0; m < Np; ++m) {
        for (int n = 0; n <= m; ++n) {
          Prr[n][m] = e[n] * pir[m] + e[m] * P1r[n] + Prr[n][m] - spr[n] * pir[m];
        }
      }
      for (int m = 0; m < Np; ++m) {
        P0r[m] = x0r[m] - spr[m] * pi0;
        P1r[m] = (h * x0r[m] + a * pir[m]) - spr[m] * pi1;
      }
      const double sp0 = sigma * pi0;
      P00 = P00 + qx0 - sp0 * pi0;
      P01 = x01 - sp0 * pi1;
      P11 = (h * x01 + a * pi1) + qx1 - sigma * pi1 * pi1;
    }
    V->Pxx(0, 0) = P00;
    V->Pxx(0, 1) = V->Pxx(1, 0) = P01;
    V->Pxx(1, 1) = P11;
    for (int m = 0; m < Np; ++m) {
      V->Prx(m, 0) = P0r[m];
      V->Prx(m, 1) = P1r[m];
      V->pr(m) = pr[m];
      for (int n = 0; n <= m; ++n) V->Prr(n, m) = V->Prr(m, n) = Prr[n][m];
    }
    V->px(0) = px0;
    V->px(1) = px1;
    return k;
  }

  // One backward step on any stage: the block products above and a 2×2 Cholesky of Q_uu. Not
  // inlined: the truck's windows never take it, and inlined it crowds the Euler stage's registers.
  [[gnu::noinline]] KktStatus GeneralStage(const WindowQp& qp, int k, CostToGo* V) {
    const Eigen::Vector2d qx = qp.state_weight;
    const Eigen::Vector2d qu = qp.input_weight;
    Eigen::Matrix2d& Pxx = V->Pxx;
    RhoCoupling& Prx = V->Prx;
    RhoMatrix& Prr = V->Prr;
    Eigen::Vector2d& px = V->px;
    Rho& pr = V->pr;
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
    return KktStatus::kOk;
  }

  int horizon_;
  std::vector<Gain> feedback_;              // K_k of the general stages
  std::vector<RankOneGain> rank_one_gain_;  // (κ, π) of the Euler stages, K_k = −κπ
  std::vector<unsigned char> rank_one_;     // whether stage k took the Euler form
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
    case 4:
      return std::make_unique<RiccatiKktSolver<4>>(horizon);
    default:
      break;
  }
  throw std::invalid_argument("MakeRiccatiKktSolver: between 1 and 4 estimated parameters");
}

}  // namespace longhaul::internal
