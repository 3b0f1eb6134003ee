#include "estimation/driver_riccati.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstddef>
#include <cstring>

// Every function with vectors in its signature is inlined into the passes below: no call passes
// a vector, so the ABI difference that -Wpsabi warns of (vectors in ymm or in memory) never arises
// (GCC warns at the end of the file, so the pragma holds for the whole file).
#pragma GCC diagnostic ignored "-Wpsabi"

namespace longhaul {
namespace {

// Four doubles (a ymm register in the x86-64-v3 version, two xmm registers in the baseline's):
// GCC's and clang's vector extension, so that one source serves both versions.
typedef double V4 __attribute__((vector_size(32)));
typedef long long V4i __attribute__((vector_size(32)));

constexpr int Vectors(int rows) { return (rows + 3) / 4; }

// Column `j` (`Rows` entries) of a column-major array of `Rows` × `Cols` into Vectors(Rows)
// vectors (the first `Count` of them), the lanes past Rows zero. A whole vector is loaded where it
// stays inside the array (it then reaches into the next column, whose lanes are masked), the rest
// entry by entry: no read outside the Rows × Cols entries.
template <int Rows, int Cols, int Count = Vectors(Rows)>
[[gnu::always_inline]] inline void LoadColumn(const double* data, int j, V4* out) {
  for (int h = 0; h < Count; ++h) {
    const int first = j * Rows + 4 * h;
    if (first + 4 <= Rows * Cols) {
      V4 v;
      std::memcpy(&v, data + first, sizeof v);
      V4i mask;
      _Pragma("GCC unroll 4") for (int lane = 0; lane < 4; ++lane) {
        mask[lane] = 4 * h + lane < Rows ? -1 : 0;
      }
      out[h] = (V4)((V4i)v & mask);
    } else {
      V4 v = {0.0, 0.0, 0.0, 0.0};
      _Pragma("GCC unroll 4") for (int lane = 0; lane < 4; ++lane) {
        if (4 * h + lane < Rows) v[lane] = data[first + lane];
      }
      out[h] = v;
    }
  }
}

[[gnu::always_inline]] inline V4 Broadcast(double value) { return V4{value, value, value, value}; }

// *entry in every lane, by a broadcast load (vbroadcastsd m64: a load, no shuffle; for the AVX2
// version only): GCC otherwise takes the entry from a vector it has loaded from the same place,
// by a shuffle (vpermpd), and shuffles are what this recursion has too many of on Zen 3.
[[gnu::always_inline]] inline V4 BroadcastLoad(const double* entry) {
#if defined(__clang__)  // (the fuzz build's; clang checks the asm before the target is known)
  return Broadcast(*entry);
#else
  V4 value;
  asm("vbroadcastsd %1, %0" : "=x"(value) : "m"(*entry));
  return value;
#endif
}

// The backward pass of the AVX2 version by blocks (see the header) on vectors of four doubles:
// the columns of P (n_ξ rows), W = [A B]ᵀP and Q (n_w rows), padded to whole vectors. With
// G = [A_x E B_x] (the 3 x rows of [A B]) and the ρ rows of [A B] the identity's,
//   W_i = Σ_{m<3} (row m of G) P_mi + (P_i on the ρ rows),   i = 0..n_ξ−1,
//   Q_j = H_j + Σ_{n<3} W_n G_nj + (W_j if j is a ρ column),  j = 0..n_w−1,
//   q = g + Σ_{n<3} W_n c_n + [A B]ᵀp,
// every column a few multiply-adds of a row of G (its three rows by a 4 × 4 transpose of the
// columns of A and B) or a column of W by an entry broadcast from memory; then, with
// a = q11 Q_ξu0 − q10 Q_ξu1 and b = q00 Q_ξu1 − q10 Q_ξu0 (adj(Q_uu) Q_uξ, before the one
// division by det Q_uu),
//   K = −[a; b]/det,  k = −(a_q, b_q)/det,  P_j ← Q_j − (Q_ξu0 a_j + Q_ξu1 b_j)/det,
// which is P = Q_ξξ + Q_ξuK with the division last on the path from P_{k+1} to P_k. Q = H + W[A B]
// = H + [A B]ᵀP[A B] assumes no symmetry of P; every column is formed whole, so P is symmetric to
// rounding; P_0 leaves by its upper triangle (symmetric exactly) in P_out (column-major) and p_0
// in p_out. Gains: stage by stage, K's two rows then k, each padded to whole vectors
// (kStageGain).
template <int Np>
struct Sizes {
  static constexpr int kNx = DriverRiccatiSolver::kDynamicStates;
  static constexpr int kNxi = kNx + Np;
  static constexpr int kNu = DriverRiccatiSolver::kInputs;
  static constexpr int kNw = kNxi + kNu;
  static constexpr int kVxi = Vectors(kNxi);
  static constexpr int kVw = Vectors(kNw);
  static constexpr std::size_t kStageGain = 4 * (2 * kVxi + 1);
};

template <int Np>
[[gnu::always_inline]] inline KktStatus BackwardPass(const StageQp& qp, double* gains,
                                                     double* P_out, double* p_out) {
  using S = Sizes<Np>;
  constexpr int Nx = S::kNx, Nxi = S::kNxi, Nw = S::kNw, Vxi = S::kVxi, Vw = S::kVw;
  const int horizon = qp.horizon;
  // The ρ rows (Nx..Nxi−1) of each vector of a column.
  V4i rho_mask[Vxi];
  _Pragma("GCC unroll 4") for (int h = 0; h < Vxi; ++h) {
    _Pragma("GCC unroll 4") for (int lane = 0; lane < 4; ++lane) {
      const int i = 4 * h + lane;
      rho_mask[h][lane] = i >= Nx && i < Nxi ? -1 : 0;
    }
  }
  // P_{k+1} and p_{k+1} by columns padded to whole vectors, in memory: their entries are
  // broadcast from here.
  alignas(32) double P[Nxi][4 * Vxi];
  alignas(32) double p[4 * Vxi];
  _Pragma("GCC unroll 8") for (int j = 0; j < Nxi; ++j) {
    V4 column[Vxi];
    LoadColumn<Nxi, Nxi>(qp.terminal_hessian.data(), j, column);
    std::memcpy(P[j], column, sizeof column);
  }
  {
    V4 column[Vxi];
    LoadColumn<Nxi, 1>(qp.terminal_gradient.data(), 0, column);
    std::memcpy(p, column, sizeof column);
  }
  for (int k = horizon - 1; k >= 0; --k) {
    const double* H = qp.hessian[k].data();  // column-major, leading dimension Nw
    const double* A = qp.A[k].data();        // column-major, leading dimension Nxi
    const double* B = qp.B[k].data();
    const double* c = qp.c[k].data();
    // The rows of G: the columns of A and B (rows 0..3: Nxi ≥ 4) transposed by blocks of 4.
    V4 G[4 * Vw];
    _Pragma("GCC unroll 8") for (int j = 0; j < 4 * Vw; ++j) {
      if (j < Nw) {
        std::memcpy(&G[j], j < Nxi ? A + j * Nxi : B + (j - Nxi) * Nxi, sizeof(V4));
      } else {
        G[j] = V4{};
      }
    }
    V4 G_row[Nx][Vw];
    _Pragma("GCC unroll 4") for (int h = 0; h < Vw; ++h) {
      const V4 t0 = __builtin_shufflevector(G[4 * h], G[4 * h + 1], 0, 4, 2, 6);
      const V4 t1 = __builtin_shufflevector(G[4 * h], G[4 * h + 1], 1, 5, 3, 7);
      const V4 t2 = __builtin_shufflevector(G[4 * h + 2], G[4 * h + 3], 0, 4, 2, 6);
      const V4 t3 = __builtin_shufflevector(G[4 * h + 2], G[4 * h + 3], 1, 5, 3, 7);
      G_row[0][h] = __builtin_shufflevector(t0, t2, 0, 1, 4, 5);
      G_row[1][h] = __builtin_shufflevector(t1, t3, 0, 1, 4, 5);
      G_row[2][h] = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
    }
    // W_i = [A B]ᵀP_i (the columns of [A B]ᵀP) = Σ_{m<3} (row m of G) P_mi + (P_i on the ρ rows),
    // and [A B]ᵀp the same way.
    auto transposed_product = [&](const double* column, V4* out) __attribute__((always_inline)) {
      const V4 c0 = BroadcastLoad(column), c1 = BroadcastLoad(column + 1),
               c2 = BroadcastLoad(column + 2);
      _Pragma("GCC unroll 4") for (int h = 0; h < Vw; ++h) {
        V4 value = G_row[0][h] * c0;
        if (h < Vxi) {
          V4 entries;
          std::memcpy(&entries, column + 4 * h, sizeof entries);
          value += (V4)((V4i)entries & rho_mask[h]);
        }
        value += G_row[1][h] * c1;
        value += G_row[2][h] * c2;
        out[h] = value;
      }
    };
    V4 W[Nxi][Vw];
    _Pragma("GCC unroll 8") for (int i = 0; i < Nxi; ++i) transposed_product(P[i], W[i]);
    // Column j of Q = H + W[A B] (j = Nw: q = g + W c + [A B]ᵀp) into `out`:
    //   Q_j = H_j + Σ_{n<3} W_n G_nj + (W_j if j is a ρ column);
    // of Q_ξξ's columns the ξ rows only (Vxi vectors, P_k's rows), of Q_uξ's, Q_uu's and q all.
    auto form_column = [&](int j, V4* out) __attribute__((always_inline)) {
      const double* column = j < Nxi ? A + j * Nxi : j < Nw ? B + (j - Nxi) * Nxi : c;
      if (j < Nxi) {
        LoadColumn<Nw, Nw, Vxi>(H, j, out);
      } else if (j < Nw) {
        LoadColumn<Nw, Nw, Vw>(H, j, out);
      } else {
        LoadColumn<Nw, 1, Vw>(qp.gradient[k].data(), 0, out);
      }
      V4 Mp[Vw];
      if (j == Nw) transposed_product(p, Mp);
      const V4 g0 = BroadcastLoad(column), g1 = BroadcastLoad(column + 1),
               g2 = BroadcastLoad(column + 2);
      _Pragma("GCC unroll 4") for (int h = 0; h < Vw; ++h) {
        if (j < Nxi && h >= Vxi) continue;
        V4 value = out[h];
        if (j >= Nx && j < Nxi) value += W[j][h];
        if (j == Nw) value += Mp[h];
        value += W[0][h] * g0;
        value += W[1][h] * g1;
        value += W[2][h] * g2;
        out[h] = value;
      }
    };
    // The inputs' columns and q first: Q_uu, its adjugate and the one division; then each column
    // of Q_ξξ, formed and turned into P_k's at once.
    constexpr int u0 = Nxi, u1 = Nxi + 1;
    V4 s0[Vw], s1[Vw], q[Vw];  // Q_·u0, Q_·u1, q
    form_column(u0, s0);
    form_column(u1, s1);
    form_column(Nw, q);
    // Q_uu and its adjugate; positive definite iff q00 > 0 and det > 0.
    const double q00 = s0[u0 / 4][u0 % 4];
    const double q10 = s1[u0 / 4][u0 % 4];
    const double q11 = s1[u1 / 4][u1 % 4];
    const double det = q00 * q11 - q10 * q10;
    if (!(q00 > 0.0)) return q00 == q00 ? KktStatus::kSingular : KktStatus::kNonFinite;
    if (!(det > 0.0)) return det == det ? KktStatus::kSingular : KktStatus::kNonFinite;
    const V4 v00 = Broadcast(q00), v10 = Broadcast(q10), v11 = Broadcast(q11);
    V4 a[Vxi], b[Vxi];
    _Pragma("GCC unroll 4") for (int h = 0; h < Vxi; ++h) {
      a[h] = v11 * s0[h] - v10 * s1[h];
      b[h] = v00 * s1[h] - v10 * s0[h];
    }
    const double qu0 = q[u0 / 4][u0 % 4], qu1 = q[u1 / 4][u1 % 4];
    const double a_q = q11 * qu0 - q10 * qu1, b_q = q00 * qu1 - q10 * qu0;
    const double inverse_det = 1.0 / det;
    const V4 minus_inverse = Broadcast(-inverse_det);
    double* gain = gains + k * S::kStageGain;
    _Pragma("GCC unroll 4") for (int h = 0; h < Vxi; ++h) {
      const V4 k0 = minus_inverse * a[h], k1 = minus_inverse * b[h];
      std::memcpy(gain + 4 * h, &k0, sizeof k0);
      std::memcpy(gain + 4 * (Vxi + h), &k1, sizeof k1);
    }
    gain[8 * Vxi] = -inverse_det * a_q;
    gain[8 * Vxi + 1] = -inverse_det * b_q;
    // P_j ← Q_j − (Q_ξu0 a_j + Q_ξu1 b_j)/det, p ← q_ξ − (Q_ξu0 a_q + Q_ξu1 b_q)/det.
    alignas(32) double a_entries[4 * Vxi], b_entries[4 * Vxi];  // broadcast from memory
    std::memcpy(a_entries, a, sizeof a_entries);
    std::memcpy(b_entries, b, sizeof b_entries);
    // W holds all that the columns need of P_{k+1}: P_k overwrites it.
    _Pragma("GCC unroll 8") for (int j = 0; j < Nxi; ++j) {
      V4 column[Vw];
      form_column(j, column);
      const V4 aj = BroadcastLoad(a_entries + j), bj = BroadcastLoad(b_entries + j);
      _Pragma("GCC unroll 4") for (int h = 0; h < Vxi; ++h) {
        const V4 value = column[h] + minus_inverse * (s0[h] * aj + s1[h] * bj);
        std::memcpy(P[j] + 4 * h, &value, sizeof value);
      }
    }
    const V4 aq = Broadcast(a_q), bq = Broadcast(b_q);
    _Pragma("GCC unroll 4") for (int h = 0; h < Vxi; ++h) {
      const V4 value = q[h] + minus_inverse * (s0[h] * aq + s1[h] * bq);
      std::memcpy(p + 4 * h, &value, sizeof value);
    }
  }
  for (int j = 0; j < Nxi; ++j) {
    p_out[j] = p[j];
    for (int i = 0; i < Nxi; ++i) P_out[j * Nxi + i] = i <= j ? P[j][i] : P[i][j];
  }
  return KktStatus::kOk;
}

// The baseline version's backward pass (the scalar one of before the vectors, issue 14: on SSE2
// the vectors' shuffles cost more than they save: 8.2 against 4.6 µs a solve at N = 50), by blocks
// on plain arrays of compile-time size so that every loop unrolls: with Y = P_{·x}G (the x columns
// of P times G: P_xxG on the x rows, P_ρxG on the ρ rows), Q = H + GᵀY_x + (Y_ρ on the ρ rows and
// its transpose on the ρ columns) + P_ρρ, of which only the upper triangle is formed; then the
// Schur complement on the inputs by the 2 × 2 inverse. The upper triangle of P_k is formed and
// mirrored, so P_k is symmetric exactly. Leaves P_0 in P (column-major) and p_0 in p; the gains as
// BackwardPass's.
template <int Np>
[[gnu::always_inline]] inline KktStatus ScalarBackwardPass(const StageQp& qp, double* gains,
                                                           double* P_out, double* p_out) {
  constexpr int Nx = DriverRiccatiSolver::kDynamicStates;
  constexpr int Nxi = Nx + Np;
  constexpr int Nu = DriverRiccatiSolver::kInputs;
  constexpr int Nw = Nxi + Nu;
  constexpr int Vxi = Sizes<Np>::kVxi;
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
    double* gain = gains + k * Sizes<Np>::kStageGain;
    _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) {
      Z0[i] = i00 * Q[i][Nxi] + i10 * Q[i][Nxi + 1];
      Z1[i] = i10 * Q[i][Nxi] + i11 * Q[i][Nxi + 1];
      gain[i] = -Z0[i];
      gain[4 * Vxi + i] = -Z1[i];
    }
    const double z0 = i00 * q[Nxi] + i10 * q[Nxi + 1];
    const double z1 = i10 * q[Nxi] + i11 * q[Nxi + 1];
    gain[8 * Vxi] = -z0;
    gain[8 * Vxi + 1] = -z1;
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

// Forward: Δu_k = K_kΔξ_k + k_k, Δx_{k+1} = A_xΔx_k + EΔρ + B_xΔu_k + c_k, Δρ constant.
// kNonFinite if the last Δx is not finite.
template <int Np>
[[gnu::always_inline]] inline KktStatus ForwardPass(const StageQp& qp, const double* gains,
                                                    const double* dxi0, StageStep* step) {
  using S = Sizes<Np>;
  constexpr int Nx = S::kNx, Nxi = S::kNxi, Nu = S::kNu, Vxi = S::kVxi;
  const int horizon = qp.horizon;
  double dxi[Nxi];
  _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) dxi[i] = dxi0[i];
  for (int k = 0; k < horizon; ++k) {
    double* out = step->dxi[k].data();
    _Pragma("GCC unroll 16") for (int i = 0; i < Nxi; ++i) out[i] = dxi[i];
    const double* gain = gains + k * S::kStageGain;
    const double* A = qp.A[k].data();
    const double* B = qp.B[k].data();
    const double* c = qp.c[k].data();
    // The terms in Δρ (the same Δρ at every stage) first and the three in Δx by pairs, so that
    // the path from Δx_k to Δx_{k+1} is two multiply-adds and an add to Δu, two more to Δx.
    double du[Nu];
    _Pragma("GCC unroll 16") for (int l = 0; l < Nu; ++l) {
      const double* K = gain + 4 * Vxi * l;
      double base = gain[8 * Vxi + l];
      _Pragma("GCC unroll 16") for (int i = Nx; i < Nxi; ++i) base += K[i] * dxi[i];
      const double value = (base + K[2] * dxi[2]) + (K[0] * dxi[0] + K[1] * dxi[1]);
      du[l] = value;
      step->du[k](l) = value;
    }
    double next[Nx];
    _Pragma("GCC unroll 16") for (int m = 0; m < Nx; ++m) {
      double base = c[m];
      _Pragma("GCC unroll 16") for (int j = Nx; j < Nxi; ++j) base += A[j * Nxi + m] * dxi[j];
      double value = (base + A[2 * Nxi + m] * dxi[2]) + (A[m] * dxi[0] + A[Nxi + m] * dxi[1]);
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

// Each pass compiled twice: for x86-64-v3's AVX2 and FMA (a·b + c fused; the vector backward
// pass) and for the baseline (the scalar backward pass), chosen at run time as the Monte Carlo's
// batches are (DriverRiccatiSolver(true): the baseline).
#define LONGHAUL_DRIVER_PASSES(NP)                                                              \
  __attribute__((target("avx2,fma")))                                                           \
  KktStatus BackwardPassAvx2Fma##NP(const StageQp& qp, double* gains, double* P, double* p) {   \
    return BackwardPass<NP>(qp, gains, P, p);                                                   \
  }                                                                                             \
  KktStatus BackwardPassBaseline##NP(const StageQp& qp, double* gains, double* P, double* p) {  \
    return ScalarBackwardPass<NP>(qp, gains, P, p);                                             \
  }                                                                                             \
  __attribute__((target("avx2,fma"))) KktStatus ForwardPassAvx2Fma##NP(                         \
      const StageQp& qp, const double* gains, const double* dxi0, StageStep* step) {            \
    return ForwardPass<NP>(qp, gains, dxi0, step);                                              \
  }                                                                                             \
  KktStatus ForwardPassBaseline##NP(const StageQp& qp, const double* gains, const double* dxi0, \
                                    StageStep* step) {                                          \
    return ForwardPass<NP>(qp, gains, dxi0, step);                                              \
  }
