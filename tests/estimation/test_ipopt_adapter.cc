// The Ipopt TNLP adapter of an MHE window against dense finite-difference references: n, m and
// the non-zero counts from the thesis's layout (3.16)–(3.17), the bounds, the constraint
// Jacobian's sparsity and values, the gradient, and the Hessian of the Lagrangian (exact from
// nested autodiff, and the Gauss-Newton option).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "estimation/ipopt/window_nlp.h"
#include "tests/estimation/window_fixtures.h"
#include "tests/support/jacobian_check.h"

namespace longhaul {
namespace {

using internal::WindowNlp;
using test_support::CentralDifferenceJacobian;
using test_support::CheckJacobian;
using test_support::JacobianCheckOptions;
using testing::ConstructedLog;
using testing::MakeWindow;
using Index = Ipopt::Index;

using testing::kA;
using testing::kC;
using testing::kW;

constexpr int kHorizon = 6;

class IpoptAdapter : public ::testing::TestWithParam<std::vector<TruckParameter>> {
 protected:
  IpoptAdapter()
      : log_(ConstructedLog(ConstructedKind::kRich, 10.0, 5)),
        window_(MakeWindow(log_, GetParam(), models::TruckParams{}, kHorizon, 30)),
        nlp_(new WindowNlp(kHorizon, window_.num_parameters(), IpoptHessian::kExact, true)) {
    // A full arrival information, so that Π's off-diagonal entries reach the Hessian.
    const int na = 2 + window_.num_parameters();
    Eigen::MatrixXd g = Eigen::MatrixXd::Random(na, na);
    ArrivalCost arrival = window_.arrival();
    arrival.information = g.transpose() * g;
    window_.SetArrival(arrival);
    nlp_->SetProblem(&window_, window_.InitialGuess());
    Index nnz_jac, nnz_h;
    WindowNlp::IndexStyleEnum style;
    EXPECT_TRUE(nlp_->get_nlp_info(n_, m_, nnz_jac, nnz_h, style));
    EXPECT_EQ(style, WindowNlp::C_STYLE);
    nnz_jac_ = nnz_jac;
    nnz_h_ = nnz_h;
  }

  // A point off the measurements, with the parameter copies ρ_k all different (Ipopt's iterates
  // satisfy the ties only at the end).
  Eigen::VectorXd Point() const {
    Eigen::VectorXd z(n_);
    MheVariables v = window_.InitialGuess();
    nlp_->Pack(v, z.data());
    std::mt19937 random(3);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (Index i = 0; i < n_; ++i) z(i) *= 1.0 + 0.03 * unit(random);
    return z;
  }
  std::vector<double> Scales() const {
    std::vector<double> scales(n_, 1.0);
    for (int k = 0; k < kHorizon; ++k) {
      for (int j = 0; j < window_.num_parameters(); ++j) {
        if (window_.estimated()[j] == kC) scales[nlp_->parameter_index(k) + j] = 1e-3;
      }
    }
    return scales;
  }

