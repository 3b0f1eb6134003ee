#include "estimation/mhe_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "formats/errors.h"

namespace longhaul {
namespace {

constexpr double kDefaultArrivalWeight = 0.5;  // Table 6.2

// Shifts the window's variables by one sample: drops stage 0, appends the new input and the
// state F predicts from it.
void Shift(const MheWindow& window, const MeasurementLog& log, std::size_t new_last_input_row,
           MheVariables* z) {
  const int n = window.horizon();
  for (int k = 0; k < n; ++k) z->x[k] = z->x[k + 1];
  for (int k = 0; k + 1 < n; ++k) z->u[k] = z->u[k + 1];
  z->u[n - 1] = {log.Column("tau")[new_last_input_row], log.Column("theta")[new_last_input_row]};
  z->x[n] = window.StageTransition<double>(n - 1, z->x[n - 1], z->u[n - 1](0), z->u[n - 1](1),
                                           z->rho.data());
}

}  // namespace

bool EstimatedAndInitialAreValid(const std::vector<TruckParameter>& estimated,
                                 const ParameterVector& initial, std::string* why) {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  const int np = static_cast<int>(estimated.size());
  if (np < 1 || np > kMaxEstimated) return fail("estimate between 1 and 4 of m, C_roll, CdAf, W");
  if (initial.size() != 0 && (initial.size() != np || !initial.allFinite())) {
    return fail("one finite initial value per estimated parameter");
  }
  for (int j = 0; j < static_cast<int>(initial.size()); ++j) {
    if (estimated[j] == TruckParameter::kMass && !(initial(j) > 0.0)) {
      std::ostringstream text;
      text << initial(j);
      return fail("the initial mass (--init m) must be a positive number of kg, not " + text.str());
    }
  }
  return true;
}

bool MheOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!EstimatedAndInitialAreValid(estimated, initial, why)) return false;
  const int np = static_cast<int>(estimated.size());
  if (horizon < 1) return fail("the horizon must be at least 1");
  if (iterations < 1) return fail("--iterations must be at least 1");
  if (arrival_weight.size() != 0 && arrival_weight.size() != np) {
    return fail("one arrival weight per estimated parameter");
  }
  if (arrival_weight.size() != 0 &&
      ((arrival_weight.array() < 0.0).any() || !arrival_weight.allFinite())) {
    return fail("arrival weights must be finite and non-negative");
  }
  if (random_walk.size() != 0 &&
      (random_walk.size() != np || !random_walk.allFinite() || (random_walk.array() < 0.0).any())) {
    return fail("one finite, non-negative random-walk deviation per estimated parameter");
  }
  if (random_walk.size() != 0 && (random_walk.array() > 0.0).any() &&
      arrival != ArrivalMode::kUpdated) {
    return fail("a random walk of the parameters needs the updated arrival");
  }
  if (!window_solver_options.IsValid(why)) return false;
  return true;
}

TimeStatistics StepTimeStatistics(const MheResult& result) {
  std::vector<double> times;
  times.reserve(result.samples.size());
  for (const MheSample& sample : result.samples) times.push_back(sample.step_time_us);
  return SummarizeTimes(std::move(times));
}

ErrorStatistics ErrorAgainstTruth(const MheResult& result, int j, double truth) {
  ErrorStatistics statistics;
  if (result.samples.empty()) return statistics;
  statistics.final_error = result.samples.back().estimate(j) - truth;
  statistics.final_deviation = result.samples.back().deviation(j);
  const std::size_t from = 2 * result.samples.size() / 3;
  double sum = 0.0, sum_squares = 0.0;
  for (std::size_t i = from; i < result.samples.size(); ++i) {
    const double error = result.samples[i].estimate(j) - truth;
    sum += error;
    sum_squares += error * error;
  }
  const auto count = static_cast<double>(result.samples.size() - from);
  statistics.mean_error_last_third = sum / count;
  statistics.rms_error_last_third = std::sqrt(sum_squares / count);
  return statistics;
}

void SampleToPhysicalUnits(const std::vector<TruckParameter>& estimated, MheSample* sample) {
  sample->estimate = ToPhysicalUnits(estimated, sample->estimate);
  sample->deviation = ToPhysicalUnits(estimated, sample->deviation);
  sample->covariance = CovarianceToPhysicalUnits(estimated, sample->covariance);
}

ParameterVector ResolvedArrivalWeights(const MheOptions& options) {
  const int np = static_cast<int>(options.estimated.size());
  if (options.arrival_weight.size() == np) return options.arrival_weight;
  return ParameterVector::Constant(np, kDefaultArrivalWeight);
}