LONGHAUL_DRIVER_PASSES(1)
LONGHAUL_DRIVER_PASSES(2)
LONGHAUL_DRIVER_PASSES(3)
#undef LONGHAUL_DRIVER_PASSES

bool MachineHasAvx2Fma() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return has;
}

}  // namespace

DriverRiccatiSolver::DriverRiccatiSolver(bool baseline_version)
    : avx2_fma_(!baseline_version && MachineHasAvx2Fma()) {}

template <int Np>
KktStatus DriverRiccatiSolver::SolveFixed(const StageQp& qp, StageStep* step) {
  using S = Sizes<Np>;
  constexpr int Nxi = S::kNxi;
  using Xi = Eigen::Matrix<double, Nxi, 1>;
  using XiMatrix = Eigen::Matrix<double, Nxi, Nxi>;
  const int horizon = qp.horizon;
  if (gains_.size() != static_cast<std::size_t>(horizon) * S::kStageGain) {
    gains_.assign(static_cast<std::size_t>(horizon) * S::kStageGain, 0.0);
  }
  XiMatrix information;
  Xi linear;
  constexpr auto kBackward = Np == 1   ? BackwardPassAvx2Fma1
                             : Np == 2 ? BackwardPassAvx2Fma2
                                       : BackwardPassAvx2Fma3;
  constexpr auto kBackwardBaseline = Np == 1   ? BackwardPassBaseline1
                                     : Np == 2 ? BackwardPassBaseline2
                                               : BackwardPassBaseline3;
  const KktStatus backward = (avx2_fma_ ? kBackward : kBackwardBaseline)(
      qp, gains_.data(), information.data(), linear.data());
  if (backward != KktStatus::kOk) return backward;
  information_ = information;
  if (!information.allFinite() || !linear.allFinite()) return KktStatus::kNonFinite;
  const Eigen::LLT<XiMatrix> llt(information);
  if (llt.info() != Eigen::Success) return KktStatus::kSingular;
  const Xi dxi0 = -llt.solve(linear);
  if (!dxi0.allFinite()) return KktStatus::kNonFinite;
  constexpr auto kForward = Np == 1   ? ForwardPassAvx2Fma1
                            : Np == 2 ? ForwardPassAvx2Fma2
                                      : ForwardPassAvx2Fma3;
  constexpr auto kForwardBaseline = Np == 1   ? ForwardPassBaseline1
                                    : Np == 2 ? ForwardPassBaseline2
                                              : ForwardPassBaseline3;
  return (avx2_fma_ ? kForward : kForwardBaseline)(qp, gains_.data(), dxi0.data(), step);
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
