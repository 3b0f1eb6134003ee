#include "estimation/driver_mhe.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "estimation/marginalize.h"
#include "formats/errors.h"

namespace longhaul {
namespace {

using Clock = std::chrono::steady_clock;
double MicrosecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
}

bool Finite(const DriverMheVariables& z) {
  for (const auto& x : z.x) {
    if (!x.allFinite()) return false;
  }
  for (const auto& u : z.u) {
    if (!u.allFinite()) return false;
  }
  return z.rho.allFinite();
}

}  // namespace

bool DriverSqpSolver::ComputeStep(const DriverMheWindow& window, const DriverMheVariables& z,
                                  SolverSummary* summary, double* cost) {
  if (qp_.horizon != window.horizon() || qp_.state_size != window.state_size()) {
    qp_ = window.MakeQp();
  }
  const auto linearize_start = Clock::now();
  const double objective = options_.reference_path ? window.LinearizeGeneric(z, &qp_)
                                                   : window.Linearize(z, &qp_, &saturation_memo_);
  if (cost != nullptr) *cost = objective;
  const auto kkt_start = Clock::now();
  summary->linearize_us +=
      std::chrono::duration<double, std::micro>(kkt_start - linearize_start).count();
  const KktStatus status = options_.reference_path ? reference_riccati_.SolveDynamic(qp_, &step_)
                                                   : riccati_.Solve(qp_, &step_);
  summary->kkt_us += MicrosecondsSince(kkt_start);
  if (status == KktStatus::kOk) return true;
  summary->status =
      status == KktStatus::kSingular ? SolverStatus::kSingularKkt : SolverStatus::kNonFinite;
  summary->message =
      std::string("the driver window's Riccati recursion failed: ") + KktStatusName(status);
  return false;
}

double DriverSqpSolver::ScaledStepNorm(const DriverMheWindow& window) const {
  const Eigen::Vector3d inverse_state_sigma = window.state_sigma().cwiseInverse();
  const Eigen::Vector2d inverse_input_sigma = window.input_sigma().cwiseInverse();
  double norm = step_.dxi[0].tail(window.num_parameters()).lpNorm<Eigen::Infinity>();
  for (int k = 0; k <= window.horizon(); ++k) {
    norm = std::max(
        norm, step_.dxi[k].head<3>().cwiseProduct(inverse_state_sigma).lpNorm<Eigen::Infinity>());
    if (k < window.horizon()) {
      norm = std::max(
          norm,
          Eigen::Vector2d(step_.du[k]).cwiseProduct(inverse_input_sigma).lpNorm<Eigen::Infinity>());
    }
  }
  return norm;
}

void DriverSqpSolver::ApplyStep(const DriverMheWindow& window, double gamma,
                                const DriverMheVariables& from, bool resimulate,
                                DriverMheVariables* to) const {
  const int np = window.num_parameters();
  if (to->x.size() != from.x.size() || to->u.size() != from.u.size()) *to = from;
  for (int k = 0; k <= window.horizon(); ++k) {
    to->x[k] = from.x[k] + gamma * step_.dxi[k].head<3>();
  }
  for (int k = 0; k < window.horizon(); ++k) {
    to->u[k] = from.u[k] + gamma * Eigen::Vector2d(step_.du[k]);
  }
  to->rho = from.rho + gamma * step_.dxi[0].tail(np);
  if (resimulate) window.Simulate(to);
}