ParameterVector ResolvedInitial(const MheOptions& options, const models::TruckParams& truck) {
  const int np = static_cast<int>(options.estimated.size());
  if (options.initial.size() == np) return options.initial;
  ParameterVector values(np);
  for (int j = 0; j < np; ++j) values(j) = ParameterField(truck, options.estimated[j]);
  return values;
}

MheResult RunMhe(const MeasurementLog& data, const models::TruckParams& truck,
                 const MheOptions& options,
                 const std::function<void(std::size_t, std::size_t)>& progress) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const MeasurementLog log = ModelSamples(data);  // the model's sampling and φ_k (issue 21)
  const std::size_t n = static_cast<std::size_t>(options.horizon);
  if (log.rows() <= n) {
    throw InputError(log.source(), 0, 0,
                     "the log has " + std::to_string(log.rows()) +
                         " samples, fewer than one window of --horizon " +
                         std::to_string(options.horizon) + " + 1");
  }
  MheWindow window(truck, options.estimated, options.horizon, log.dt(), options.sigma);
  const ParameterVector weights = ResolvedArrivalWeights(options);
  // The window's units (problems/truck_parameters.h: m / kMassUnit) from here to the output.
  window.SetArrival(ArrivalCost::OnParameters(
      ToWindowUnits(options.estimated, ResolvedInitial(options, truck)), weights));
  window.SetMeasurements(log, 0);

  SqpOptions sqp_options;
  sqp_options.kkt = options.kkt;
  SqpSolver solver(options.horizon, window.num_parameters(), sqp_options);
  const std::unique_ptr<WindowSolver> backend =
      options.window_solver == WindowSolverKind::kSqp
          ? nullptr
          : MakeWindowSolver(options.window_solver, options.horizon, window.num_parameters(),
                             options.window_solver_options);
  MheVariables z = window.InitialGuess();
  ParameterVector last_good = z.rho;
  ParameterMatrix covariance;
  ArrivalCost next_arrival;
  // Q = Δt·σ_rw² per sample (estimation/arrival.h).
  const ParameterVector walk_variance =
      options.random_walk.size() == window.num_parameters()
          ? ParameterVector(ToWindowUnits(options.estimated, options.random_walk).cwiseAbs2() *
                            log.dt())
          : ParameterVector::Zero(window.num_parameters());

  MheResult result;
  const auto run_begin = std::chrono::steady_clock::now();
  const std::size_t windows = log.rows() - n;
  result.samples.reserve(windows);
  const auto& t = log.Column("t");
  for (std::size_t start = 0; start < windows; ++start) {
    if (start > 0) {
      window.SetMeasurements(log, start);
      Shift(window, log, start + n - 1, &z);
    }
    const auto begin = std::chrono::steady_clock::now();
    const SolverSummary summary = backend ? backend->Solve(window, &z)
                                  : options.converge
                                      ? solver.Solve(window, &z)
                                      : solver.Iterate(window, &z, options.iterations);
    MheSample sample;
    sample.t = t[start + n];
    sample.status = summary.status;
    sample.deviation = ParameterVector::Constant(window.num_parameters(),
                                                 std::numeric_limits<double>::quiet_NaN());
    sample.covariance = ParameterMatrix::Constant(window.num_parameters(), window.num_parameters(),
                                                  std::numeric_limits<double>::quiet_NaN());
    if (summary.usable()) {
      last_good = z.rho;
      if (solver.Covariance(window, z, &covariance) == KktStatus::kOk) {
        sample.deviation = covariance.diagonal().cwiseSqrt();
        sample.covariance = covariance;
      }
    } else {
      ++result.failed_steps;
      if (result.first_failure.empty()) {
        result.first_failure = "t = " + std::to_string(sample.t) + " s: " + summary.message;
      }
      z = window.InitialGuess();  // restart the next window from the data ...
      z.rho = last_good;          // ... and the last good estimate
    }
    // The arrival of the next window.
    if (options.arrival == ArrivalMode::kFixed) {
      window.SetArrival(ArrivalCost::OnParameters(last_good, weights));
    } else if (summary.usable() && UpdatedArrival(window, z, &next_arrival)) {
      AddParameterRandomWalk(walk_variance, &next_arrival);
      window.SetArrival(next_arrival);
    } else {
      // Keep what is known of the parameters; the state part would be stale one sample later.
      ++result.failed_arrival;
      ArrivalCost marginal = ParameterMarginal(window.arrival(), last_good);
      AddParameterRandomWalk(walk_variance, &marginal);
      window.SetArrival(marginal);
    }
    sample.step_time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
    sample.estimate = last_good;
    SampleToPhysicalUnits(options.estimated, &sample);
    result.samples.push_back(sample);
    if (progress && (start % 1000 == 0 || start + 1 == windows)) progress(start + 1, windows);
  }
  result.total_time_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - run_begin)
          .count();
  return result;
}

}  // namespace longhaul
