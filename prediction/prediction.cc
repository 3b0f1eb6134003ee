// Shared parts of the model integrators; see prediction.h.
#include "prediction/prediction.h"

#include <cmath>
#include <cstdio>

#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using internal::NumberText;

}  // namespace

bool ClosedLoop::IsValid(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  auto finite = [](double x) { return std::isfinite(x); };
  if (!(truck.m > 0.0) || !finite(truck.m)) return fail("the mass m must be positive");
  if (!(truck.r_wheel > 0.0) || !finite(truck.r_wheel)) {
    return fail("the wheel radius r_wheel must be positive");
  }
  if (!(truck.J_wheel >= 0.0) || !finite(truck.J_wheel)) {
    return fail("the wheel inertia J_wheel must not be negative");
  }
  for (double value : {truck.CdAf, truck.C_roll, truck.rho_a, truck.g, truck.W}) {
    if (!finite(value)) return fail("every truck parameter must be finite");
  }
  if (!(driver.Kp >= 0.0) || !finite(driver.Kp)) {
    return fail("Kp = " + NumberText(driver.Kp) + " must be finite and not negative");
  }
  if (!(driver.Ki >= 0.0) || !finite(driver.Ki)) {
    return fail("Ki = " + NumberText(driver.Ki) + " must be finite and not negative");
  }
  if (!(driver.pmax > 0.0) || !finite(driver.pmax)) {
    return fail("pmax = " + NumberText(driver.pmax) + " W must be positive and finite");
  }
  if (model == models::DriverModel::kModel2 && (!(driver.Kb > 0.0) || !finite(driver.Kb))) {
    return fail("Kb = " + NumberText(driver.Kb) + " s must be positive and finite for driver #2");
  }
  return true;
}

double IntegratorFromPower(const ClosedLoop& loop, double power, double error) {
  return loop.model == models::DriverModel::kModel1
             ? models::Driver1IntegratorFromPower(loop.driver, power, error)
             : models::Driver2IntegratorFromPower(loop.driver, power, error);
}

const char* ToString(PredictionStatus status) {
  switch (status) {
    case PredictionStatus::kSuccess:
      return "success";
    case PredictionStatus::kSpeedBelowFloor:
      return "speed below the floor";
    case PredictionStatus::kNonFinite:
      return "non-finite state";
    case PredictionStatus::kInvalidInput:
      return "invalid input";
  }
  return "unknown";
}

void Prediction::Resize(std::size_t rows) {
  s.resize(rows);
  t.resize(rows);
  v.resize(rows);
  tau.resize(rows);
  p.resize(rows);
  I.resize(rows);
}

}  // namespace longhaul::prediction
