#include "estimation/arrival.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "estimation/marginalize.h"
#include "formats/errors.h"

namespace longhaul {
namespace {

constexpr int kMaxStage = kMaxAugmented + 2;  // w = (ξ_0, u_0)
using StageVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStage, 1>;
using StageMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStage, kMaxStage>;
using MapMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxAugmented, kMaxStage>;

}  // namespace

const char* ArrivalModeName(ArrivalMode mode) {
  return mode == ArrivalMode::kFixed ? "fixed" : "updated";
}

ArrivalMode ParseArrivalMode(const std::string& name) {
  if (name == "fixed") return ArrivalMode::kFixed;
  if (name == "updated") return ArrivalMode::kUpdated;
  throw OptionError("--arrival: unknown mode '" + name + "' (allowed: fixed, updated)");
}

ArrivalCost ParameterMarginal(const ArrivalCost& arrival, const ParameterVector& parameters) {
  const int np = static_cast<int>(parameters.size());
  ArrivalCost marginal;
  marginal.mean = AugmentedVector::Zero(2 + np);
  marginal.mean.tail(np) = parameters;
  marginal.information = AugmentedMatrix::Zero(2 + np, 2 + np);
  marginal.information.bottomRightCorner(np, np) =
      TrailingParameterInformation<2, ParameterMatrix>(arrival.information);
  return marginal;
}

bool UpdatedArrival(const MheWindow& window, const MheVariables& z, ArrivalCost* next) {
  const int np = window.num_parameters();
  const int nx = 2 + np;
  const int nw = nx + 2;
  // Stage 0 linearized at the solution: M = [Â B̂], F(w̄).
  using Jet = ceres::Jet<double, kMaxStage>;
  Jet rho[kMaxEstimated];
  for (int j = 0; j < np; ++j) rho[j] = Jet(z.rho(j), 2 + j);
  const models::TruckState<Jet> x0(Jet(z.x[0](0), 0), Jet(z.x[0](1), 1));
  const models::TruckState<Jet> x1 =
      window.StageTransition<Jet>(0, x0, Jet(z.u[0](0), nx), Jet(z.u[0](1), nx + 1), rho);
  MapMatrix M = MapMatrix::Zero(nx, nw);
  AugmentedVector f_bar(nx);
  for (int i = 0; i < 2; ++i) {
    for (int c = 0; c < nw; ++c) M(i, c) = x1(i).v(c);
    f_bar(i) = x1(i).a;
  }
  for (int j = 0; j < np; ++j) {
    M(2 + j, 2 + j) = 1.0;
    f_bar(2 + j) = z.rho(j);
  }
  StageVector w_bar(nw);
  w_bar << z.x[0], z.rho, z.u[0];

  // C(w) = wᵀHw − 2hᵀw + const.
  const ArrivalCost& arrival = window.arrival();
  StageMatrix H = StageMatrix::Zero(nw, nw);
  StageVector h = StageVector::Zero(nw);
  H.topLeftCorner(nx, nx) = arrival.information;
  h.head(nx) = arrival.information * arrival.mean;
  const Eigen::Vector2d qx = window.state_weight();
  const Eigen::Vector2d qu = window.input_weight();
  for (int i = 0; i < 2; ++i) {
    H(i, i) += qx(i);
    h(i) += qx(i) * window.measured_state(0)(i);
    H(nx + i, nx + i) += qu(i);
    h(nx + i) += qu(i) * window.measured_input(0)(i);
  }
  return MarginalizeStageZero(H, h, M, f_bar, w_bar, AugmentedVector::Zero(nx).eval(),
                              &next->information, &next->mean);
}

void AddParameterRandomWalk(const ParameterVector& variance, ArrivalCost* arrival) {
  const int np = static_cast<int>(variance.size());
  const int nx = static_cast<int>(arrival->information.rows());
  int walking[kMaxEstimated];
  int m = 0;
  for (int j = 0; j < np; ++j) {
    if (variance(j) > 0.0) walking[m++] = nx - np + j;
  }
  if (m == 0) return;
  const AugmentedMatrix& pi = arrival->information;
  // Π G and S = Q⁻¹ + Gᵀ Π G.
  MapMatrix pi_g = MapMatrix::Zero(nx, m);
  ParameterMatrix s = ParameterMatrix::Zero(m, m);
  for (int c = 0; c < m; ++c) {
    pi_g.col(c) = pi.col(walking[c]);
    for (int r = 0; r < m; ++r) s(r, c) = pi(walking[r], walking[c]);
    s(c, c) += 1.0 / variance(walking[c] - (nx - np));
  }
  const Eigen::LDLT<ParameterMatrix> s_factor(s);
  AugmentedMatrix updated = pi - pi_g * s_factor.solve(pi_g.transpose());
  arrival->information = 0.5 * (updated + updated.transpose());
}

}  // namespace longhaul