  Eigen::VectorXd Constraints(const Eigen::VectorXd& z) const {
    Eigen::VectorXd g(m_);
    EXPECT_TRUE(nlp_->eval_g(n_, z.data(), true, m_, g.data()));
    return g;
  }
  // The dense Jacobian from the adapter's triplets, and the triplets' positions.
  Eigen::MatrixXd Jacobian(const Eigen::VectorXd& z, std::set<std::pair<int, int>>* pattern) const {
    std::vector<Index> rows(nnz_jac_), cols(nnz_jac_);
    std::vector<double> values(nnz_jac_);
    EXPECT_TRUE(
        nlp_->eval_jac_g(n_, nullptr, false, m_, nnz_jac_, rows.data(), cols.data(), nullptr));
    EXPECT_TRUE(
        nlp_->eval_jac_g(n_, z.data(), true, m_, nnz_jac_, nullptr, nullptr, values.data()));
    Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(m_, n_);
    for (int e = 0; e < nnz_jac_; ++e) {
      EXPECT_TRUE(rows[e] >= 0 && rows[e] < m_ && cols[e] >= 0 && cols[e] < n_);
      EXPECT_TRUE(pattern->insert({rows[e], cols[e]}).second)
          << "entry (" << rows[e] << ", " << cols[e] << ") given twice";
      jacobian(rows[e], cols[e]) += values[e];
    }
    return jacobian;
  }
  Eigen::VectorXd Gradient(const Eigen::VectorXd& z) const {
    Eigen::VectorXd gradient(n_);
    EXPECT_TRUE(nlp_->eval_grad_f(n_, z.data(), true, gradient.data()));
    return gradient;
  }
  // The symmetric Hessian of the Lagrangian from the adapter's lower triangle.
  Eigen::MatrixXd Hessian(const Eigen::VectorXd& z, double obj_factor,
                          const Eigen::VectorXd& lambda,
                          std::set<std::pair<int, int>>* pattern) const {
    std::vector<Index> rows(nnz_h_), cols(nnz_h_);
    std::vector<double> values(nnz_h_);
    EXPECT_TRUE(nlp_->eval_h(n_, nullptr, false, 0.0, m_, nullptr, false, nnz_h_, rows.data(),
                             cols.data(), nullptr));
    EXPECT_TRUE(nlp_->eval_h(n_, z.data(), true, obj_factor, m_, lambda.data(), true, nnz_h_,
                             nullptr, nullptr, values.data()));
    Eigen::MatrixXd hessian = Eigen::MatrixXd::Zero(n_, n_);
    for (int e = 0; e < nnz_h_; ++e) {
      EXPECT_GE(rows[e], cols[e]) << "not in the lower triangle";
      EXPECT_TRUE(pattern->insert({rows[e], cols[e]}).second);
      hessian(rows[e], cols[e]) += values[e];
      if (rows[e] != cols[e]) hessian(cols[e], rows[e]) += values[e];
    }
    return hessian;
  }

