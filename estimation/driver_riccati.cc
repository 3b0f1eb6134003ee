#include "estimation/driver_riccati.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstddef>

namespace longhaul {
namespace {

// The backward pass by blocks (see the header), on plain arrays of compile-time size so that
// every loop unrolls: with Y = P_{·x}G (the x columns of P times G: P_xxG on the x rows, P_ρxG on
// the ρ rows), Q = H + GᵀY_x + (Y_ρ on the ρ rows and its transpose on the ρ columns) + P_ρρ, of
// which only the upper triangle is formed; then the Schur complement on the inputs by the 2 × 2
// inverse. The upper
// triangle of P_k is formed and mirrored, so P_k is symmetric exactly. Leaves P_0 in P
// (column-major) and p_0 in p.
template <int Np>
[[gnu::always_inline]] inline KktStatus BackwardPass(const StageQp& qp, double* gains,
                                                     double* P_out, double* p_out) {
  constexpr int Nx = DriverRiccatiSolver::kDynamicStates;
  constexpr int Nxi = Nx + Np;
  constexpr int Nu = DriverRiccatiSolver::kInputs;
  constexpr int Nw = Nxi + Nu;
  constexpr std::size_t kStageGain = Nu * Nxi + Nu;
  const int horizon = qp.horizon;
  double P[Nxi][Nxi];  // P[i][j], symmetric
  double p[Nxi];
  _Pragma("GCC unroll 16") for (int j = 0; j < Nxi; ++j) {
    p[j] = qp.terminal_gradient(j);
    _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) P[i][j] = qp.terminal_hessian(i, j);
  }
  for (int k = horizon - 1; k >= 0; --k) {
    const double* H = qp.hessian[k].data();  // column-major, leading dimension Nw
    const double* g = qp.gradient[k].data();
    const double* A = qp.A[k].data();  // column-major, leading dimension Nxi
    const double* B = qp.B[k].data();
    const double* c = qp.c[k].data();
    // G = [A_x E B_x]: the x rows of [A B].
    double G[Nx][Nw];
    _Pragma("GCC unroll 16") for (int m = 0; m < Nx; ++m) {
      _Pragma("GCC unroll 16") for (int j = 0; j < Nxi; ++j) G[m][j] = A[j * Nxi + m];
      _Pragma("GCC unroll 16") for (int l = 0; l < Nu; ++l) G[m][Nxi + l] = B[l * Nxi + m];
    }
    // r = Pc + p and Y = P_{·x}G.
    double r[Nxi];
    double Y[Nxi][Nw];
    _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) {
      r[i] = p[i] + P[i][0] * c[0] + P[i][1] * c[1] + P[i][2] * c[2];
      _Pragma("GCC unroll 16") for (int j = 0; j < Nw; ++j) {
        Y[i][j] = P[i][0] * G[0][j] + P[i][1] * G[1][j] + P[i][2] * G[2][j];
      }
    }
    // Q = H + [A B]ᵀP[A B] (upper triangle) and q = g + [A B]ᵀr.
    double Q[Nw][Nw];
    double q[Nw];
    _Pragma("GCC unroll 16") for (int j = 0; j < Nw; ++j) {
      q[j] = g[j] + G[0][j] * r[0] + G[1][j] * r[1] + G[2][j] * r[2];
      if (j >= Nx && j < Nxi) q[j] += r[j];
      _Pragma("GCC unroll 16") for (int i = 0; i <= j; ++i) {
        double value = H[j * Nw + i] + G[0][i] * Y[0][j] + G[1][i] * Y[1][j] + G[2][i] * Y[2][j];
        if (i >= Nx && i < Nxi) value += Y[i][j];
        if (j >= Nx && j < Nxi) value += Y[j][i];
        if (i >= Nx && j < Nxi) value += P[i][j];
        Q[i][j] = value;
      }
    }
    // Q_uu⁻¹ = [q11 −q10; −q10 q00]/det: one division on the path from P_{k+1} to P_k, where
    // a Cholesky factor puts two square roots and two divisions in series. Q_uu is positive
    // definite iff q00 > 0 and det > 0.
    const double q00 = Q[Nxi][Nxi];
    const double q10 = Q[Nxi][Nxi + 1];
    const double q11 = Q[Nxi + 1][Nxi + 1];
    const double det = q00 * q11 - q10 * q10;
    if (!(q00 > 0.0)) return q00 == q00 ? KktStatus::kSingular : KktStatus::kNonFinite;
    if (!(det > 0.0)) return det == det ? KktStatus::kSingular : KktStatus::kNonFinite;
    const double inverse_det = 1.0 / det;
    const double i00 = q11 * inverse_det, i10 = -q10 * inverse_det, i11 = q00 * inverse_det;
    // Z = Q_uu⁻¹Q_uξ, z = Q_uu⁻¹q_u; K = −Z, k = −z.
    double Z0[Nxi], Z1[Nxi];
    double* gain = gains + k * kStageGain;  // K column-major (Nu × Nxi), then k
    _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) {
      Z0[i] = i00 * Q[i][Nxi] + i10 * Q[i][Nxi + 1];
      Z1[i] = i10 * Q[i][Nxi] + i11 * Q[i][Nxi + 1];
      gain[i * Nu] = -Z0[i];
      gain[i * Nu + 1] = -Z1[i];
    }
    const double z0 = i00 * q[Nxi] + i10 * q[Nxi + 1];
    const double z1 = i10 * q[Nxi] + i11 * q[Nxi + 1];
    gain[Nu * Nxi] = -z0;
    gain[Nu * Nxi + 1] = -z1;
    // P_k = Q_ξξ − Q_ξuZ, p_k = q_ξ − Q_ξuz (upper triangle, mirrored).
    _Pragma("GCC unroll 16") for (int j = 0; j < Nxi; ++j) {
      p[j] = q[j] - Q[j][Nxi] * z0 - Q[j][Nxi + 1] * z1;
      _Pragma("GCC unroll 16") for (int i = 0; i <= j; ++i) {
        const double value = Q[i][j] - Q[i][Nxi] * Z0[j] - Q[i][Nxi + 1] * Z1[j];
        P[i][j] = value;
        P[j][i] = value;
      }
    }
  }
  for (int j = 0; j < Nxi; ++j) {
    p_out[j] = p[j];
    for (int i = 0; i < Nxi; ++i) P_out[j * Nxi + i] = P[i][j];
  }
  return KktStatus::kOk;
}

