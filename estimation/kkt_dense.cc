// The dense back end: the thesis's full KKT matrix (3.11), dense LU with partial pivoting, and
// the literal null-space covariance (3.29)–(3.33). The baseline the others are measured against.
#include <Eigen/Dense>

#include "estimation/kkt.h"
#include "estimation/kkt_layout.h"

namespace longhaul::internal {
namespace {

// A solution is accepted when it reproduces the right-hand side to this relative residual; LU
// with partial pivoting on a singular matrix returns garbage rather than failing, and this is how
// that shows. 1e-8 leaves room for the condition of a well-posed window (≈1e10 with Table 6.3
// weights) while catching a singular one (residual O(1)).
constexpr double kResidualTolerance = 1e-8;

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

class DenseKktSolver final : public KktSolver {
 public:
  DenseKktSolver(int horizon, int num_parameters)
      : layout_(horizon, num_parameters),
        matrix_(layout_.size(), layout_.size()),
        lu_(layout_.size()) {}

  KktBackend backend() const override { return KktBackend::kDense; }

  KktStatus Solve(const WindowQp& qp, WindowStep* step) override {
    Assemble(qp);
    layout_.RightHandSide(qp, &rhs_);
    if (!AllFinite(matrix_) || !rhs_.allFinite()) return KktStatus::kNonFinite;
    lu_.compute(matrix_);
    solution_ = lu_.solve(rhs_);
    if (!solution_.allFinite()) return KktStatus::kSingular;
    const double residual = (matrix_ * solution_ - rhs_).norm();
    if (residual > kResidualTolerance * std::max(rhs_.norm(), 1e-300)) return KktStatus::kSingular;
    layout_.Unpack(solution_, step);
    return KktStatus::kOk;
  }

  KktStatus ParameterCovariance(const WindowQp& qp, ParameterMatrix* covariance) override {
    Eigen::MatrixXd hessian, jacobian;
    layout_.Hessian(qp, &hessian);
    layout_.ConstraintJacobian(qp, &jacobian);
    if (!hessian.allFinite() || !jacobian.allFinite()) return KktStatus::kNonFinite;
    // 𝒩: the last n − m columns of Q in ∇g = Q R (∇g = jacobianᵀ has full column rank).
    const int n = layout_.variables();
    const int m = layout_.constraints();
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(jacobian.transpose());
    const Eigen::MatrixXd q = qr.householderQ();
    const Eigen::MatrixXd null_space = q.rightCols(n - m);
    const Eigen::MatrixXd reduced = null_space.transpose() * hessian * null_space;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(reduced);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return KktStatus::kSingular;
    const int np = qp.num_parameters;
    const Eigen::MatrixXd rows = null_space.middleRows(layout_.parameter(0), np);
    const Eigen::MatrixXd result = rows * ldlt.solve(rows.transpose());  // 𝒩(𝒩ᵀH𝒩)⁻¹𝒩ᵀ, ρ block
    if (!result.allFinite() || (result.diagonal().array() <= 0.0).any()) {
      return KktStatus::kSingular;
    }
    *covariance = result;
    return KktStatus::kOk;
  }

 private:
  void Assemble(const WindowQp& qp) {
    matrix_.setZero();
    layout_.ForEachEntry(qp, [this](int row, int col, double value) { matrix_(row, col) += value; });
  }

  KktLayout layout_;
  Eigen::MatrixXd matrix_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  Eigen::VectorXd rhs_;
  Eigen::VectorXd solution_;
};

}  // namespace

std::unique_ptr<KktSolver> MakeDenseKktSolver(int horizon, int num_parameters) {
  return std::make_unique<DenseKktSolver>(horizon, num_parameters);
}

}  // namespace longhaul::internal