SolverSummary DriverSqpSolver::Iterate(const DriverMheWindow& window, DriverMheVariables* z,
                                       int steps) {
  const auto start = Clock::now();
  SolverSummary summary;
  summary.solver = "rti";
  summary.backend.name = "riccati";
  summary.status = SolverStatus::kMaxIterations;
  // J at the start comes with the first linearization (the residuals are evaluated there).
  if (steps < 1) summary.initial_cost = window.Objective(*z);
  for (int i = 0; i < steps; ++i) {
    double cost = 0.0;
    const bool solved = ComputeStep(window, *z, &summary, &cost);
    if (i == 0) summary.initial_cost = cost;
    if (!solved) break;
    ApplyStep(window, 1.0, *z, false, &trial_);
    if (!Finite(trial_)) {
      summary.status = SolverStatus::kNonFinite;
      summary.message = "the Gauss-Newton step made the driver window non-finite";
      break;
    }
    std::swap(*z, trial_);
    ++summary.iterations;
    summary.last_step = ScaledStepNorm(window);
    if (summary.last_step <= options_.step_tolerance) {
      summary.status = SolverStatus::kConverged;
      break;
    }
  }
  // J and the largest defect at the end in one pass over the stages.
  if (options_.reference_path) {
    summary.final_cost = window.Objective(*z);
    summary.max_defect = window.MaxDefect(*z);
  } else {
    window.ObjectiveAndMaxDefect(*z, &summary.final_cost, &summary.max_defect, &saturation_memo_);
  }
  summary.time_us = MicrosecondsSince(start);
  return summary;
}

SolverSummary DriverSqpSolver::Solve(const DriverMheWindow& window, DriverMheVariables* z) {
  const auto start = Clock::now();
  SolverSummary summary;
  summary.solver = "sqp";
  summary.backend.name = "riccati";
  window.Simulate(z);
  double cost = window.Objective(*z);
  summary.initial_cost = cost;
  summary.status = SolverStatus::kMaxIterations;
  if (!std::isfinite(cost)) {
    summary.status = SolverStatus::kNonFinite;
    summary.message = "the driver window's objective is not finite at the start";
  }
  for (int i = 0; i < options_.max_iterations && std::isfinite(cost); ++i) {
    if (!ComputeStep(window, *z, &summary, nullptr)) break;
    summary.last_step = ScaledStepNorm(window);
    // The directional derivative of ½J along the step (the states follow the linearized
    // dynamics, which is exact to first order for the re-simulated iterates).
    double derivative = qp_.terminal_gradient.dot(step_.dxi[window.horizon()]);
    for (int k = 0; k < window.horizon(); ++k) {
      StageVector w(qp_.state_size + qp_.input_size);
      w << step_.dxi[k], step_.du[k];
      derivative += qp_.gradient[k].dot(w);
    }
    if (summary.last_step <= options_.step_tolerance) {
      summary.status = SolverStatus::kConverged;
      break;
    }
    double gamma = 1.0;
    bool accepted = false;
    for (int b = 0; b <= options_.max_backtracks; ++b, gamma *= options_.backtracking_factor) {
      ApplyStep(window, gamma, *z, true, &trial_);
      const double trial_cost = Finite(trial_) ? window.Objective(trial_) : NAN;
      if (std::isfinite(trial_cost) &&
          0.5 * trial_cost <= 0.5 * cost + options_.armijo * gamma * std::min(derivative, 0.0)) {
        std::swap(*z, trial_);
        cost = trial_cost;
        accepted = true;
        break;
      }
    }
    ++summary.iterations;
    if (!accepted) {
      // At a minimum the cost cannot decrease measurably: that is success.
      if (std::abs(derivative) <= 1e-12 * std::max(1.0, cost)) {
        summary.status = SolverStatus::kConverged;
      } else {
        summary.status = SolverStatus::kLineSearchFailed;
        summary.message = "no step length decreased the driver window's objective";
      }
      break;
    }
  }
  summary.final_cost = window.Objective(*z);
  summary.max_defect = window.MaxDefect(*z);
  summary.time_us = MicrosecondsSince(start);
  return summary;
}

