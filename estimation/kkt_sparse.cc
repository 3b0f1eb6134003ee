// The sparse back end: the thesis's KKT matrix (3.11) in compressed-column form, factorized by
// UMFPACK (SuiteSparse's unsymmetric multifrontal LU, which pivots and so handles the indefinite
// saddle-point matrix). The pattern depends only on the horizon and the number of parameters, so
// the compressed structure and UMFPACK's symbolic analysis are made once and reused.
#include <suitesparse/umfpack.h>

#include <algorithm>
#include <numeric>
#include <utility>
#include <vector>

#include "estimation/kkt.h"
#include "estimation/kkt_layout.h"

namespace longhaul::internal {
namespace {

using Index = SuiteSparse_long;

// See kkt_dense.cc: a solution must reproduce the right-hand side to this relative residual.
constexpr double kResidualTolerance = 1e-8;

class SparseKktSolver final : public KktSolver {
 public:
  SparseKktSolver(int horizon, int num_parameters) : layout_(horizon, num_parameters) {
    umfpack_dl_defaults(control_);
    BuildPattern(horizon, num_parameters);
  }
  ~SparseKktSolver() override {
    if (numeric_ != nullptr) umfpack_dl_free_numeric(&numeric_);
    if (symbolic_ != nullptr) umfpack_dl_free_symbolic(&symbolic_);
  }
  SparseKktSolver(const SparseKktSolver&) = delete;
  SparseKktSolver& operator=(const SparseKktSolver&) = delete;

  KktBackend backend() const override { return KktBackend::kSparse; }

  KktStatus Solve(const WindowQp& qp, WindowStep* step) override {
    const KktStatus status = Factorize(qp);
    if (status != KktStatus::kOk) return status;
    layout_.RightHandSide(qp, &rhs_);
    if (!rhs_.allFinite()) return KktStatus::kNonFinite;
    if (!SolveFactorized(rhs_, &solution_)) return KktStatus::kSingular;
    layout_.Unpack(solution_, step);
    return KktStatus::kOk;
  }

  // The top-left block of the inverse KKT matrix is 𝒩(𝒩ᵀH𝒩)⁻¹𝒩ᵀ: its ρ_0 columns are the
  // solutions for unit right-hand sides at ρ_0.
  KktStatus ParameterCovariance(const WindowQp& qp, ParameterMatrix* covariance) override {
    const KktStatus status = Factorize(qp);
    if (status != KktStatus::kOk) return status;
    const int np = qp.num_parameters;
    covariance->resize(np, np);
    Eigen::VectorXd unit;
    for (int j = 0; j < np; ++j) {
      unit.setZero(layout_.size());
      unit(layout_.parameter(0) + j) = 1.0;
      if (!SolveFactorized(unit, &solution_)) return KktStatus::kSingular;
      covariance->col(j) = solution_.segment(layout_.parameter(0), np);
    }
    if ((covariance->diagonal().array() <= 0.0).any()) return KktStatus::kSingular;
    return KktStatus::kOk;
  }

 private:
  // Compressed columns for the entries in ForEachEntry's order; duplicates share a slot.
  void BuildPattern(int horizon, int num_parameters) {
    WindowQp zero;
    zero.horizon = horizon;
    zero.num_parameters = num_parameters;
    zero.dynamics.resize(horizon);
    for (StageLinearization& stage : zero.dynamics) {
      stage.A.setZero();
      stage.B.setZero();
      stage.E.setZero(2, num_parameters);
    }
    zero.state_weight.setZero();
    zero.input_weight.setZero();
    zero.arrival_information = AugmentedMatrix::Zero(2 + num_parameters, 2 + num_parameters);
    std::vector<std::pair<Index, Index>> entries;  // (col, row), in emission order
    layout_.ForEachEntry(zero, [&](int row, int col, double) { entries.emplace_back(col, row); });
    std::vector<std::size_t> order(entries.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return entries[a] < entries[b]; });
    const Index n = layout_.size();
    column_starts_.assign(n + 1, 0);
    slot_of_entry_.assign(entries.size(), 0);
    Index slots = -1;
    std::pair<Index, Index> previous{-1, -1};
    for (std::size_t i : order) {
      if (entries[i] != previous) {
        ++slots;
        row_indices_.push_back(entries[i].second);
        ++column_starts_[entries[i].first + 1];
        previous = entries[i];
      }
      slot_of_entry_[i] = slots;
    }
    for (Index c = 0; c < n; ++c) column_starts_[c + 1] += column_starts_[c];
    values_.assign(row_indices_.size(), 0.0);
  }

  KktStatus Factorize(const WindowQp& qp) {
    std::fill(values_.begin(), values_.end(), 0.0);
    std::size_t entry = 0;
    layout_.ForEachEntry(qp, [&](int, int, double value) {
      values_[slot_of_entry_[entry++]] += value;
    });
    for (double v : values_) {
      if (!std::isfinite(v)) return KktStatus::kNonFinite;
    }
    const Index n = layout_.size();
    if (symbolic_ == nullptr) {
      if (umfpack_dl_symbolic(n, n, column_starts_.data(), row_indices_.data(), values_.data(),
                              &symbolic_, control_, info_) != UMFPACK_OK) {
        symbolic_ = nullptr;
        return KktStatus::kSingular;
      }
    }
    if (numeric_ != nullptr) umfpack_dl_free_numeric(&numeric_);
    const Index status = umfpack_dl_numeric(column_starts_.data(), row_indices_.data(),
                                            values_.data(), symbolic_, &numeric_, control_, info_);
    if (status != UMFPACK_OK) {
      if (numeric_ != nullptr) umfpack_dl_free_numeric(&numeric_);
      numeric_ = nullptr;
      return KktStatus::kSingular;
    }
    return KktStatus::kOk;
  }

  bool SolveFactorized(const Eigen::VectorXd& rhs, Eigen::VectorXd* solution) {
    solution->resize(rhs.size());
    const Index status =
        umfpack_dl_solve(UMFPACK_A, column_starts_.data(), row_indices_.data(), values_.data(),
                         solution->data(), rhs.data(), numeric_, control_, info_);
    if (status != UMFPACK_OK || !solution->allFinite()) return false;
    // Residual check, as in the dense back end.
    residual_ = -rhs;
    for (Index c = 0; c + 1 < static_cast<Index>(column_starts_.size()); ++c) {
      for (Index p = column_starts_[c]; p < column_starts_[c + 1]; ++p) {
        residual_(row_indices_[p]) += values_[p] * (*solution)(c);
      }
    }
    return residual_.norm() <= kResidualTolerance * std::max(rhs.norm(), 1e-300);
  }

  KktLayout layout_;
  std::vector<Index> column_starts_;
  std::vector<Index> row_indices_;
  std::vector<double> values_;
  std::vector<Index> slot_of_entry_;
  double control_[UMFPACK_CONTROL];
  double info_[UMFPACK_INFO];
  void* symbolic_ = nullptr;
  void* numeric_ = nullptr;
  Eigen::VectorXd rhs_;
  Eigen::VectorXd solution_;
  Eigen::VectorXd residual_;
};

}  // namespace

std::unique_ptr<KktSolver> MakeSparseKktSolver(int horizon, int num_parameters) {
  return std::make_unique<SparseKktSolver>(horizon, num_parameters);
}

}  // namespace longhaul::internal