// The backward pass compiled for the baseline and for x86-64-v3 (AVX2 + FMA), chosen at run time
// (target_clones, as the Monte Carlo's batch functions): FMA fuses each of its ≈ 270
// multiply-adds per stage.
#define LONGHAUL_DRIVER_BACKWARD_CLONE(NAME, NP)                              \
  __attribute__((target_clones("arch=x86-64-v3", "default"))) KktStatus NAME( \
      const StageQp& qp, double* gains, double* P, double* p) {               \
    return BackwardPass<NP>(qp, gains, P, p);                                 \
  }
LONGHAUL_DRIVER_BACKWARD_CLONE(BackwardPass1, 1)
LONGHAUL_DRIVER_BACKWARD_CLONE(BackwardPass2, 2)
LONGHAUL_DRIVER_BACKWARD_CLONE(BackwardPass3, 3)
#undef LONGHAUL_DRIVER_BACKWARD_CLONE

}  // namespace

template <int Np>
KktStatus DriverRiccatiSolver::SolveFixed(const StageQp& qp, StageStep* step) {
  constexpr int Nx = kDynamicStates;
  constexpr int Nxi = Nx + Np;
  constexpr int Nu = kInputs;
  using Xi = Eigen::Matrix<double, Nxi, 1>;
  using XiMatrix = Eigen::Matrix<double, Nxi, Nxi>;
  const int horizon = qp.horizon;
  constexpr std::size_t kStageGain = Nu * Nxi + Nu;
  if (gains_.size() != static_cast<std::size_t>(horizon) * kStageGain) {
    gains_.assign(static_cast<std::size_t>(horizon) * kStageGain, 0.0);
  }
  XiMatrix information;
  Xi linear;
  const KktStatus backward =
      Np == 1   ? BackwardPass1(qp, gains_.data(), information.data(), linear.data())
      : Np == 2 ? BackwardPass2(qp, gains_.data(), information.data(), linear.data())
                : BackwardPass3(qp, gains_.data(), information.data(), linear.data());
  if (backward != KktStatus::kOk) return backward;
  information_ = information;
  if (!information.allFinite() || !linear.allFinite()) return KktStatus::kNonFinite;
  const Eigen::LLT<XiMatrix> llt(information);
  if (llt.info() != Eigen::Success) return KktStatus::kSingular;
  const Xi dxi0 = -llt.solve(linear);
  if (!dxi0.allFinite()) return KktStatus::kNonFinite;
  // Forward: Δu_k = K_kΔξ_k + k_k, Δx_{k+1} = A_xΔx_k + EΔρ + B_xΔu_k + c_k, Δρ constant.
  double dxi[Nxi];
  _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) dxi[i] = dxi0(i);
  for (int k = 0; k < horizon; ++k) {
    double* out = step->dxi[k].data();
    _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) out[i] = dxi[i];
    const double* gain = gains_.data() + k * kStageGain;
    double du[Nu];
    _Pragma("GCC unroll 16") for (int l = 0; l < Nu; ++l) {
      double value = gain[Nu * Nxi + l];
      _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) value += gain[i * Nu + l] * dxi[i];
      du[l] = value;
      step->du[k](l) = value;
    }
    const double* A = qp.A[k].data();
    const double* B = qp.B[k].data();
    const double* c = qp.c[k].data();
    double next[Nx];
    _Pragma("GCC unroll 16") for (int m = 0; m < Nx; ++m) {
      double value = c[m];
      _Pragma("GCC unroll 16") for (int j = 0; j < Nxi; ++j) value += A[j * Nxi + m] * dxi[j];
      _Pragma("GCC unroll 16") for (int l = 0; l < Nu; ++l) value += B[l * Nxi + m] * du[l];
      next[m] = value;
    }
    _Pragma("GCC unroll 16") for (int m = 0; m < Nx; ++m) dxi[m] = next[m];
  }
  double* last = step->dxi[horizon].data();
  _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) last[i] = dxi[i];
  _Pragma("GCC unroll 16") for (int i = 0; i < Nx; ++i) {
    if (!std::isfinite(dxi[i])) return KktStatus::kNonFinite;
  }
  return KktStatus::kOk;
}

KktStatus DriverRiccatiSolver::Solve(const StageQp& qp, StageStep* step) {
  ResizeStepFor(qp, step);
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