KktStatus DriverSqpSolver::Covariance(const DriverMheWindow& window, const DriverMheVariables& z,
                                      ParameterMatrix* covariance) {
  if (qp_.horizon != window.horizon() || qp_.state_size != window.state_size()) {
    qp_ = window.MakeQp();
  }
  KktStatus status;
  if (options_.reference_path) {
    window.LinearizeGeneric(z, &qp_);
    status = reference_riccati_.SolveDynamic(qp_, &step_);
  } else {
    window.Linearize(z, &qp_, &saturation_memo_);
    status = riccati_.Solve(qp_, &step_);
  }
  if (status != KktStatus::kOk) return status;
  const int np = window.num_parameters();
  const int nx = window.state_size();
  const Eigen::LLT<StageStateMatrix> llt(options_.reference_path
                                             ? reference_riccati_.initial_information()
                                             : riccati_.initial_information());
  if (llt.info() != Eigen::Success) return KktStatus::kSingular;
  const StageStateMatrix inverse = llt.solve(StageStateMatrix::Identity(nx, nx));
  const ParameterVector scale = window.Physical(ParameterVector::Ones(np));
  *covariance = scale.asDiagonal() * inverse.bottomRightCorner(np, np) * scale.asDiagonal();
  return covariance->allFinite() ? KktStatus::kOk : KktStatus::kNonFinite;
}

DriverArrival FixedDriverArrival(const DriverMheWindow& window, const DriverMheVariables& z,
                                 const ParameterVector& parameter_information) {
  const int nx = window.state_size();
  DriverArrival arrival;
  arrival.mean = StageStateVector(nx);
  arrival.mean << z.x[1], z.rho;
  arrival.information = StageStateMatrix::Zero(nx, nx);
  const Eigen::Vector3d sigma = window.state_sigma();
  for (int i = 0; i < 3; ++i) arrival.information(i, i) = 1.0 / (sigma(i) * sigma(i));
  arrival.information.bottomRightCorner(window.num_parameters(), window.num_parameters()) =
      parameter_information.asDiagonal();
  return arrival;
}

bool UpdatedDriverArrival(const DriverMheWindow& window, const DriverMheVariables& z,
                          const ParameterVector& drift, DriverArrival* next) {
  using Jet = ceres::Jet<double, kMaxStageVariables>;
  const int np = window.num_parameters();
  const int nx = window.state_size();
  const int nw = nx + DriverMheWindow::kInputs;
  Eigen::Matrix<Jet, 3, 1> x;
  for (int i = 0; i < 3; ++i) x(i) = Jet(z.x[0](i), i);
  Jet rho[kMaxEstimated];
  for (int j = 0; j < np; ++j) rho[j] = Jet(z.rho(j), 3 + j);
  const Jet v_ref(z.u[0](0), nx), theta(z.u[0](1), nx + 1);
  Jet r[DriverMheWindow::kStageResiduals];
  window.StageResiduals<Jet>(0, x, v_ref, theta, rho, r);
  const Eigen::Matrix<Jet, 3, 1> x1 = window.Transition<Jet>(x, v_ref, theta, rho);

  StageMatrix J = StageMatrix::Zero(DriverMheWindow::kStageResiduals, nw);
  StageVector residual(DriverMheWindow::kStageResiduals);
  for (int i = 0; i < DriverMheWindow::kStageResiduals; ++i) {
    residual(i) = r[i].a;
    for (int c = 0; c < nw; ++c) J(i, c) = r[i].v(c);
  }
  using MapMatrix =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStageState, kMaxStageVariables>;
  MapMatrix M = MapMatrix::Zero(nx, nw);
  StageStateVector f_bar(nx);
  for (int i = 0; i < 3; ++i) {
    for (int c = 0; c < nw; ++c) M(i, c) = x1(i).v(c);
    f_bar(i) = x1(i).a;
  }
  for (int j = 0; j < np; ++j) {
    M(3 + j, 3 + j) = 1.0;
    f_bar(3 + j) = z.rho(j);
  }
  StageVector w_bar(nw);
  w_bar << z.x[0], z.rho, z.u[0];

  // C(w) = wᵀHw − 2hᵀw + const.
  const DriverArrival& arrival = window.arrival();
  StageMatrix H = J.transpose() * J;
  StageVector h = H * w_bar - J.transpose() * residual;
  H.topLeftCorner(nx, nx) += arrival.information;
  h.head(nx) += arrival.information * arrival.mean;
  StageStateVector process_noise = StageStateVector::Zero(nx);
  for (int j = 0; j < np && j < drift.size(); ++j) process_noise(3 + j) = drift(j) * drift(j);
  return MarginalizeStageZero(H, h, M, f_bar, w_bar, process_noise, &next->information,
                              &next->mean);
}

