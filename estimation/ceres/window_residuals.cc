// Every Ceres autodiff instantiation of the back end is in this file (one translation unit, so
// the heavy templates are compiled once).
#include "estimation/ceres/window_residuals.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>

#include <Eigen/Cholesky>
#include <cmath>

namespace longhaul::internal {
namespace {

// Derivatives per pass of the single-shooting trajectory's dynamic autodiff. Each pass simulates
// the whole window; 12 makes a pass cost about as much as the bookkeeping around it.
constexpr int kTrajectoryStride = 12;

// (x_k − x^m_k) or (u_k − u^m_k), whitened.
struct MeasurementFunctor {
  const ResidualContext* context;
  int k;
  bool input;

  template <typename T>
  bool operator()(const T* y, T* residual) const {
    const MheWindow& window = *context->window;
    const Eigen::Vector2d measured = input ? window.measured_input(k) : window.measured_state(k);
    const Eigen::Vector2d root =
        (input ? window.input_weight() : window.state_weight()).cwiseSqrt();
    for (int i = 0; i < 2; ++i) residual[i] = T(root(i)) * (y[i] - T(measured(i)));
    return true;
  }
};

// R (ξ_0 − ξ̄), ξ_0 = (s_0, v_0, ρ).
template <int kParameters>
struct ArrivalFunctor {
  const ResidualContext* context;

  template <typename T>
  bool operator()(const T* x0, const T* rho, T* residual) const {
    const AugmentedVector& mean = context->window->arrival().mean;
    T deviation[2 + kParameters];
    for (int a = 0; a < 2 + kParameters; ++a) {
      deviation[a] = (a < 2 ? x0[a] : rho[a - 2]) - T(mean(a));
    }
    for (int r = 0; r < 2 + kParameters; ++r) {
      residual[r] = T(0.0);
      for (int a = 0; a < 2 + kParameters; ++a) {
        residual[r] += T(context->arrival_root(r, a)) * deviation[a];
      }
    }
    return true;
  }
};

// diag(1/σ_w) (x_{k+1} − F_k(x_k, u_k, ρ)).
struct DefectFunctor {
  const ResidualContext* context;
  int k;

  template <typename T>
  bool operator()(const T* x, const T* u, const T* rho, const T* next, T* residual) const {
    const models::TruckState<T> predicted =
        context->window->StageTransition<T>(k, models::TruckState<T>(x[0], x[1]), u[0], u[1], rho);
    for (int i = 0; i < 2; ++i) {
      residual[i] = T(context->defect_weight(i)) * (next[i] - predicted(i));
    }
    return true;
  }
};

// Single shooting: blocks x_0, ρ, u_0..u_{N−1}; r_k = Q_x^{1/2}(x_k − x^m_k), k = 0..N.
struct TrajectoryFunctor {
  const ResidualContext* context;
  int horizon;