  MeasurementLog log_;
  MheWindow window_;
  Ipopt::SmartPtr<WindowNlp> nlp_;
  Index n_ = 0, m_ = 0;
  int nnz_jac_ = 0, nnz_h_ = 0;
};

TEST_P(IpoptAdapter, SizesAreTheThesisLayout) {
  const int np = window_.num_parameters();
  // z = [x_0 u_0 ρ_0 … x_{N−1} u_{N−1} ρ_{N−1} x_N]: N stages of 2 + 2 + n_ρ, then x_N.
  EXPECT_EQ(n_, kHorizon * (2 + 2 + np) + 2);
  // N dynamics of 2 rows, N − 1 ties of n_ρ rows.
  EXPECT_EQ(m_, 2 * kHorizon + np * (kHorizon - 1));
  // Per dynamics row: 1 for x_{k+1} and the 4 + n_ρ stage variables; per tie row 2.
  EXPECT_EQ(nnz_jac_, 2 * kHorizon * (1 + 4 + np) + 2 * np * (kHorizon - 1));
  // The lower triangle of each stage block, and the diagonal of x_N.
  EXPECT_EQ(nnz_h_, kHorizon * (4 + np) * (5 + np) / 2 + 2);
}

TEST_P(IpoptAdapter, BoundsAreTheDynamicsAndTheSigns) {
  std::vector<double> xl(n_), xu(n_), gl(m_), gu(m_);
  ASSERT_TRUE(nlp_->get_bounds_info(n_, xl.data(), xu.data(), m_, gl.data(), gu.data()));
  for (Index i = 0; i < m_; ++i) {
    EXPECT_EQ(gl[i], 0.0);
    EXPECT_EQ(gu[i], 0.0);
  }
  int bounded = 0;
  for (Index i = 0; i < n_; ++i) {
    EXPECT_GE(xu[i], 1e19);
    if (xl[i] == 0.0)
      ++bounded;
    else
      EXPECT_LE(xl[i], -1e19);
  }
  int nonnegative = 0;
  for (TruckParameter p : GetParam()) nonnegative += (p == kC || p == kA) ? 1 : 0;
  EXPECT_EQ(bounded, nonnegative * kHorizon);  // on every copy ρ_k
}

TEST_P(IpoptAdapter, ConstraintJacobianMatchesDenseFiniteDifferences) {
  const Eigen::VectorXd z = Point();
  std::set<std::pair<int, int>> pattern;
  const Eigen::MatrixXd jacobian = Jacobian(z, &pattern);
  JacobianCheckOptions options;
  options.name = "∇gᵀ of (3.16)";
  options.variable_scales = Scales();
  // g_k = x_{k+1} − F(x_k, ...) cancels terms of the size of the states (s ≈ 600 m).
  options.output_scales.assign(m_, 1e3);
  const auto result =
      CheckJacobian([&](const Eigen::VectorXd& x) { return Constraints(x); }, z, jacobian, options);
  EXPECT_TRUE(result.ok) << result.report;
  // The sparsity: every entry outside the pattern is exactly zero in the reference (g_k does not
  // depend on the variables of other stages at all), and the pattern is not padded beyond the
  // stage blocks: each structural entry is non-zero in the reference, except ∂F_s/∂(τ, θ, ρ),
  // which the model's form makes zero (F_s = s + Δt v) but which the dense stage block keeps.
  int structural_zeros = 0;
  for (Index r = 0; r < m_; ++r) {
    for (Index c = 0; c < n_; ++c) {
      const bool in_pattern = pattern.count({r, c}) > 0;
      if (!in_pattern) {
        EXPECT_EQ(result.finite_difference(r, c), 0.0) << "(" << r << ", " << c << ")";
      } else if (result.finite_difference(r, c) == 0.0) {
        ++structural_zeros;
      }
    }
  }
  // F_s = s + Δt v does not depend on τ, θ, ρ (2 + n_ρ zeros), F_v not on s (1 zero).
  EXPECT_EQ(structural_zeros, kHorizon * (3 + window_.num_parameters()));
}

TEST_P(IpoptAdapter, GradientMatchesFiniteDifferences) {
  const Eigen::VectorXd z = Point();
  JacobianCheckOptions options;
  options.name = "∇f of (3.13)";
  options.variable_scales = Scales();
  const auto objective = [&](const Eigen::VectorXd& x) {
    double f = 0.0;
    EXPECT_TRUE(nlp_->eval_f(n_, x.data(), true, f));
    return f;
  };
  const auto result = CheckJacobian(objective, z, Gradient(z).transpose(), options);
  EXPECT_TRUE(result.ok) << result.report;
  double f = 0.0;
  ASSERT_TRUE(nlp_->eval_f(n_, z.data(), true, f));
  MheVariables v;
  nlp_->Unpack(z.data(), &v);
  EXPECT_DOUBLE_EQ(f, window_.Objective(v));
}

TEST_P(IpoptAdapter, HessianOfTheLagrangianMatchesFiniteDifferences) {
  const Eigen::VectorXd z = Point();
  // Multipliers of the size a solution has (λ ≈ ∂J/∂x, up to 1e3 on the speeds).
  std::mt19937 random(9);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::VectorXd lambda(m_);
  for (Index i = 0; i < m_; ++i) lambda(i) = 300.0 * unit(random);
  const double obj_factor = 0.7;
  // ∇L = σ_f ∇f + ∇g λ from the adapter's first derivatives (checked above).
  const auto lagrangian_gradient = [&](const Eigen::VectorXd& x) {
    std::set<std::pair<int, int>> unused;
    return Eigen::VectorXd(obj_factor * Gradient(x) + Jacobian(x, &unused).transpose() * lambda);
  };
  std::set<std::pair<int, int>> pattern;
  const Eigen::MatrixXd hessian = Hessian(z, obj_factor, lambda, &pattern);
  JacobianCheckOptions options;
  options.name = "∇²L";
  options.variable_scales = Scales();
  // ∇L holds terms 2 q (x − x^m) of up to 1e3 and λ·∂F terms of the same size.
  options.output_scales.assign(n_, 1e4);
  const auto result = CheckJacobian(lagrangian_gradient, z, hessian, options);
  EXPECT_TRUE(result.ok) << result.report;
  for (Index r = 0; r < n_; ++r) {
    for (Index c = 0; c <= r; ++c) {
      if (pattern.count({r, c}) == 0) {
        EXPECT_EQ(result.finite_difference(r, c), 0.0) << "(" << r << ", " << c << ")";
      }
    }
  }
  // The constraint curvature is there: with λ = 0 the Hessian differs.
  std::set<std::pair<int, int>> again;
  const Eigen::MatrixXd objective_only = Hessian(z, obj_factor, Eigen::VectorXd::Zero(m_), &again);
  EXPECT_GT((hessian - objective_only).cwiseAbs().maxCoeff(), 1e-3);

  // Gauss-Newton keeps σ_f ∇²f only, whatever λ.
  Ipopt::SmartPtr<WindowNlp> gauss_newton =
      new WindowNlp(kHorizon, window_.num_parameters(), IpoptHessian::kGaussNewton, true);
  gauss_newton->SetProblem(&window_, window_.InitialGuess());
  std::vector<Index> rows(nnz_h_), cols(nnz_h_);
  std::vector<double> values(nnz_h_);
  ASSERT_TRUE(gauss_newton->eval_h(n_, nullptr, false, 0.0, m_, nullptr, false, nnz_h_, rows.data(),
                                   cols.data(), nullptr));
  ASSERT_TRUE(gauss_newton->eval_h(n_, z.data(), true, obj_factor, m_, lambda.data(), true, nnz_h_,
                                   nullptr, nullptr, values.data()));
  for (int e = 0; e < nnz_h_; ++e) {
    EXPECT_DOUBLE_EQ(values[e], objective_only(rows[e], cols[e]));
  }
}

// The user scaling: every variable and constraint in units of its deviation.
TEST_P(IpoptAdapter, ScalingIsOneOverTheDeviations) {
  double obj_scaling = 0.0;
  bool use_x = false, use_g = false;
  std::vector<double> x_scaling(n_), g_scaling(m_);
  ASSERT_TRUE(nlp_->get_scaling_parameters(obj_scaling, use_x, n_, x_scaling.data(), use_g, m_,
                                           g_scaling.data()));
  EXPECT_TRUE(use_x && use_g);
  EXPECT_EQ(obj_scaling, 1.0);
  const NoiseDeviations sigma;  // Table 6.3, as MakeWindow uses
  for (int k = 0; k < kHorizon; ++k) {
    EXPECT_DOUBLE_EQ(x_scaling[nlp_->state_index(k)], 1.0 / sigma.s);
    EXPECT_DOUBLE_EQ(x_scaling[nlp_->state_index(k) + 1], 1.0 / sigma.v);
    EXPECT_DOUBLE_EQ(x_scaling[nlp_->input_index(k)], 1.0 / sigma.tau);
    EXPECT_DOUBLE_EQ(x_scaling[nlp_->input_index(k) + 1], 1.0 / sigma.theta);
    for (int j = 0; j < window_.num_parameters(); ++j) {
      EXPECT_EQ(x_scaling[nlp_->parameter_index(k) + j], window_.estimated()[j] == kC ? 1e3 : 1.0);
    }
    EXPECT_DOUBLE_EQ(g_scaling[2 * k], 1.0 / sigma.s);
    EXPECT_DOUBLE_EQ(g_scaling[2 * k + 1], 1.0 / sigma.v);
  }
  EXPECT_DOUBLE_EQ(x_scaling[nlp_->state_index(kHorizon)], 1.0 / sigma.s);
}

// At a point that satisfies (3.16) — states simulated, one ρ in every copy — g is zero, and
// Pack/Unpack are inverse.
TEST_P(IpoptAdapter, FeasiblePointHasZeroConstraints) {
  MheVariables v = window_.InitialGuess();
  for (int k = 0; k < kHorizon; ++k) {
    v.x[k + 1] = window_.StageTransition<double>(k, v.x[k], v.u[k](0), v.u[k](1), v.rho.data());
  }
  Eigen::VectorXd z(n_);
  nlp_->Pack(v, z.data());
  EXPECT_EQ(Constraints(z).cwiseAbs().maxCoeff(), 0.0);
  MheVariables back;
  nlp_->Unpack(z.data(), &back);
  for (int k = 0; k <= kHorizon; ++k) EXPECT_EQ(back.x[k], v.x[k]);
  EXPECT_EQ(back.rho, v.rho);
}

INSTANTIATE_TEST_SUITE_P(Subsets, IpoptAdapter,
                         ::testing::Values(std::vector<TruckParameter>{kC},
                                           std::vector<TruckParameter>{kW},
                                           std::vector<TruckParameter>{kC, kA, kW}),
                         [](const auto& info) {
                           std::string name;
                           for (TruckParameter p : info.param) name += ParameterName(p);
                           return name;
                         });

}  // namespace
}  // namespace longhaul
