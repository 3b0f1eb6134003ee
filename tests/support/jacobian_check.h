// The one Jacobian checker of the test suite: an autodiff (ceres::Jet) or a given (analytic)
// Jacobian is compared with central differences, entry by entry, under a named mixed
// absolute/relative tolerance, and the failing entries are named in a report.
//
// The functor maps an Eigen column vector of size N to a column vector of size M (or to a
// scalar, read as M = 1), templated on the scalar so that one definition serves double and Jet:
//
//   struct Model {
//     template <typename T>
//     Eigen::Matrix<T, 2, 1> operator()(const Eigen::Matrix<T, 3, 1>& x) const;
//   };
//   JacobianCheckOptions options;
//   options.name = "Model (2.4)";
//   options.row_names = {"sdot", "vdot"};
//   options.col_names = {"v", "tau", "theta"};
//   const JacobianCheckResult r = CheckJacobian(Model{}, x0, options);             // autodiff
//   const JacobianCheckResult q = CheckJacobian(Model{}, x0, analytic, options);   // given J
//   EXPECT_TRUE(r.ok) << r.report;
//
// The given-Jacobian overload evaluates the functor in double only, so it also takes dynamic
// sizes (Eigen::VectorXd) and functors that are not templated.
//
// Central differences, column j:  D_ij = (f_i(x + h_j e_j) − f_i(x − h_j e_j)) / (2 h_j),
//   h_j = cbrt(eps) · s_j,   s_j = max(scale_j, |x_j|),   scale_j = 1 unless given.
// Why cbrt(eps): the error of D_ij is truncation h_j² |∂³f_i/∂x_j³| / 6 plus roundoff
// ≈ eps |f_i| / h_j; the sum is smallest for h_j ∝ eps^(1/3), where both terms are
// ≈ eps^(2/3) ≈ 4e-11 in units of |f_i| / s_j when f varies on the scale s_j of x_j. The floor
// scale_j = 1 treats SI magnitudes below 1 as O(1) (a slope of 0.02 rad is stepped by 6e-6 rad);
// a variable whose natural magnitude is far below 1 (the smoothness a ≈ 5e-6 1/W of (4.17))
// needs its own scale_j, otherwise the step would exceed the value itself.
// Truncation grows as (h_j / L)² relative when f varies on a length L shorter than s_j; with the
// relative tolerance of 1e-6 below, the check is sound while s_j / L ≲ 100 (the driver's smooth
// saturation seen through v has s/L = v·a·K_p ≈ 85 and uses ~0.1 of its tolerance).
// The step actually taken is the representable (x_j + h_j) − (x_j − h_j), which removes the
// error of rounding x_j ± h_j.
//
// Tolerance of entry (i, j), with J the checked Jacobian:
//   |J_ij − D_ij| ≤ absolute_tolerance · max(F_i, |f_i(x)|) / s_j
//                 + relative_tolerance · max(|J_ij|, |D_ij|),   F_i = 1 unless given.
// The first term is the scale on which central differences can resolve a derivative of f_i
// with respect to x_j (see above: the error is ≈ 4e-11 · |f_i| / s_j on a smooth model; the
// floor F_i = 1 covers outputs that vanish at the point by cancellation of O(1) terms, such
// as v̇ at cruise; an output made of larger cancelling terms needs its own F_i). The second term
// covers entries that are large compared with |f_i| / s_j, i.e. functions that vary on a scale
// finer than s_j. Both default to 1e-6: four to five orders of magnitude above the expected error
// of a smooth model (room for the unknown third derivatives), and still far below any error of a
// wrong derivation (a sign error is a 200 % error, a missing cos θ at θ = 0.02 a 2e-4 relative
// error).
#pragma once

#include <ceres/jet.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