  template <typename T>
  bool operator()(T const* const* blocks, T* residual) const {
    const MheWindow& window = *context->window;
    const Eigen::Vector2d root = window.state_weight().cwiseSqrt();
    const T* rho = blocks[1];
    models::TruckState<T> x(blocks[0][0], blocks[0][1]);
    for (int k = 0;; ++k) {
      const Eigen::Vector2d& measured = window.measured_state(k);
      for (int i = 0; i < 2; ++i) residual[2 * k + i] = T(root(i)) * (x(i) - T(measured(i)));
      if (k == horizon) break;
      const T* u = blocks[2 + k];
      x = window.StageTransition<T>(k, x, u[0], u[1], rho);
    }
    return true;
  }
};

template <int kParameters>
std::unique_ptr<ceres::CostFunction> Arrival(const ResidualContext* context) {
  return std::make_unique<
      ceres::AutoDiffCostFunction<ArrivalFunctor<kParameters>, 2 + kParameters, 2, kParameters>>(
      new ArrivalFunctor<kParameters>{context});
}

template <int kParameters>
std::unique_ptr<ceres::CostFunction> Defect(const ResidualContext* context, int k) {
  return std::make_unique<ceres::AutoDiffCostFunction<DefectFunctor, 2, 2, 2, kParameters, 2>>(
      new DefectFunctor{context, k});
}

}  // namespace

bool ArrivalSquareRoot(const AugmentedMatrix& information, AugmentedMatrix* root) {
  const int n = static_cast<int>(information.rows());
  if (!information.allFinite() || (information - information.transpose()).cwiseAbs().maxCoeff() >
                                      1e-12 * information.cwiseAbs().maxCoeff()) {
    return false;
  }
  const Eigen::LDLT<AugmentedMatrix> ldlt(information);
  if (ldlt.info() != Eigen::Success) return false;
  const double largest = ldlt.vectorD().cwiseAbs().maxCoeff();
  AugmentedMatrix upper = ldlt.matrixU();  // Lᵀ
  for (int i = 0; i < n; ++i) {
    const double pivot = ldlt.vectorD()(i);
    if (pivot < -1e-12 * largest) return false;
    upper.row(i) *= std::sqrt(std::max(pivot, 0.0));
  }
  // Π = Pᵀ L D Lᵀ P = (D^{1/2} Lᵀ P)ᵀ (D^{1/2} Lᵀ P). P is formed as a matrix: Eigen's product of
  // a matrix with Transpositions on the right applies them in the order of P's inverse.
  const AugmentedMatrix permutation = ldlt.transpositionsP() * AugmentedMatrix::Identity(n, n);
  *root = upper * permutation;
  return true;
}

std::unique_ptr<ceres::CostFunction> MakeStateResidual(const ResidualContext* context, int k) {
  return std::make_unique<ceres::AutoDiffCostFunction<MeasurementFunctor, 2, 2>>(
      new MeasurementFunctor{context, k, false});
}

std::unique_ptr<ceres::CostFunction> MakeInputResidual(const ResidualContext* context, int k) {
  return std::make_unique<ceres::AutoDiffCostFunction<MeasurementFunctor, 2, 2>>(
      new MeasurementFunctor{context, k, true});
}

std::unique_ptr<ceres::CostFunction> MakeArrivalResidual(const ResidualContext* context,
                                                         int num_parameters) {
  switch (num_parameters) {
    case 1:
      return Arrival<1>(context);
    case 2:
      return Arrival<2>(context);
    case 3:
      return Arrival<3>(context);
    default:
      break;
  }
  return Arrival<4>(context);
}

std::unique_ptr<ceres::CostFunction> MakeDefectResidual(const ResidualContext* context, int k,
                                                        int num_parameters) {
  switch (num_parameters) {
    case 1:
      return Defect<1>(context, k);
    case 2:
      return Defect<2>(context, k);
    case 3:
      return Defect<3>(context, k);
    default:
      break;
  }
  return Defect<4>(context, k);
}

std::unique_ptr<ceres::CostFunction> MakeTrajectoryResidual(const ResidualContext* context,
                                                            int horizon, int num_parameters) {
  auto cost =
      std::make_unique<ceres::DynamicAutoDiffCostFunction<TrajectoryFunctor, kTrajectoryStride>>(
          new TrajectoryFunctor{context, horizon});
  cost->AddParameterBlock(2);
  cost->AddParameterBlock(num_parameters);
  for (int k = 0; k < horizon; ++k) cost->AddParameterBlock(2);
  cost->SetNumResiduals(2 * (horizon + 1));
  return cost;
}

void SimulateStates(const MheWindow& window, const Eigen::Vector2d& x0,
                    const std::vector<Eigen::Vector2d>& inputs, const ParameterVector& rho,
                    std::vector<Eigen::Vector2d>* states) {
  states->resize(inputs.size() + 1);
  (*states)[0] = x0;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    (*states)[k + 1] = window.StageTransition<double>(static_cast<int>(k), (*states)[k],
                                                      inputs[k](0), inputs[k](1), rho.data());
  }
}

}  // namespace longhaul::internal