TimeStatistics DriverMheResult::StepTimes() const {
  std::vector<double> times;
  for (const DriverMheSample& sample : samples) {
    if (!sample.skipped) times.push_back(sample.step_time_us);
  }
  return SummarizeTimes(std::move(times));
}

std::array<const char*, DriverMheWindow::kStageResiduals> DriverMheResidualNames(
    DriverMheMethod method) {
  return {"s", "v", method == DriverMheMethod::kThesis ? "I" : "p", "vref", "theta"};
}

std::vector<std::string> DriverMheResidualWarnings(const DriverMheResult& result,
                                                   const DriverMheOptions& options, double factor) {
  std::vector<std::string> warnings;
  if (result.residual_windows == 0) return warnings;
  const auto names = DriverMheResidualNames(options.method);
  const DriverMheSigma& sigma = options.sigma;
  const double stated[] = {sigma.s, sigma.v,
                           options.method == DriverMheMethod::kThesis ? sigma.I : sigma.p,
                           sigma.vref, sigma.theta};
  std::string low_names, low_ratios, low_sigma;
  for (int c = 0; c < DriverMheWindow::kStageResiduals; ++c) {
    const double ratio = result.residual_rms[c];
    if (!std::isfinite(ratio)) continue;
    char number[64];
    if (ratio > factor) {
      char line[320];
      std::snprintf(line, sizeof line,
                    "the fit's %s residuals are %.3g times the stated sigma %.3g (RMS %.3g): the "
                    "data are noisier than stated, or the model does not fit them (--sigma "
                    "%s=%.2g fits the residuals)",
                    names[c], ratio, stated[c], ratio * stated[c], names[c], ratio * stated[c]);
      warnings.emplace_back(line);
    } else if (ratio < 1.0 / (factor * factor)) {
      const std::string separator = low_names.empty() ? "" : ", ";
      low_names += separator + names[c];
      std::snprintf(number, sizeof number, "%.2g", ratio);
      low_ratios += separator + number;
      std::snprintf(number, sizeof number, "%s=%.2g", names[c], ratio * stated[c]);
      low_sigma += (low_sigma.empty() ? "" : ",") + std::string(number);
    }
  }
  // Far below: the window fits part of the noise, so a residual somewhat below σ is normal; 1/9
  // of it is not.
  if (!low_names.empty()) {
    warnings.push_back("the fit's residuals of " + low_names + " are " + low_ratios +
                       " of their stated sigma: those measurements are more exact than stated, "
                       "and where that matters smaller deviations weight them as they are "
                       "(--sigma " +
                       low_sigma + ")");
  }
  return warnings;
}

bool DriverMheOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (horizon < 1) return fail("--horizon must be at least 1");
  if (iterations < 1) return fail("--iterations must be at least 1");
  if (!(prior_relative_std > 0.0) || !std::isfinite(prior_relative_std)) {
    return fail("the prior deviation of the parameters must be positive");
  }
  if (!(speed_floor > 0.0) || !std::isfinite(speed_floor)) {
    return fail("the speed floor must be positive");
  }
  if (!(parameter_drift >= 0.0) || !std::isfinite(parameter_drift)) {
    return fail("the parameter drift must be non-negative");
  }
  if (estimated.empty() || estimated.size() > static_cast<std::size_t>(kMaxDriverEstimated)) {
    return fail("estimate between 1 and 3 of Kp, Ki, Kb");
  }
  return sigma.IsValid(why);
}