namespace longhaul::test_support {

// Default tolerances of the comparison, see the header comment for the derivation.
inline constexpr double kJacobianAbsoluteTolerance = 1e-6;  // in units of max(F_i,|f_i|) / s_j
inline constexpr double kJacobianRelativeTolerance = 1e-6;  // of max(|J_ij|, |D_ij|)

struct JacobianCheckOptions {
  // What is differentiated, e.g. "TruckDynamics (2.4)"; starts the report.
  std::string name = "Jacobian";
  // Optional names of the outputs f_i and inputs x_j; missing names read "f[i]" and "x[j]".
  std::vector<std::string> row_names;
  std::vector<std::string> col_names;
  // Optional typical magnitude scale_j of each input (default 1): the step and the absolute
  // tolerance use s_j = max(scale_j, |x_j|).
  std::vector<double> variable_scales;
  // Optional typical magnitude F_i of each output (default 1): the absolute tolerance uses
  // max(F_i, |f_i(x)|). Give it for an output that vanishes at the point by cancellation of
  // terms much larger than 1 (a saturated power of 0 W made of two 1e5 W terms).
  std::vector<double> output_scales;
  double absolute_tolerance = kJacobianAbsoluteTolerance;
  double relative_tolerance = kJacobianRelativeTolerance;
  // How many failing entries the report lists (worst first).
  int max_reported_entries = 8;
};

struct JacobianCheckResult {
  bool ok = false;         // every entry within its tolerance
  double max_error = 0.0;  // max over entries of |J_ij − D_ij| / tolerance_ij (ok iff ≤ 1)
  int worst_row = -1;      // the entry where that maximum is attained
  int worst_col = -1;
  std::string report;                 // one line of verdict, then the failing entries by name
  Eigen::MatrixXd jacobian;           // the checked Jacobian J (autodiff or given)
  Eigen::MatrixXd finite_difference;  // the central-difference Jacobian D
};

namespace internal {

template <typename Value>
inline constexpr bool kIsEigen = std::is_base_of_v<Eigen::EigenBase<Value>, Value>;

// A functor output in double as a column vector (a scalar output is a vector of size 1).
template <typename Value>
Eigen::VectorXd ToVector(const Value& value) {
  if constexpr (kIsEigen<Value>) {
    static_assert(Value::ColsAtCompileTime == 1, "the functor must return a column vector");
    return Eigen::VectorXd(value);
  } else {
    return Eigen::VectorXd::Constant(1, static_cast<double>(value));
  }
}

// The Jacobian carried by a Jet-valued output: row i holds the derivative part of f_i.
template <int N, typename Value>
Eigen::MatrixXd JetJacobian(const Value& value) {
  if constexpr (kIsEigen<Value>) {
    static_assert(Value::ColsAtCompileTime == 1, "the functor must return a column vector");
    Eigen::MatrixXd jacobian(value.size(), N);
    for (Eigen::Index i = 0; i < value.size(); ++i) jacobian.row(i) = value(i).v.transpose();
    return jacobian;
  } else {
    return value.v.transpose();
  }
}

inline std::string EntryName(const JacobianCheckOptions& options, Eigen::Index row,
                             Eigen::Index col) {
  const auto named = [](const std::vector<std::string>& names, Eigen::Index k,
                        const char* fallback) {
    if (k < static_cast<Eigen::Index>(names.size())) return names[k];
    return std::string(fallback) + "[" + std::to_string(k) + "]";
  };
  return "d " + named(options.row_names, row, "f") + " / d " + named(options.col_names, col, "x");
}

inline std::string Scientific(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6e", value);
  return buffer;
}

}  // namespace internal

// s_j = max(scale_j, |x_j|) of the header comment.
inline double VariableScale(const JacobianCheckOptions& options, Eigen::Index j, double x_j) {
  const double scale = j < static_cast<Eigen::Index>(options.variable_scales.size())
                           ? options.variable_scales[j]
                           : 1.0;
  return std::max(scale, std::abs(x_j));
}

// max(F_i, |f_i|) of the header comment.
inline double OutputScale(const JacobianCheckOptions& options, Eigen::Index i, double f_i) {
  const double scale =
      i < static_cast<Eigen::Index>(options.output_scales.size()) ? options.output_scales[i] : 1.0;
  return std::max(scale, std::abs(f_i));
}

// The central-difference Jacobian D of a double-valued functor at x (step of the header comment).
template <typename Functor, typename Vector>
Eigen::MatrixXd CentralDifferenceJacobian(const Functor& functor, const Vector& x,
                                          const JacobianCheckOptions& options = {}) {
  const double cbrt_eps = std::cbrt(std::numeric_limits<double>::epsilon());
  const Eigen::VectorXd value = internal::ToVector(functor(x));
  Eigen::MatrixXd jacobian(value.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    const double step = cbrt_eps * VariableScale(options, j, x(j));
    Vector forward = x;
    Vector backward = x;
    forward(j) += step;
    backward(j) -= step;
    const double taken = forward(j) - backward(j);  // the representable 2 h_j
    const Eigen::VectorXd value_forward = internal::ToVector(functor(forward));
    const Eigen::VectorXd value_backward = internal::ToVector(functor(backward));
    // Entry by entry: a vectorized expression on these size-1 heap vectors (scalar functors)
    // trips a false -Warray-bounds in GCC 12.
    for (Eigen::Index i = 0; i < value.size(); ++i) {
      jacobian(i, j) = (value_forward(i) - value_backward(i)) / taken;
    }
  }
  return jacobian;
}

// Compares a checked Jacobian with central differences D; `value` is f(x). `what` names the
// checked Jacobian in the report ("autodiff", "given").
inline JacobianCheckResult CompareJacobians(const Eigen::MatrixXd& jacobian,
                                            const Eigen::MatrixXd& finite_difference,
                                            const Eigen::VectorXd& value, const Eigen::VectorXd& x,
                                            const JacobianCheckOptions& options,
                                            const std::string& what) {
  JacobianCheckResult result;
  result.jacobian = jacobian;
  result.finite_difference = finite_difference;
  std::ostringstream report;
  if (jacobian.rows() != finite_difference.rows() || jacobian.cols() != finite_difference.cols()) {
    report << options.name << ": the " << what << " Jacobian is " << jacobian.rows() << "x"
           << jacobian.cols() << " but the functor maps " << x.size() << " inputs to "
           << finite_difference.rows() << " outputs";
    result.report = report.str();
    return result;
  }

  struct Failure {
    double ratio;
    Eigen::Index row, col;
    double tolerance;
  };
  std::vector<Failure> failures;
  result.max_error = -1.0;
  for (Eigen::Index i = 0; i < jacobian.rows(); ++i) {
    for (Eigen::Index j = 0; j < jacobian.cols(); ++j) {
      const double checked = jacobian(i, j);
      const double central = finite_difference(i, j);
      const double tolerance =
          options.absolute_tolerance * OutputScale(options, i, value(i)) /
              VariableScale(options, j, x(j)) +
          options.relative_tolerance * std::max(std::abs(checked), std::abs(central));
      const double difference = std::abs(checked - central);
      // A NaN anywhere is a failure with an infinite error.
      const double ratio = std::isnan(difference) ? std::numeric_limits<double>::infinity()
                           : difference == 0.0    ? 0.0
                                                  : difference / tolerance;
      if (ratio > result.max_error) {
        result.max_error = ratio;
        result.worst_row = static_cast<int>(i);
        result.worst_col = static_cast<int>(j);
      }
      if (!(difference <= tolerance)) failures.push_back({ratio, i, j, tolerance});
    }
  }
  result.max_error = std::max(result.max_error, 0.0);
  result.ok = failures.empty();

  const Eigen::Index entries = jacobian.size();
  if (result.ok) {
    report << options.name << ": " << what << " Jacobian (" << jacobian.rows() << "x"
           << jacobian.cols() << ") matches central differences at all " << entries << " entries";
    if (result.worst_row >= 0) {
      report << " (worst: " << internal::EntryName(options, result.worst_row, result.worst_col)
             << " at " << internal::Scientific(result.max_error) << " of its tolerance)";
    }
  } else {
    std::sort(failures.begin(), failures.end(),
              [](const Failure& a, const Failure& b) { return a.ratio > b.ratio; });
    report << options.name << ": " << what << " Jacobian (" << jacobian.rows() << "x"
           << jacobian.cols() << ") FAILS central differences at " << failures.size() << " of "
           << entries << " entries (worst error " << internal::Scientific(result.max_error)
           << " times its tolerance):";
    const int listed = std::min<int>(options.max_reported_entries, failures.size());
    for (int k = 0; k < listed; ++k) {
      const Failure& f = failures[k];
      report << "\n  " << internal::EntryName(options, f.row, f.col) << " (row " << f.row
             << ", col " << f.col << "): " << what << " "
             << internal::Scientific(jacobian(f.row, f.col)) << ", central difference "
             << internal::Scientific(finite_difference(f.row, f.col)) << ", |difference| "
             << internal::Scientific(
                    std::abs(jacobian(f.row, f.col) - finite_difference(f.row, f.col)))
             << ", tolerance " << internal::Scientific(f.tolerance);
    }
    if (listed < static_cast<int>(failures.size())) {
      report << "\n  ... and " << failures.size() - listed << " more";
    }
  }
  result.report = report.str();
  return result;
}

// The autodiff Jacobian of `functor` at x (ceres::Jet<double, N>, one derivative per input)
// against central differences.
template <typename Functor, int N>
JacobianCheckResult CheckJacobian(const Functor& functor, const Eigen::Matrix<double, N, 1>& x,
                                  const JacobianCheckOptions& options = {}) {
  static_assert(N > 0,
                "autodiff needs a fixed-size input; for dynamic sizes pass a Jacobian to the "
                "given-Jacobian overload of CheckJacobian");
  using Jet = ceres::Jet<double, N>;
  Eigen::Matrix<Jet, N, 1> x_jet;
  for (int j = 0; j < N; ++j) x_jet(j) = Jet(x(j), j);
  const Eigen::MatrixXd autodiff = internal::JetJacobian<N>(functor(x_jet));
  const Eigen::VectorXd value = internal::ToVector(functor(x));
  return CompareJacobians(autodiff, CentralDifferenceJacobian(functor, x, options), value, x,
                          options, "autodiff");
}

// A given (analytic) Jacobian of `functor` at x against central differences.
template <typename Functor, typename Vector, typename Derived>
JacobianCheckResult CheckJacobian(const Functor& functor, const Vector& x,
                                  const Eigen::MatrixBase<Derived>& jacobian,
                                  const JacobianCheckOptions& options = {}) {
  const Eigen::VectorXd value = internal::ToVector(functor(x));
  return CompareJacobians(Eigen::MatrixXd(jacobian), CentralDifferenceJacobian(functor, x, options),
                          value, Eigen::VectorXd(x), options, "given");
}

}  // namespace longhaul::test_support
