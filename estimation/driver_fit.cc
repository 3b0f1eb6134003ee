#include "estimation/driver_fit.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "formats/errors.h"

namespace longhaul {
namespace {

// r_k = K_p e_k + K_i S_k + c_j − p^m_k [W] with gains (K_p, K_i) and the offset c_j = K_i I_0,j
// of the sample's segment: (4.9) written linearly in its unknowns.
struct PowerResidual {
  PowerResidual(double error, double integral, double power)
      : error(error), integral(integral), power(power) {}

  template <typename T>
  bool operator()(const T* const gains, const T* const offset, T* residual) const {
    residual[0] = gains[0] * error + gains[1] * integral + offset[0] - power;
    return true;
  }

  static ceres::CostFunction* Create(double error, double integral, double power) {
    return new ceres::AutoDiffCostFunction<PowerResidual, 1, 2, 1>(
        new PowerResidual(error, integral, power));
  }

  double error, integral, power;
};

double Median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

int OffsetOf(const DriverFitData& data, std::size_t k, bool single) {
  return single ? 0 : data.segment[k];
}

std::vector<double> Residuals(const DriverFitData& data, const double gains[2],
                              const std::vector<double>& offsets, bool single) {
  std::vector<double> r;
  for (std::size_t k = 0; k < data.error.size(); ++k) {
    if (data.fitted[k]) {
      r.push_back(gains[0] * data.error[k] + gains[1] * data.integral[k] +
                  offsets[OffsetOf(data, k, single)] - data.power[k]);
    }
  }
  return r;
}

// A segment without fitted samples (all saturated or braking) has no offset of its own; it keeps
// its predecessor's (the integral runs on through it as the model says), and leading ones take
// the first fitted segment's.
void CarryUnfittedOffsets(const DriverFitData& data, bool single, std::vector<double>* offsets) {
  std::vector<bool> has_samples(offsets->size(), false);
  for (std::size_t k = 0; k < data.error.size(); ++k) {
    if (data.fitted[k]) has_samples[OffsetOf(data, k, single)] = true;
  }
  int first = -1;
  for (std::size_t j = 0; j < offsets->size(); ++j) {
    if (has_samples[j]) {
      if (first < 0) first = static_cast<int>(j);
    } else if (j > 0 && first >= 0) {
      (*offsets)[j] = (*offsets)[j - 1];
    }
  }
  for (int j = 0; j < first; ++j) (*offsets)[j] = (*offsets)[first];
}

// Ceres on the fitted samples with the given loss (nullptr: least squares) from the guess.
ceres::Solver::Summary Solve(const DriverFitData& data, double huber_scale, int max_iterations,
                             bool single, double gains[2], std::vector<double>* offsets) {
  ceres::Problem problem;
  for (std::size_t k = 0; k < data.error.size(); ++k) {
    if (!data.fitted[k]) continue;
    problem.AddResidualBlock(PowerResidual::Create(data.error[k], data.integral[k], data.power[k]),
                             huber_scale > 0.0 ? new ceres::HuberLoss(huber_scale) : nullptr, gains,
                             &(*offsets)[OffsetOf(data, k, single)]);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary;
}

}  // namespace

bool DriverFitOptions::IsValid(std::string* why) const {
  if (!(speed_noise >= 0.0) || !std::isfinite(speed_noise) || (speed_noise > 0.0 && robust)) {
    if (why != nullptr) *why = "the speed-noise correction needs least squares (robust = false)";
    return false;
  }
  if (!(huber_scale >= 0.0) || !std::isfinite(huber_scale)) {
    if (why != nullptr) *why = "the Huber scale must be non-negative (0: from the data)";
    return false;
  }
  if (max_iterations < 1) {
    if (why != nullptr) *why = "max_iterations must be at least 1";
    return false;
  }
  return true;
}

DriverFitResult FitDriver(const DriverFitData& data, const DriverFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const auto start = std::chrono::steady_clock::now();
  DriverFitResult result;
  result.summary.solver = options.robust ? "ceres-huber" : "ceres-least-squares";
  result.summary.backend.name = "DENSE_QR";
  for (std::size_t k = 0; k < data.error.size(); ++k) {
    result.fitted_samples += data.fitted[k] ? 1 : 0;
    result.saturated_samples += data.saturated[k] ? 1 : 0;
  }
  // Start: linear least squares in (K_p, K_i, c_0, c_1, …).
  const bool single = options.single_offset;
  const int offset_count = single ? 1 : data.segments;
  result.offsets = offset_count;
  Eigen::MatrixXd design = Eigen::MatrixXd::Zero(result.fitted_samples, 2 + offset_count);
  Eigen::VectorXd target(result.fitted_samples);
  int row = 0;
  for (std::size_t k = 0; k < data.error.size(); ++k) {
    if (!data.fitted[k]) continue;
    design(row, 0) = data.error[k];
    design(row, 1) = data.integral[k];
    design(row, 2 + OffsetOf(data, k, single)) = 1.0;
    target(row++) = data.power[k];
  }
  // Columns scaled to unit norm for the QR (K_p·e and c differ by orders of magnitude); a
  // segment without fitted samples keeps a zero column and a zero offset.
  const Eigen::VectorXd scale = design.colwise().norm().transpose().cwiseMax(1e-300);
  const Eigen::VectorXd linear = (design * scale.cwiseInverse().asDiagonal())
                                     .colPivHouseholderQr()
                                     .solve(target)
                                     .cwiseQuotient(scale);
  double gains[2] = {linear(0), linear(1)};
  if (options.speed_noise > 0.0) {
    // Errors-in-variables correction of the normal equations (see the header); linear, so solved
    // directly.
    const double variance = options.speed_noise * options.speed_noise;
    Eigen::MatrixXd normal = design.transpose() * design;
    normal(0, 0) -= result.fitted_samples * variance;
    const Eigen::VectorXd corrected =
        (scale.cwiseInverse().asDiagonal() * normal * scale.cwiseInverse().asDiagonal())
            .ldlt()
            .solve(scale.cwiseInverse().asDiagonal() * (design.transpose() * target))
            .cwiseQuotient(scale);
    result.summary.solver = "corrected-least-squares";
    result.summary.backend.name = "Eigen LDLT";
    result.Kp = corrected(0);
    result.Ki = corrected(1);
    result.I0 = corrected(1) != 0.0 ? corrected(2) / corrected(1) : 0.0;
    std::vector<double> offsets(offset_count);
    for (int j = 0; j < offset_count; ++j) offsets[j] = corrected(2 + j);
    CarryUnfittedOffsets(data, single, &offsets);
    result.I0 = corrected(1) != 0.0 ? offsets[0] / corrected(1) : 0.0;
    result.offset_values = offsets;
    const double corrected_gains[2] = {result.Kp, result.Ki};
    const std::vector<double> r = Residuals(data, corrected_gains, offsets, single);
    double sum_squares = 0.0;
    for (double value : r) sum_squares += value * value;
    result.cost = sum_squares;
    result.rms = std::sqrt(sum_squares / static_cast<double>(r.size()));
    result.summary.final_cost = result.cost;
    result.summary.status =
        corrected.allFinite() ? SolverStatus::kConverged : SolverStatus::kNonFinite;
    result.summary.time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    return result;
  }
  std::vector<double> offsets(offset_count);
  for (int j = 0; j < offset_count; ++j) offsets[j] = linear(2 + j);
  ceres::Solver::Summary summary =
      Solve(data, 0.0, options.max_iterations, single, gains, &offsets);
  if (options.robust) {
    result.huber_scale = options.huber_scale;
    if (result.huber_scale == 0.0) {
      std::vector<double> r = Residuals(data, gains, offsets, single);
      const double center = Median(r);
      for (double& value : r) value = std::abs(value - center);
      result.huber_scale = 1.345 * 1.4826 * Median(r);
    }
    if (result.huber_scale > 0.0) {
      summary = Solve(data, result.huber_scale, options.max_iterations, single, gains, &offsets);
    }
  }
  result.Kp = gains[0];
  result.Ki = gains[1];
  CarryUnfittedOffsets(data, single, &offsets);
  result.I0 = gains[1] != 0.0 ? offsets[0] / gains[1] : 0.0;
  result.offset_values = offsets;
  result.cost = 2.0 * summary.final_cost;
  const std::vector<double> r = Residuals(data, gains, offsets, single);
  double sum_squares = 0.0;
  for (double value : r) sum_squares += value * value;
  result.rms = std::sqrt(sum_squares / static_cast<double>(r.size()));
  result.summary.iterations = static_cast<int>(summary.iterations.size());
  result.summary.initial_cost = 2.0 * summary.initial_cost;
  result.summary.final_cost = result.cost;
  result.summary.backend.status_code = static_cast<int>(summary.termination_type);
  result.summary.backend.status_text = summary.message;
  switch (summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      result.summary.status = SolverStatus::kConverged;
      break;
    case ceres::NO_CONVERGENCE:
      result.summary.status = SolverStatus::kMaxIterations;
      break;
    default:
      result.summary.status = SolverStatus::kBackendFailure;
      result.summary.message = summary.message;
  }
  if (!std::isfinite(result.Kp + result.Ki + result.I0)) {
    result.summary.status = SolverStatus::kNonFinite;
    result.summary.message = "the fit produced non-finite gains";
  }
  result.summary.time_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::vector<double> FittedPower(const DriverFitData& data, const DriverFitResult& fit,
                                double p_max) {
  std::vector<double> power(data.error.size());
  const bool single = fit.offset_values.size() == 1;
  for (std::size_t k = 0; k < power.size(); ++k) {
    const double offset = fit.offset_values[OffsetOf(data, k, single)];
    power[k] =
        std::clamp(fit.Kp * data.error[k] + fit.Ki * data.integral[k] + offset, -p_max, p_max);
  }
  return power;
}

}  // namespace longhaul
