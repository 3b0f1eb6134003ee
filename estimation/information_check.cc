// The data's information against the prior's (estimation/information_check.h).
#include "estimation/information_check.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

namespace longhaul {

InformationCheck CheckInformation(const ParameterMatrix& covariance,
                                  const ParameterVector& prior_weight) {
  InformationCheck check;
  const int np = static_cast<int>(prior_weight.size());
  if (np == 0 || covariance.rows() != np || covariance.cols() != np || !covariance.allFinite() ||
      !(prior_weight.array() > 0.0).all() || !prior_weight.allFinite()) {
    return check;
  }
  const Eigen::VectorXd scale = prior_weight.cast<double>().array().sqrt();
  const Eigen::MatrixXd whitened =
      scale.asDiagonal() * covariance.cast<double>() * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(0.5 *
                                                             (whitened + whitened.transpose()));
  if (eigen.info() != Eigen::Success) return check;
  const double largest = eigen.eigenvalues()(np - 1);
  if (!(largest > 0.0) || !std::isfinite(largest)) return check;
  check.computed = true;
  check.over_prior = 1.0 / largest;
  Eigen::VectorXd direction = eigen.eigenvectors().col(np - 1);
  // The sign is arbitrary: make the largest component positive, so that messages repeat.
  Eigen::Index biggest = 0;
  direction.cwiseAbs().maxCoeff(&biggest);
  if (direction(biggest) < 0.0) direction = -direction;
  check.direction = direction;
  return check;
}

std::vector<std::string> InformationWarnings(const InformationCheck& check,
                                             const std::vector<std::string>& names,
                                             double minimum) {
  if (!check.computed || !(check.over_prior < minimum)) return {};
  std::string direction;
  for (int j = 0; j < check.direction.size() && j < static_cast<int>(names.size()); ++j) {
    char component[32];
    std::snprintf(component, sizeof component, "%.2f", check.direction(j));
    direction += (j == 0 ? "" : ", ") + names[j] + " " + component;
  }
  char ratio[32];
  std::snprintf(ratio, sizeof ratio, "%.3g", check.over_prior);
  return {"the data hardly inform the estimate: in its least informed direction (" + direction +
          ") it holds only " + ratio +
          " times the prior's information (1: the log added nothing), so the estimate there is "
          "the prior's and its std understates the error; the log needs more varied speed, "
          "torque and slope (or estimate fewer parameters)"};
}

}  // namespace longhaul