namespace {

// One run of the driver MHE over a log: the windows in order, each started afresh from its
// measurements or warm from the previous one, solved, and its arrival carried forward.
class DriverMheRun {
 public:
  DriverMheRun(const MeasurementLog& log, const models::TruckParams& truck,
               const DriverMheOptions& options)
      : options_(options),
        data_(CheckedData(log, options)),
        N_(static_cast<std::size_t>(options.horizon)),
        window_(truck, options.initial, options.estimated, options.method, options.horizon,
                data_.dt, options.sigma),
        thesis_(options.method == DriverMheMethod::kThesis),
        arrival_mode_(options.arrival_given ? options.arrival
                      : thesis_             ? DriverArrivalMode::kFixed
                                            : DriverArrivalMode::kUpdated),
        np_(window_.num_parameters()),
        prior_information_(ParameterVector::Constant(
            np_, 1.0 / (options.prior_relative_std * options.prior_relative_std))),
        drift_(ParameterVector::Constant(np_, options.parameter_drift)),
        rho_(ParameterVector::Ones(np_)),
        restart_information_(prior_information_.asDiagonal()),
        solver_(SolverOptions(options)) {}

  DriverMheResult Run(const std::function<void(std::size_t, std::size_t)>& progress) {
    // The first window: ρ = 1 (the initial driver), the prior on each gain.
    if (thesis_) data_.ExtendThesisIntegrator(N_ + 1, options_.initial);
    window_.SetMeasurements(data_, 0);
    const std::size_t windows = data_.rows() - N_;
    result_.samples.reserve(windows);
    for (std::size_t start = 0; start < windows; ++start) {
      Window(start);
      if (progress &&
          ((start + 1) % std::max<std::size_t>(1, windows / 10) == 0 || start + 1 == windows)) {
        progress(start + 1, windows);
      }
    }
    Finish();
    return std::move(result_);
  }

 private:
  static DriverMheData CheckedData(const MeasurementLog& log, const DriverMheOptions& options) {
    std::string why;
    if (!options.IsValid(&why)) throw OptionError(why);
    DriverMheData data = DriverMheData::FromLog(log);
    const auto N = static_cast<std::size_t>(options.horizon);
    if (data.rows() < N + 1) {
      throw InputError(log.source(), 0, 0,
                       "the log has " + std::to_string(data.rows()) +
                           " rows; one window of --horizon " + std::to_string(N) + " needs " +
                           std::to_string(N + 1));
    }
    return data;
  }

  static DriverSqpOptions SolverOptions(const DriverMheOptions& options) {
    DriverSqpOptions sqp_options;
    sqp_options.reference_path = options.reference_path;
    return sqp_options;
  }

  static ParameterVector NotANumber(int size) {
    return ParameterVector::Constant(size, std::numeric_limits<double>::quiet_NaN());
  }

  // A window's start from its measurements: x_0 = (s^m_0, v^m_0, I_0 by (5.9) with the gains
  // ρ), and an arrival with the measurement deviations on x_0 and `parameter_information` on ρ.
  Eigen::Vector3d FreshStart(const ParameterVector& rho,
                             const StageStateMatrix& parameter_information, std::size_t row,
                             DriverArrival* arrival) const {
    models::DriverParams driver = window_.Driver(rho.data());
    const double error = data_.vref[row] - data_.v[row];
    // (5.9) on the power before the smooth saturation (4.17): the measured power is p_sat.
    const double integrator =
        thesis_ ? data_.integrator[row]
                : models::Driver2IntegratorFromPower(
                      driver,
                      models::SmoothSaturationInverse(data_.p[row], driver.pmax, driver.smoothness),
                      error);
    const double integrator_sigma =
        thesis_ ? options_.sigma.I : std::hypot(options_.sigma.p, driver.Kp * options_.sigma.v);
    const Eigen::Vector3d x0(data_.s[row], data_.v[row], integrator / DriverMheWindow::kPowerScale);
    arrival->mean = StageStateVector(window_.state_size());
    arrival->mean << x0, rho;
    arrival->information = StageStateMatrix::Zero(window_.state_size(), window_.state_size());
    const Eigen::Vector3d sigma(options_.sigma.s, options_.sigma.v,
                                integrator_sigma / DriverMheWindow::kPowerScale);
    arrival->information.topLeftCorner<3, 3>() = sigma.cwiseAbs2().cwiseInverse().asDiagonal();
    arrival->information.bottomRightCorner(np_, np_) = parameter_information;
    return x0;
  }

