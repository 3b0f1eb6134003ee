// Predictions against a reference drive; see drive_comparison.h.
#include "prediction/drive_comparison.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "prediction/fast_integrator.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"

namespace longhaul::prediction {
namespace {

// Runs one prediction from s0 into `out`; false if the plan or the integration failed.
bool PredictFrom(const Road& road, const ClosedLoop& loop, const ReferenceDrive& drive, double s0,
                 double horizon, double ds, IntegratorKind integrator, RoadPlan* plan,
                 Prediction* out) {
  if (BuildRoadPlan(road, {s0, horizon, ds}, plan) != RoadPlanStatus::kOk) return false;
  InitialState start;
  start.v = drive.SpeedAt(s0);
  double power = drive.PowerAt(s0);
  if (integrator == IntegratorKind::kThesisSmooth) {
    // (5.9) wants the power before saturation: invert (4.17).
    power = models::SmoothSaturationInverse(power, loop.driver.pmax, loop.driver.smoothness);
  }
  start.I = IntegratorFromPower(loop, power, plan->vlim.front() - start.v);
  if (integrator == IntegratorKind::kThesis) {
    PredictThesisForm(*plan, loop, start, out);
  } else if (integrator == IntegratorKind::kThesisSmooth) {
    ThesisIntegratorOptions options;
    options.saturation = models::Saturation::kSmooth;
    PredictThesisForm(*plan, loop, start, out, options);
  } else {
    FastIntegrator().Predict(*plan, loop, start, out);
  }
  return out->summary.ok();
}

}  // namespace

ReferenceDrive ReferenceDrive::FromLog(const MeasurementLog& log) {
  const std::vector<double>& s = log.Column("s_true");
  const std::vector<double>& t = log.Column("t");
  const std::vector<double>& v = log.Column("v_true");
  const std::vector<double>& tau = log.Column("tau_true");
  const std::vector<double>& p = log.Column("p_true");
  ReferenceDrive drive;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (!drive.s_.empty() && !(s[k] > drive.s_.back())) continue;
    drive.s_.push_back(s[k]);
    drive.t_.push_back(t[k]);
    drive.v_.push_back(v[k]);
    drive.tau_.push_back(tau[k]);
    drive.p_.push_back(p[k]);
  }
  return drive;
}

double InterpolateAlong(const std::vector<double>& s, const std::vector<double>& y, double at) {
  if (at <= s.front()) return y.front();
  if (at >= s.back()) return y.back();
  const std::size_t k =
      static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), at) - s.begin());
  const double w = (at - s[k - 1]) / (s[k] - s[k - 1]);
  return y[k - 1] + (y[k] - y[k - 1]) * w;
}

double ReferenceDrive::At(const std::vector<double>& y, double s) const {
  return InterpolateAlong(s_, y, s);
}

TrackingErrors CompareWithDrive(const Road& road, const ClosedLoop& loop,
                                const ReferenceDrive& drive, const std::vector<double>& starts,
                                double horizon, double ds, IntegratorKind integrator) {
  TrackingErrors errors;
  errors.horizon = horizon;
  double sum_v = 0, sum_tau = 0, sum_final = 0, sum_constant = 0, sum_limit = 0;
  std::size_t points = 0;
  RoadPlan plan;
  Prediction out;
  for (double s0 : starts) {
    if (!PredictFrom(road, loop, drive, s0, horizon, ds, integrator, &plan, &out)) {
      ++errors.failed;
      continue;
    }
    ++errors.starts;
    for (std::size_t i = 0; i < out.rows(); ++i) {
      const double v = drive.SpeedAt(out.s[i]);
      sum_v += (out.v[i] - v) * (out.v[i] - v);
      const double tau = drive.TorqueAt(out.s[i]);
      sum_tau += (out.tau[i] - tau) * (out.tau[i] - tau);
      sum_constant += (out.v.front() - v) * (out.v.front() - v);
      sum_limit += (plan.vlim[i] - v) * (plan.vlim[i] - v);
      ++points;
    }
    const double final_error = out.v.back() - drive.SpeedAt(out.s.back());
    sum_final += final_error * final_error;
  }
  if (points > 0) {
    const double n = static_cast<double>(points);
    errors.v_rmse = std::sqrt(sum_v / n);
    errors.tau_rmse = std::sqrt(sum_tau / n);
    errors.constant_v_rmse = std::sqrt(sum_constant / n);
    errors.limit_v_rmse = std::sqrt(sum_limit / n);
    errors.v_final_rmse = std::sqrt(sum_final / errors.starts);
  }
  return errors;
}

