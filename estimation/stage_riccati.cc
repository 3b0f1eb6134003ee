#include "estimation/stage_riccati.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cstddef>

namespace longhaul {

KktStatus StageRiccatiSolver::Backward(const StageQp& qp) {
  const int nx = qp.state_size;
  const int nu = qp.input_size;
  if (static_cast<int>(feedback_.size()) != qp.horizon) {
    feedback_.assign(qp.horizon, StageMatrix::Zero(nu, nx));
    feedforward_.assign(qp.horizon, StageInputVector::Zero(nu));
  }
  StageStateMatrix P = qp.terminal_hessian;
  StageStateVector p = qp.terminal_gradient;
  for (int k = qp.horizon - 1; k >= 0; --k) {
    const StageMatrix& H = qp.hessian[k];
    const StageVector& g = qp.gradient[k];
    const StageStateMatrix& A = qp.A[k];
    const StageInputMatrix& B = qp.B[k];
    StageStateVector r = p;
    r.noalias() += P * qp.c[k];
    const StageStateMatrix PA = P * A;
    const StageInputMatrix PB = P * B;
    StageStateMatrix Qxx = H.topLeftCorner(nx, nx);
    Qxx.noalias() += A.transpose() * PA;
    StageStateVector qx = g.head(nx);
    qx.noalias() += A.transpose() * r;
    if (nu > 0) {
      StageMatrix Quu = H.bottomRightCorner(nu, nu);
      Quu.noalias() += B.transpose() * PB;
      StageMatrix Qux = H.bottomLeftCorner(nu, nx);
      Qux.noalias() += B.transpose() * PA;
      StageInputVector qu = g.tail(nu);
      qu.noalias() += B.transpose() * r;
      const Eigen::LLT<StageMatrix> llt(Quu);
      if (llt.info() != Eigen::Success) return KktStatus::kSingular;
      feedback_[k] = -llt.solve(Qux);
      feedforward_[k] = -llt.solve(qu);
      Qxx.noalias() += Qux.transpose() * feedback_[k];
      qx.noalias() += Qux.transpose() * feedforward_[k];
    }
    P = 0.5 * (Qxx + Qxx.transpose());
    p = qx;
    if (!P.allFinite() || !p.allFinite()) return KktStatus::kNonFinite;
  }
  information_ = P;
  linear_ = p;
  return KktStatus::kOk;
}

KktStatus StageRiccatiSolver::SolveDynamic(const StageQp& qp, StageStep* step) {
  ResizeStepFor(qp, step);
  const KktStatus status = Backward(qp);
  if (status != KktStatus::kOk) return status;
  const Eigen::LLT<StageStateMatrix> llt(information_);
  if (llt.info() != Eigen::Success) return KktStatus::kSingular;
  StageStateVector dxi = -llt.solve(linear_);
  if (!dxi.allFinite()) return KktStatus::kNonFinite;
  for (int k = 0; k < qp.horizon; ++k) {
    step->dxi[k] = dxi;
    if (qp.input_size > 0) {
      step->du[k] = feedback_[k] * dxi + feedforward_[k];
      dxi = qp.A[k] * step->dxi[k] + qp.B[k] * step->du[k] + qp.c[k];
    } else {
      dxi = qp.A[k] * step->dxi[k] + qp.c[k];
    }
  }
  step->dxi[qp.horizon] = dxi;
  if (!dxi.allFinite()) return KktStatus::kNonFinite;
  return KktStatus::kOk;
}

template <int Nx>
KktStatus StageRiccatiSolver::SolveFixed(const StageQp& qp, StageStep* step) {
  constexpr int Nu = 2;
  constexpr int Nw = Nx + Nu;
  using State = Eigen::Matrix<double, Nx, 1>;
  using StateMatrix = Eigen::Matrix<double, Nx, Nx>;
  using Input = Eigen::Matrix<double, Nu, 1>;
  using InputMatrix = Eigen::Matrix<double, Nu, Nu>;
  using Gain = Eigen::Matrix<double, Nu, Nx>;
  using Hessian = Eigen::Matrix<double, Nw, Nw>;
  using Gradient = Eigen::Matrix<double, Nw, 1>;
  using InputJacobian = Eigen::Matrix<double, Nx, Nu>;
  const int horizon = qp.horizon;
  constexpr std::size_t kStageGain = Nu * Nx + Nu;
  if (gains_.size() != static_cast<std::size_t>(horizon) * kStageGain) {
    gains_.assign(static_cast<std::size_t>(horizon) * kStageGain, 0.0);
  }
  StateMatrix P = Eigen::Map<const StateMatrix>(qp.terminal_hessian.data());
  State p = Eigen::Map<const State>(qp.terminal_gradient.data());
  for (int k = horizon - 1; k >= 0; --k) {
    const Eigen::Map<const Hessian> H(qp.hessian[k].data());
    const Eigen::Map<const Gradient> g(qp.gradient[k].data());
    const Eigen::Map<const StateMatrix> A(qp.A[k].data());
    const Eigen::Map<const InputJacobian> B(qp.B[k].data());
    const Eigen::Map<const State> c(qp.c[k].data());
    State r = p;
    r.noalias() += P * c;
    StateMatrix PA;
    PA.noalias() = P * A;
    InputJacobian PB;
    PB.noalias() = P * B;
    StateMatrix Qxx = H.template topLeftCorner<Nx, Nx>();
    Qxx.noalias() += A.transpose() * PA;
    State qx = g.template head<Nx>();
    qx.noalias() += A.transpose() * r;
    InputMatrix Quu = H.template bottomRightCorner<Nu, Nu>();
    Quu.noalias() += B.transpose() * PB;
    Gain Qux = H.template bottomLeftCorner<Nu, Nx>();
    Qux.noalias() += B.transpose() * PA;
    Input qu = g.template tail<Nu>();
    qu.noalias() += B.transpose() * r;
    const Eigen::LLT<InputMatrix> llt(Quu);
    if (llt.info() != Eigen::Success) return KktStatus::kSingular;
    Eigen::Map<Gain> K(gains_.data() + k * kStageGain);
    Eigen::Map<Input> feedforward(gains_.data() + k * kStageGain + Nu * Nx);
    K = -llt.solve(Qux);
    feedforward = -llt.solve(qu);
    Qxx.noalias() += Qux.transpose() * K;
    qx.noalias() += Qux.transpose() * feedforward;
    P = 0.5 * (Qxx + Qxx.transpose());
    p = qx;
    if (!P.allFinite() || !p.allFinite()) return KktStatus::kNonFinite;
  }
  information_ = P;
  linear_ = p;
  const Eigen::LLT<StateMatrix> llt(P);
  if (llt.info() != Eigen::Success) return KktStatus::kSingular;
  State dxi = -llt.solve(p);
  if (!dxi.allFinite()) return KktStatus::kNonFinite;
  for (int k = 0; k < horizon; ++k) {
    step->dxi[k] = dxi;
    const Eigen::Map<const Gain> K(gains_.data() + k * kStageGain);
    const Eigen::Map<const Input> feedforward(gains_.data() + k * kStageGain + Nu * Nx);
    const Input du = K * dxi + feedforward;
    step->du[k] = du;
    const Eigen::Map<const StateMatrix> A(qp.A[k].data());
    const Eigen::Map<const InputJacobian> B(qp.B[k].data());
    const Eigen::Map<const State> c(qp.c[k].data());
    dxi = A * dxi + B * du + c;
  }
  step->dxi[horizon] = dxi;
  if (!dxi.allFinite()) return KktStatus::kNonFinite;
  return KktStatus::kOk;
}

KktStatus StageRiccatiSolver::Solve(const StageQp& qp, StageStep* step) {
  ResizeStepFor(qp, step);
  if (qp.input_size == 2 && qp.horizon > 0) {
    switch (qp.state_size) {
      case 4:
        return SolveFixed<4>(qp, step);
      case 5:
        return SolveFixed<5>(qp, step);
      case 6:
        return SolveFixed<6>(qp, step);
      default:
        break;
    }
  }
  return SolveDynamic(qp, step);
}

KktStatus SolveStageQpDense(const StageQp& qp, StageStep* step) {
  const int N = qp.horizon, nx = qp.state_size, nu = qp.input_size, nw = nx + nu;
  const int variables = N * nw + nx;
  const int constraints = N * nx;
  const int size = variables + constraints;
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(size, size);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(size);
  for (int k = 0; k < N; ++k) {
    K.block(k * nw, k * nw, nw, nw) = qp.hessian[k];
    rhs.segment(k * nw, nw) = -qp.gradient[k];
  }
  K.block(N * nw, N * nw, nx, nx) = qp.terminal_hessian;
  rhs.segment(N * nw, nx) = -qp.terminal_gradient;
  // Row block k: A ξ_k + B u_k − ξ_{k+1} = −c_k.
  for (int k = 0; k < N; ++k) {
    const int row = variables + k * nx;
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(nx, variables);
    G.block(0, k * nw, nx, nx) = qp.A[k];
    if (nu > 0) G.block(0, k * nw + nx, nx, nu) = qp.B[k];
    G.block(0, (k + 1) * nw, nx, nx) = -Eigen::MatrixXd::Identity(nx, nx);
    K.block(row, 0, nx, variables) = G;
    K.block(0, row, variables, nx) = G.transpose();
    rhs.segment(row, nx) = -qp.c[k];
  }
  step->Resize(qp);
  if (!K.allFinite() || !rhs.allFinite()) return KktStatus::kNonFinite;
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(K);
  const Eigen::VectorXd solution = lu.solve(rhs);
  if (!solution.allFinite()) return KktStatus::kNonFinite;
  // A singular matrix shows as a solution that does not solve the system.
  if ((K * solution - rhs).norm() > 1e-8 * (rhs.norm() + K.norm() * solution.norm())) {
    return KktStatus::kSingular;
  }
  for (int k = 0; k < N; ++k) {
    step->dxi[k] = solution.segment(k * nw, nx);
    if (nu > 0) step->du[k] = solution.segment(k * nw + nx, nu);
  }
  step->dxi[N] = solution.segment(N * nw, nx);
  return solution.allFinite() ? KktStatus::kOk : KktStatus::kNonFinite;
}

}  // namespace longhaul
