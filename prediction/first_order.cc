// The first-order propagation of Section 5.4.2; uncertainty.h states (5.10)–(5.18) and the
// structure of A_i that the covariance update uses.
#include <ceres/jet.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "models/closed_loop.h"
#include "models/integrators.h"
#include "prediction/number_text.h"
#include "prediction/uncertainty.h"

namespace longhaul::prediction {
namespace {

// Derivatives with respect to the augmented state (5.11) and the slope: (v, I, C_roll, CdAf, W, θ).
using Jet = ceres::Jet<double, 6>;
using Covariance = Eigen::Matrix<double, 5, 5>;
using Gradient = Eigen::Matrix<double, 5, 1>;
constexpr int kSlope = 5;

using internal::NumberText;

const FirstOrderResult& Fail(FirstOrderResult* result, UncertaintyStatus status,
                             std::string message) {
  result->status = status;
  result->message = std::move(message);
  return *result;
}

Gradient StateGradient(const Jet& x) { return x.v.head<5>(); }

}  // namespace

FirstOrderResult PropagateFirstOrder(const RoadPlan& plan, const ClosedLoop& loop,
                                     const InitialState& initial,
                                     const UncertaintyDeviations& deviations,
                                     const FirstOrderOptions& options) {
  FirstOrderResult result;
  PropagateFirstOrder(plan, loop, initial, deviations, options, &result);
  return result;
}

const FirstOrderResult& PropagateFirstOrder(const RoadPlan& plan, const ClosedLoop& loop,
                                            const InitialState& initial,
                                            const UncertaintyDeviations& deviations,
                                            const FirstOrderOptions& options,
                                            FirstOrderResult* out) {
  const auto start_time = std::chrono::steady_clock::now();
  FirstOrderResult& result = *out;
  result.status = UncertaintyStatus::kSuccess;
  result.message.clear();
  result.seconds = 0.0;
  std::string why;
  if (!options.IsValid(&why) || !deviations.IsValid(&why) || !loop.IsValid(&why)) {
    return Fail(out, UncertaintyStatus::kInvalidInput, why);
  }
  if (loop.model != models::DriverModel::kModel2) {
    return Fail(out, UncertaintyStatus::kInvalidInput,
                "the first-order propagation is for closed loop #2 (5.6) with the smooth "
                "saturation (4.17), as Section 5.4.2; use driver 2 or the Monte Carlo");
  }
  if (plan.s.empty()) {
    return Fail(out, UncertaintyStatus::kInvalidInput, "the road plan is empty");
  }
  if (!std::isfinite(initial.v) || !std::isfinite(initial.I) || !std::isfinite(initial.t)) {
    return Fail(out, UncertaintyStatus::kNonFinite, "the initial state is not finite");
  }
  if (!(initial.v >= options.speed_floor)) {
    return Fail(out, UncertaintyStatus::kSpeedBelowFloor,
                "the initial speed " + NumberText(initial.v) + " m/s is below the speed floor " +
                    NumberText(options.speed_floor) + " m/s");
  }

  const std::size_t n = plan.steps();
  const std::size_t rows = n + 1;
  Prediction& nominal = result.nominal;
  nominal.Resize(rows);
  nominal.summary = PredictionSummary{};
  UncertaintyBands& bands = result.bands;
  bands.s = plan.s;
  bands.v_std.resize(rows);
  bands.tau_std.resize(rows);

  // The parameters as states 2..4 of (5.11); the rest of the truck and the driver are constants.
  models::BasicTruckParams<Jet> truck = loop.truck.Cast<Jet>();
  truck.C_roll = Jet(loop.truck.C_roll, 2);
  truck.CdAf = Jet(loop.truck.CdAf, 3);
  truck.W = Jet(loop.truck.W, 4);
  const models::BasicDriverParams<Jet> driver = loop.driver.Cast<Jet>();
  constexpr models::DriverModel kModel = models::DriverModel::kModel2;
  constexpr models::Saturation kSmooth = models::Saturation::kSmooth;

  Covariance P = Covariance::Zero();
  P(0, 0) = deviations.v * deviations.v;
  const double sigma_I = deviations.IntegratorDeviation(loop);
  P(1, 1) = sigma_I * sigma_I;
  P(2, 2) = deviations.C_roll * deviations.C_roll;
  P(3, 3) = deviations.CdAf * deviations.CdAf;
  P(4, 4) = deviations.W * deviations.W;
  const double theta_variance = deviations.theta * deviations.theta;

  double v = initial.v, I = initial.I, t = initial.t;
  nominal.s[0] = plan.s[0];
  nominal.v[0] = v;
  nominal.I[0] = I;
  nominal.t[0] = t;
  bands.v_std[0] = deviations.v;
  for (std::size_t i = 0; i <= n; ++i) {
    const Jet v_jet(v, 0);
    const Jet I_jet(I, 1);
    const Jet v_limit(plan.vlim[i]);
    // p_sat_i as a function of x̃_i (5.15): row 0's torque, and every next row's power; from the
    // right-hand side's own evaluation of the driver (or, at the last row, on its own).
    models::DriverOutput<Jet> drive;
    models::SpaceLoopState<Jet> next;
    if (i < n) {
      const Jet theta(plan.theta[i], kSlope);
      // (5.10) with (5.12): one Euler step of the model's right-hand side.
      next = models::EulerStep(
          [&](double, const models::SpaceLoopState<Jet>& y) {
            return models::ClosedLoopSpaceDynamics(truck, driver, kModel, kSmooth, y, v_limit,
                                                   theta, &drive);
          },
          models::SpaceLoopState<Jet>(v_jet, I_jet, Jet(t)), plan.ds);
    } else {
      drive = models::EvaluateDriver(driver, kModel, kSmooth, Jet(v_limit - v_jet), I_jet);
    }
    if (i == 0) {
      const Jet tau = models::TorqueFromPower(truck, v_jet, drive.saturated_power);
      nominal.p[0] = drive.saturated_power.a;
      nominal.tau[0] = tau.a;
      const Gradient g = StateGradient(tau);
      bands.tau_std[0] = std::sqrt(g.dot(P * g));
    }
    if (i == n) break;
    // Function 1, line 22: τ_{i+1} = p_sat_i r_wheel / v_{i+1}, through the step.
    const Jet tau = models::TorqueFromPower(truck, next(0), drive.saturated_power);

    // (5.13): the two rows of A_i that are not the identity, and B_i.
    Eigen::Matrix<double, 2, 5> A;
    A.row(0) = StateGradient(next(0)).transpose();
    A.row(1) = StateGradient(next(1)).transpose();
    const Eigen::Vector2d B(next(0).v[kSlope], next(1).v[kSlope]);
    // (5.18) with ε = (x̃_i, θ_i), before P moves on.
    const Gradient g = StateGradient(tau);
    const double h = tau.v[kSlope];
    const double tau_variance = g.dot(P * g) + h * h * theta_variance;
    // (5.14): P ← A P Aᵀ + B σ_θ² Bᵀ, using the identity rows of A.
    const Eigen::Matrix<double, 2, 5> M = A * P;
    const Eigen::Matrix2d top_left = M * A.transpose() + theta_variance * B * B.transpose();
    P.block<2, 2>(0, 0) = top_left;
    P.block<2, 3>(0, 2) = M.block<2, 3>(0, 2);
    P.block<3, 2>(2, 0) = M.block<2, 3>(0, 2).transpose();

    v = next(0).a;
    I = next(1).a;
    t = next(2).a;
    if (!std::isfinite(v) || !std::isfinite(I) || !P.allFinite()) {
      nominal.Resize(i + 1);
      return Fail(out, UncertaintyStatus::kNonFinite,
                  "the state became non-finite at s = " + NumberText(plan.s[i + 1]) + " m");
    }
    if (!(v >= options.speed_floor)) {
      nominal.Resize(i + 1);
      return Fail(out, UncertaintyStatus::kSpeedBelowFloor,
                  "the nominal speed fell to " + NumberText(v) + " m/s, below the floor " +
                      NumberText(options.speed_floor) +
                      " m/s, at s = " + NumberText(plan.s[i + 1]) + " m");
    }
    nominal.s[i + 1] = plan.s[i + 1];
    nominal.v[i + 1] = v;
    nominal.I[i + 1] = I;
    nominal.t[i + 1] = t;
    nominal.p[i + 1] = drive.saturated_power.a;
    nominal.tau[i + 1] = tau.a;
    bands.v_std[i + 1] = std::sqrt(P(0, 0));
    bands.tau_std[i + 1] = std::sqrt(tau_variance);
  }
  nominal.summary.steps = n;
  nominal.summary.evaluations = n;
  bands.v_mean = nominal.v;
  bands.tau_mean = nominal.tau;
  result.final_covariance = P;
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace longhaul::prediction