  // The information on ρ alone of an arrival (the states marginalized out), for a restart.
  static StageStateMatrix ParameterMarginal(const DriverArrival& arrival) {
    const StageStateMatrix marginal =
        TrailingParameterInformation<DriverMheWindow::kStates, StageStateMatrix>(
            arrival.information);
    return StageStateMatrix(0.5 * (marginal + marginal.transpose()));
  }

  void Window(std::size_t start) {
    if (thesis_) {
      models::DriverParams arrival_driver = options_.initial;
      const ParameterVector physical =
          window_.Physical(restart_ ? rho_ : ParameterVector(arrival_.mean.tail(np_)));
      for (int j = 0; j < np_; ++j) {
        DriverParameterField(arrival_driver, options_.estimated[j]) = physical(j);
      }
      data_.ExtendThesisIntegrator(start + N_ + 1, arrival_driver);
    }
    window_.SetMeasurements(data_, start);
    DriverMheSample sample;
    sample.t = data_.t[start + N_];
    // Space for v → 0: (4.2) divides by v, so windows that come near standstill are skipped.
    double slowest = data_.v[start];
    for (std::size_t k = start; k <= start + N_; ++k) slowest = std::min(slowest, data_.v[k]);
    if (!(slowest >= options_.speed_floor)) {
      Skip(&sample);
      return;
    }
    StartVariables(start);
    const bool failed = Solve(&sample);
    result_.samples.push_back(sample);
    if (!failed) AccumulateResiduals();
    NextArrival(failed);
  }

  void Skip(DriverMheSample* sample) {
    if (!restart_) restart_information_ = ParameterMarginal(arrival_);
    restart_ = true;
    ++result_.skipped_windows;
    sample->skipped = true;
    sample->status = SolverStatus::kNonFinite;
    sample->estimate = window_.Physical(rho_);
    sample->deviation = NotANumber(np_);
    sample->integrator = std::numeric_limits<double>::quiet_NaN();
    result_.samples.push_back(*sample);
  }

  // The window's variables: a rollout from its measurements after a restart, else the previous
  // solution shifted by one sample (the warm start).
  void StartVariables(std::size_t start) {
    if (restart_) {
      const Eigen::Vector3d x0 = FreshStart(rho_, restart_information_, start, &arrival_);
      window_.SetArrival(arrival_);
      z_ = window_.Rollout(x0, rho_);
      restart_ = false;
      return;
    }
    window_.SetArrival(arrival_);
    const int horizon = options_.horizon;
    for (int k = 0; k < horizon; ++k) z_.x[k] = z_.x[k + 1];
    for (int k = 0; k + 1 < horizon; ++k) z_.u[k] = z_.u[k + 1];
    z_.u[N_ - 1] = window_.measured_input(horizon - 1);
    z_.x[N_] =
        window_.Transition<double>(z_.x[N_ - 1], z_.u[N_ - 1](0), z_.u[N_ - 1](1), z_.rho.data());
  }

