// The batch MAP (full-information) estimate and the names of the estimator methods (see
// estimation/baseline_estimators.h).
#include <chrono>
#include <limits>
#include <memory>

#include "estimation/baseline_estimators.h"
#include "estimation/sqp.h"
#include "formats/errors.h"

namespace longhaul {

const char* EstimatorMethodName(EstimatorMethod method) {
  switch (method) {
    case EstimatorMethod::kMhe:
      return "mhe";
    case EstimatorMethod::kEkf:
      return "ekf";
    case EstimatorMethod::kUkf:
      return "ukf";
    case EstimatorMethod::kRls:
      return "rls";
    case EstimatorMethod::kBatch:
      break;
  }
  return "batch";
}

EstimatorMethod ParseEstimatorMethod(const std::string& name) {
  for (EstimatorMethod m : {EstimatorMethod::kMhe, EstimatorMethod::kEkf, EstimatorMethod::kUkf,
                            EstimatorMethod::kRls, EstimatorMethod::kBatch}) {
    if (name == EstimatorMethodName(m)) return m;
  }
  throw OptionError("unknown estimator method '" + name + "' (allowed: mhe, ekf, ukf, rls, batch)");
}

bool BatchOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!EstimatedAndInitialAreValid(estimated, initial, why)) return false;
  const int np = static_cast<int>(estimated.size());
  if (arrival_weight.size() != 0 &&
      (arrival_weight.size() != np || !(arrival_weight.array() >= 0.0).all() ||
       !arrival_weight.allFinite())) {
    return fail("arrival weights must be finite and non-negative");
  }
  return solver_options.IsValid(why);
}

MheResult RunBatch(const MeasurementLog& data, const models::TruckParams& truck,
                   const BatchOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const MeasurementLog log = ModelSamples(data);  // the model's sampling and φ_k (issue 21)
  if (log.rows() < 2) {
    throw InputError(log.source(), 0, 0,
                     "the log has " + std::to_string(log.rows()) + " samples; batch needs 2");
  }
  const int np = static_cast<int>(options.estimated.size());
  const int horizon = static_cast<int>(log.rows()) - 1;
  MheOptions resolve;
  resolve.estimated = options.estimated;
  resolve.initial = options.initial;
  resolve.arrival_weight = options.arrival_weight;
  const auto begin = std::chrono::steady_clock::now();
  MheWindow window(truck, options.estimated, horizon, log.dt(), options.sigma);
  window.SetMeasurements(log, 0);
  // In the window's units (m / kMassUnit) until the sample is converted below.
  window.SetArrival(
      ArrivalCost::OnParameters(ToWindowUnits(options.estimated, ResolvedInitial(resolve, truck)),
                                ResolvedArrivalWeights(resolve)));
  SqpOptions sqp = options.solver_options.sqp;
  SqpSolver solver(horizon, np, sqp);
  MheVariables z = window.InitialGuess();
  SolverSummary summary;
  if (options.solver == WindowSolverKind::kSqp) {
    summary = solver.Solve(window, &z);
  } else {
    const std::unique_ptr<WindowSolver> backend =
        MakeWindowSolver(options.solver, horizon, np, options.solver_options);
    summary = backend->Solve(window, &z);
  }
  MheSample sample;
  sample.status = summary.status;
  sample.estimate = z.rho;
  sample.deviation = ParameterVector::Constant(np, std::numeric_limits<double>::quiet_NaN());
  sample.covariance = ParameterMatrix::Constant(np, np, std::numeric_limits<double>::quiet_NaN());
  MheResult result;
  ParameterMatrix covariance;
  if (summary.usable()) {
    if (solver.Covariance(window, z, &covariance) == KktStatus::kOk) {
      sample.covariance = covariance;
      sample.deviation = covariance.diagonal().cwiseSqrt();
    }
  } else {
    result.failed_steps = 1;
    result.first_failure = summary.BriefReport() + ": " + summary.message;
    sample.estimate = ToWindowUnits(options.estimated, ResolvedInitial(resolve, truck));
  }
  SampleToPhysicalUnits(options.estimated, &sample);
  result.total_time_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
  // One sample per row k ≥ 1, all the same estimate; each with the solve's time per sample
  // (the cost of the estimate amortized over the log).
  const auto& t = log.Column("t");
  sample.step_time_us = result.total_time_us / static_cast<double>(horizon);
  result.samples.assign(log.rows() - 1, sample);
  for (std::size_t k = 1; k < log.rows(); ++k) result.samples[k - 1].t = t[k];
  return result;
}

void EstimatorConfig::SetCommon(const std::vector<TruckParameter>& estimated,
                                const ParameterVector& initial, const ParameterVector& weight,
                                const NoiseDeviations& sigma) {
  mhe.estimated = kalman.estimated = rls.estimated = batch.estimated = estimated;
  mhe.initial = kalman.initial = rls.initial = batch.initial = initial;
  mhe.arrival_weight = kalman.prior_weight = rls.prior_weight = batch.arrival_weight = weight;
  mhe.sigma = kalman.sigma = rls.sigma = batch.sigma = sigma;
}

MheResult RunEstimator(const EstimatorConfig& config, const MeasurementLog& log,
                       const models::TruckParams& truck) {
  switch (config.method) {
    case EstimatorMethod::kMhe:
      return RunMhe(log, truck, config.mhe);
    case EstimatorMethod::kEkf:
      return RunEkf(log, truck, config.kalman);
    case EstimatorMethod::kUkf:
      return RunUkf(log, truck, config.kalman);
    case EstimatorMethod::kRls:
      return RunRls(log, truck, config.rls);
    case EstimatorMethod::kBatch:
      break;
  }
  return RunBatch(log, truck, config.batch);
}

}  // namespace longhaul