DrivePrediction PredictAlongDrive(const Road& road, const ClosedLoop& loop,
                                  const ReferenceDrive& drive, double s0, double horizon, double ds,
                                  IntegratorKind integrator) {
  DrivePrediction result;
  RoadPlan plan;
  PredictFrom(road, loop, drive, s0, horizon, ds, integrator, &plan, &result.predicted);
  for (double s : result.predicted.s) {
    result.drive_v.push_back(drive.SpeedAt(s));
    result.drive_tau.push_back(drive.TorqueAt(s));
    result.drive_p.push_back(drive.PowerAt(s));
  }
  return result;
}

DriveFit FitDriverToDrive(const Road& road, const ClosedLoop& initial, const ReferenceDrive& drive,
                          const std::vector<double>& starts, double horizon) {
  // x = (log K_p, log K_i, p_max / 1e5 W); a failed prediction costs as much as an error of
  // 30 m/s everywhere, so the simplex turns away from gains that stall the truck.
  using Point = std::array<double, 3>;
  constexpr double kPowerScale = 1e5;
  constexpr double kFitStep = 10.0;  // [m] grid of the fit's predictions (fast integrator)
  ClosedLoop loop = initial;
  loop.model = models::DriverModel::kModel1;
  int evaluations = 0;
  auto cost = [&](const Point& x) {
    ++evaluations;
    loop.driver.Kp = std::exp(x[0]);
    loop.driver.Ki = std::exp(x[1]);
    loop.driver.pmax = std::clamp(x[2], 0.5, 10.0) * kPowerScale;
    const TrackingErrors e =
        CompareWithDrive(road, loop, drive, starts, horizon, kFitStep, IntegratorKind::kFast);
    const double failed = static_cast<double>(e.failed) / std::max<std::size_t>(starts.size(), 1);
    return e.v_rmse * e.v_rmse * (1.0 - failed) + 900.0 * failed;
  };
  // Nelder–Mead with the usual coefficients (reflection 1, expansion 2, contraction ½, shrink ½).
  std::array<Point, 4> simplex;
  simplex[0] = {std::log(initial.driver.Kp), std::log(initial.driver.Ki),
                initial.driver.pmax / kPowerScale};
  for (int k = 1; k < 4; ++k) {
    simplex[k] = simplex[0];
    simplex[k][k - 1] += k == 3 ? 0.5 : 0.7;
  }
  std::array<double, 4> values;
  for (int k = 0; k < 4; ++k) values[k] = cost(simplex[k]);
  constexpr int kMaxEvaluations = 400;
  constexpr double kRelativeTolerance = 1e-6;
  while (evaluations < kMaxEvaluations) {
    std::array<int, 4> order = {0, 1, 2, 3};
    std::sort(order.begin(), order.end(), [&](int a, int b) { return values[a] < values[b]; });
    const int best = order[0], worst = order[3], second = order[2];
    if (values[worst] - values[best] <= kRelativeTolerance * (values[best] + 1e-12)) break;
    Point centroid = {0, 0, 0};
    for (int k : {order[0], order[1], order[2]}) {
      for (int d = 0; d < 3; ++d) centroid[d] += simplex[k][d] / 3.0;
    }
    auto along = [&](double factor) {
      Point p;
      for (int d = 0; d < 3; ++d) p[d] = centroid[d] + factor * (simplex[worst][d] - centroid[d]);
      return p;
    };
    const Point reflected = along(-1.0);
    const double f_reflected = cost(reflected);
    if (f_reflected < values[best]) {
      const Point expanded = along(-2.0);
      const double f_expanded = cost(expanded);
      if (f_expanded < f_reflected) {
        simplex[worst] = expanded;
        values[worst] = f_expanded;
      } else {
        simplex[worst] = reflected;
        values[worst] = f_reflected;
      }
    } else if (f_reflected < values[second]) {
      simplex[worst] = reflected;
      values[worst] = f_reflected;
    } else {
      const Point contracted = along(f_reflected < values[worst] ? -0.5 : 0.5);
      const double f_contracted = cost(contracted);
      if (f_contracted < std::min(f_reflected, values[worst])) {
        simplex[worst] = contracted;
        values[worst] = f_contracted;
      } else {
        for (int k : {order[1], order[2], order[3]}) {
          for (int d = 0; d < 3; ++d)
            simplex[k][d] = simplex[best][d] + 0.5 * (simplex[k][d] - simplex[best][d]);
          values[k] = cost(simplex[k]);
        }
      }
    }
  }
  const int best =
      static_cast<int>(std::min_element(values.begin(), values.end()) - values.begin());
  DriveFit fit;
  fit.driver = initial.driver;
  fit.driver.Kp = std::exp(simplex[best][0]);
  fit.driver.Ki = std::exp(simplex[best][1]);
  fit.driver.pmax = std::clamp(simplex[best][2], 0.5, 10.0) * kPowerScale;
  fit.v_rmse = std::sqrt(values[best]);
  fit.evaluations = evaluations;
  return fit;
}

}  // namespace longhaul::prediction