  // Solves the window; a failed solve keeps the warm start. Returns whether it failed.
  bool Solve(DriverMheSample* sample) {
    const DriverMheVariables warm = z_;
    const auto step_start = Clock::now();
    const SolverSummary summary = options_.converge
                                      ? solver_.Solve(window_, &z_)
                                      : solver_.Iterate(window_, &z_, options_.iterations);
    sample->step_time_us = MicrosecondsSince(step_start);
    sample->status = summary.status;
    const bool failed = !summary.usable() || !Finite(z_);
    if (failed) {
      ++result_.failed_steps;
      if (result_.first_failure.empty()) {
        result_.first_failure = "t = " + std::to_string(sample->t) + " s: " +
                                (summary.message.empty() ? "non-finite estimate" : summary.message);
      }
      z_ = warm;
    }
    if (Finite(z_)) rho_ = z_.rho;
    sample->estimate = window_.Physical(rho_);
    sample->integrator = z_.x[N_](2) * DriverMheWindow::kPowerScale;
    ParameterMatrix covariance;
    if (!failed && solver_.Covariance(window_, z_, &covariance) == KktStatus::kOk) {
      sample->deviation = covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
    } else {
      sample->deviation = NotANumber(np_);
    }
    return failed;
  }

  void AccumulateResiduals() {
    double r[DriverMheWindow::kStageResiduals];
    window_.StageResiduals<double>(options_.horizon - 1, z_.x[N_ - 1], z_.u[N_ - 1](0),
                                   z_.u[N_ - 1](1), z_.rho.data(), r);
    for (int c = 0; c < DriverMheWindow::kStageResiduals; ++c) {
      result_.residual_rms[c] += r[c] * r[c];
    }
    ++result_.residual_windows;
  }

  // The next window's arrival; after a failure the next window restarts from its measurements
  // with the information on the gains kept.
  void NextArrival(bool failed) {
    if (failed || !Finite(z_)) {
      restart_information_ = ParameterMarginal(window_.arrival());
      restart_ = true;
    } else if (arrival_mode_ == DriverArrivalMode::kUpdated) {
      if (!UpdatedDriverArrival(window_, z_, drift_, &arrival_)) {
        // Keep what is known of the gains; the next window starts from its measurements.
        ++result_.failed_arrival;
        restart_information_ = ParameterMarginal(window_.arrival());
        restart_ = true;
      }
    } else {
      arrival_ = FixedDriverArrival(window_, z_, prior_information_);
    }
  }

  // The residuals' RMS and the verdict: settled when every window was solved and the last
  // settle_window seconds stay within tolerance.
  void Finish() {
    if (result_.residual_windows > 0) {
      for (double& rms : result_.residual_rms) rms = std::sqrt(rms / result_.residual_windows);
    }
    result_.converged =
        result_.failed_steps == 0 && result_.skipped_windows == 0 && !result_.samples.empty();
    const DriverMheSample& last = result_.samples.back();
    for (const DriverMheSample& sample : result_.samples) {
      if (sample.t < last.t - result_.settle_window) continue;
      for (int j = 0; j < np_; ++j) {
        if (!std::isfinite(sample.estimate(j)) ||
            std::abs(sample.estimate(j) - last.estimate(j)) >
                result_.settle_tolerance * std::abs(last.estimate(j))) {
          result_.converged = false;
        }
      }
    }
  }

  const DriverMheOptions& options_;
  DriverMheData data_;
  const std::size_t N_;
  DriverMheWindow window_;
  const bool thesis_;
  const DriverArrivalMode arrival_mode_;
  const int np_;
  const ParameterVector prior_information_;
  const ParameterVector drift_;
  ParameterVector rho_;
  StageStateMatrix restart_information_;
  DriverSqpSolver solver_;
  DriverArrival arrival_;
  DriverMheVariables z_;
  bool restart_ = true;  // the next window starts from its measurements
  DriverMheResult result_;
};

}  // namespace

DriverMheResult RunDriverMhe(const MeasurementLog& log, const models::TruckParams& truck,
                             const DriverMheOptions& options,
                             const std::function<void(std::size_t, std::size_t)>& progress) {
  return DriverMheRun(log, truck, options).Run(progress);
}

}  // namespace longhaul
