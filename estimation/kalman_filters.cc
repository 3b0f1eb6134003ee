// The EKF and the UKF of estimation/baseline_estimators.h. The model is MheWindow::Transition (the
// MHE's F); its Jacobians come from ceres::Jet (the header only, no Ceres solver here).
#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <chrono>
#include <cmath>
#include <limits>

#include "estimation/baseline_estimators.h"
#include "formats/errors.h"

namespace longhaul {
namespace {

constexpr double kDefaultPriorWeight = 0.5;  // Table 6.2's q_A
constexpr int kJetSize = 4 + kMaxEstimated;  // (s, v, τ, θ, ρ)
using Jet = ceres::Jet<double, kJetSize>;
using Clock = std::chrono::steady_clock;

// The sigma-point set of the UKF: at most 2·(kMaxAugmented + 2) + 1 points.
constexpr int kMaxUnscented = kMaxAugmented + 2;
using UnscentedVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnscented, 1>;
using UnscentedMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnscented, kMaxUnscented>;

ParameterVector Resolved(const ParameterVector& given, int np, double fallback) {
  return given.size() == np ? given : ParameterVector::Constant(np, fallback);
}

// The parameters' random walk over one step, diag(σ_rw,j² Δt) in the parameter block (zero for
// constant parameters), for the EKF and the UKF alike.
AugmentedMatrix ParameterProcessNoise(const KalmanOptions& options, int np, double dt) {
  AugmentedMatrix noise = AugmentedMatrix::Zero(2 + np, 2 + np);
  const ParameterVector walk =
      ToWindowUnits(options.estimated, Resolved(options.random_walk, np, 0.0));
  for (int j = 0; j < np; ++j) noise(2 + j, 2 + j) = walk(j) * walk(j) * dt;
  return noise;
}

// P_0: σ_s², σ_v² on the state (started at the first measurement), 1/q_A on the parameters.
AugmentedMatrix InitialCovariance(const KalmanOptions& options, int np) {
  AugmentedMatrix covariance = AugmentedMatrix::Zero(2 + np, 2 + np);
  covariance(0, 0) = options.sigma.s * options.sigma.s;
  covariance(1, 1) = options.sigma.v * options.sigma.v;
  const ParameterVector weights = Resolved(options.prior_weight, np, kDefaultPriorWeight);
  for (int j = 0; j < np; ++j) covariance(2 + j, 2 + j) = 1.0 / weights(j);
  return covariance;
}

// ρ̄ in the window's units (the filters' state carries m / kMassUnit).
ParameterVector InitialValues(const std::vector<TruckParameter>& estimated,
                              const ParameterVector& given, const models::TruckParams& truck) {
  const int np = static_cast<int>(estimated.size());
  if (given.size() == np) return ToWindowUnits(estimated, given);
  ParameterVector values(np);
  for (int j = 0; j < np; ++j) values(j) = ParameterField(truck, estimated[j]);
  return ToWindowUnits(estimated, values);
}

// The Kalman update with y = Hξ + e, H = [I₂ 0], R = diag(σ_s², σ_v²), in Joseph form.
bool JosephUpdate(const Eigen::Vector2d& measurement, const NoiseDeviations& sigma,
                  AugmentedVector* state, AugmentedMatrix* covariance) {
  const int n = static_cast<int>(state->size());
  const Eigen::Vector2d r(sigma.s * sigma.s, sigma.v * sigma.v);
  Eigen::Matrix2d innovation_covariance = covariance->topLeftCorner(2, 2);
  innovation_covariance.diagonal() += r;
  const Eigen::LLT<Eigen::Matrix2d> llt(innovation_covariance);
  if (llt.info() != Eigen::Success) return false;
  // K = P Hᵀ S⁻¹ (n × 2).
  const Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxAugmented, 2> gain =
      llt.solve(covariance->leftCols(2).transpose()).transpose();
  const Eigen::Vector2d innovation = measurement - state->head(2);
  AugmentedMatrix i_kh = AugmentedMatrix::Identity(n, n);
  i_kh.leftCols(2) -= gain;
  AugmentedMatrix updated = i_kh * (*covariance) * i_kh.transpose();
  updated.noalias() += gain * r.asDiagonal() * gain.transpose();
  const AugmentedVector next = *state + gain * innovation;
  if (!next.allFinite() || !updated.allFinite()) return false;
  *state = next;
  *covariance = 0.5 * (updated + updated.transpose());
  return true;
}

void ValidateLog(const MeasurementLog& log, std::size_t minimum_rows) {
  if (log.rows() < minimum_rows) {
    throw InputError(log.source(), 0, 0,
                     "the log has " + std::to_string(log.rows()) + " samples, fewer than the " +
                         std::to_string(minimum_rows) + " the estimator needs");
  }
}

MheSample SampleOf(double t, const AugmentedVector& state, const AugmentedMatrix& covariance,
                   int np, bool ok, double step_time_us) {
  MheSample sample;
  sample.t = t;
  sample.estimate = state.tail(np);
  sample.covariance = covariance.bottomRightCorner(np, np);
  sample.deviation = sample.covariance.diagonal().cwiseSqrt();
  sample.status = ok ? SolverStatus::kConverged : SolverStatus::kNonFinite;
  sample.step_time_us = step_time_us;
  return sample;
}

// Runs a filter (an object with Reset(y_0) and Step(u, y)) over the log.
template <typename Filter>
MheResult RunFilter(const MeasurementLog& log, const std::vector<TruckParameter>& estimated,
                    Filter& filter, const char* name) {
  ValidateLog(log, 2);
  const auto& t = log.Column("t");
  const auto& s = log.Column("s");
  const auto& v = log.Column("v");
  const auto& tau = log.Column("tau");
  const auto& theta = log.Column("theta");
  const auto& rolling = log.Column(kRollingFractionColumn);
  const int np = static_cast<int>(estimated.size());
  MheResult result;
  result.samples.reserve(log.rows() - 1);
  const auto run_begin = Clock::now();
  filter.Reset({s[0], v[0]});
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    const auto begin = Clock::now();
    const bool ok = filter.Step({tau[k], theta[k]}, {s[k + 1], v[k + 1]}, rolling[k]);
    const double step_us = std::chrono::duration<double, std::micro>(Clock::now() - begin).count();
    if (!ok) {
      ++result.failed_steps;
      if (result.first_failure.empty()) {
        result.first_failure = "t = " + std::to_string(t[k + 1]) + " s: the " + name +
                               " step gave non-finite values or a singular innovation";
      }
      // Restart the states from the data, keep what is known of the parameters.
      filter.Restart({s[k + 1], v[k + 1]});
    }
    MheSample sample = SampleOf(t[k + 1], filter.state(), filter.covariance(), np, ok, step_us);
    SampleToPhysicalUnits(estimated, &sample);
    result.samples.push_back(sample);
  }
  result.total_time_us =
      std::chrono::duration<double, std::micro>(Clock::now() - run_begin).count();
  return result;
}

bool CheckKalman(const KalmanOptions& o, std::string* why) {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!EstimatedAndInitialAreValid(o.estimated, o.initial, why)) return false;
  const int np = static_cast<int>(o.estimated.size());
  if (o.prior_weight.size() != 0 &&
      (o.prior_weight.size() != np || !(o.prior_weight.array() > 0.0).all() ||
       !o.prior_weight.allFinite())) {
    return fail(
        "the filters need a positive, finite prior weight (--arrival-weight) per "
        "estimated parameter");
  }
  if (o.random_walk.size() != 0 &&
      (o.random_walk.size() != np || !(o.random_walk.array() >= 0.0).all() ||
       !o.random_walk.allFinite())) {
    return fail("one finite, non-negative random-walk deviation per estimated parameter");
  }
  if (!(o.sigma.s > 0.0 && o.sigma.v > 0.0 && o.sigma.tau > 0.0 && o.sigma.theta > 0.0)) {
    return fail("the noise deviations must be positive");
  }
  if (!(o.alpha > 0.0 && o.alpha <= 1.0)) return fail("the UKF's alpha must be in (0, 1]");
  if (!std::isfinite(o.beta) || o.beta < 0.0) return fail("the UKF's beta must be non-negative");
  const int l = 2 + np + 2;
  if (!std::isfinite(o.kappa) || o.alpha * o.alpha * (l + o.kappa) <= 0.0) {
    return fail("the UKF's kappa must make alpha²(L + kappa) positive");
  }
  return true;
}

// The UKF on the same model and state as the EKF.
class UnscentedKalmanFilter {
 public:
  UnscentedKalmanFilter(const models::TruckParams& truck, double dt, const KalmanOptions& options)
      : window_(truck, options.estimated, 1, dt, options.sigma),
        options_(options),
        initial_(InitialValues(options.estimated, options.initial, truck)) {
    const int np = window_.num_parameters();
    const int n = 2 + np;
    size_ = n + 2;
    const double lambda = options.alpha * options.alpha * (size_ + options.kappa) - size_;
    spread_ = std::sqrt(size_ + lambda);
    mean_weight_0_ = lambda / (size_ + lambda);
    covariance_weight_0_ = mean_weight_0_ + 1.0 - options.alpha * options.alpha + options.beta;
    weight_ = 1.0 / (2.0 * (size_ + lambda));
    process_parameter_ = ParameterProcessNoise(options, np, dt);
  }

  void Reset(const Eigen::Vector2d& y0) {
    const int np = window_.num_parameters();
    state_.resize(2 + np);
    state_ << y0, initial_;
    covariance_ = InitialCovariance(options_, np);
  }
  void Restart(const Eigen::Vector2d& y) {
    const int np = window_.num_parameters();
    const ParameterMatrix parameters = covariance_.bottomRightCorner(np, np);
    const ParameterVector rho = state_.tail(np);
    Reset(y);
    state_.tail(np) = rho;
    covariance_.bottomRightCorner(np, np) = parameters;
  }

  bool Step(const Eigen::Vector2d& input, const Eigen::Vector2d& measurement, double rolling) {
    const int np = window_.num_parameters();
    const int n = 2 + np;
    rolling_ = rolling;
    // The augmented mean (ξ̂, 0) and covariance blockdiag(P, Σ_u).
    UnscentedMatrix joint = UnscentedMatrix::Zero(size_, size_);
    joint.topLeftCorner(n, n) = covariance_;
    joint(n, n) = options_.sigma.tau * options_.sigma.tau;
    joint(n + 1, n + 1) = options_.sigma.theta * options_.sigma.theta;
    const Eigen::LLT<UnscentedMatrix> llt(joint);
    if (llt.info() != Eigen::Success) return false;
    const UnscentedMatrix root = llt.matrixL();
    // Propagate the centre and the 2L points; the mean is accumulated relative to the centre's
    // image so that no large numbers cancel.
    const AugmentedVector centre = Propagate(state_, Eigen::Vector2d::Zero(), input);
    AugmentedVector mean = AugmentedVector::Zero(n);
    for (int i = 0; i < size_; ++i) {
      for (int sign = -1; sign <= 1; sign += 2) {
        const UnscentedVector offset = (sign * spread_) * root.col(i);
        points_[2 * i + (sign > 0)] = Propagate(state_ + offset.head(n), offset.tail(2), input);
        mean += weight_ * (points_[2 * i + (sign > 0)] - centre);
      }
    }
    mean = centre + mean;  // W^m_0·(centre − centre) = 0
    AugmentedMatrix predicted =
        covariance_weight_0_ * (centre - mean) * (centre - mean).transpose();
    for (int p = 0; p < 2 * size_; ++p) {
      const AugmentedVector d = points_[p] - mean;
      predicted.noalias() += weight_ * d * d.transpose();
    }
    predicted += process_parameter_;
    if (!mean.allFinite() || !predicted.allFinite()) return false;
    AugmentedVector state = mean;
    AugmentedMatrix covariance = predicted;
    if (!JosephUpdate(measurement, options_.sigma, &state, &covariance)) return false;
    state_ = state;
    covariance_ = covariance;
    return true;
  }

  const AugmentedVector& state() const { return state_; }
  const AugmentedMatrix& covariance() const { return covariance_; }

 private:
  // (F(x, u^m − e, ρ), ρ) for the augmented point (ξ, e). The noise is subtracted as in the
  // model above; its distribution is symmetric, so the sign does not matter.
  AugmentedVector Propagate(const AugmentedVector& xi, const Eigen::Vector2d& noise,
                            const Eigen::Vector2d& input) const {
    const int np = window_.num_parameters();
    const models::TruckState<double> next = window_.Transition<double>(
        xi.head<2>(), input(0) - noise(0), input(1) - noise(1), xi.data() + 2, rolling_);
    AugmentedVector out(2 + np);
    out << next, xi.tail(np);
    return out;
  }

  MheWindow window_;
  KalmanOptions options_;
  ParameterVector initial_;
  int size_ = 0;
  double spread_ = 0.0;
  double mean_weight_0_ = 0.0;
  double covariance_weight_0_ = 0.0;
  double weight_ = 0.0;
  double rolling_ = 1.0;  // φ of the step being taken (2.4s)
  AugmentedMatrix process_parameter_;
  AugmentedVector state_;
  AugmentedMatrix covariance_;
  AugmentedVector points_[2 * kMaxUnscented];
};

// RunFilter's interface for the EKF (Restart lives here to keep the class's public surface small).
struct EkfAdapter {
  ExtendedKalmanFilter& filter;
  int np;
  void Reset(const Eigen::Vector2d& y) { filter.Reset(y); }
  void Restart(const Eigen::Vector2d& y) {
    const ParameterVector rho = filter.state().tail(np);
    const ParameterMatrix parameters = filter.covariance().bottomRightCorner(np, np);
    filter.Reset(y);
    filter.SetParameters(rho, parameters);
  }
  bool Step(const Eigen::Vector2d& u, const Eigen::Vector2d& y, double rolling) {
    return filter.Step(u, y, rolling);
  }
  const AugmentedVector& state() const { return filter.state(); }
  const AugmentedMatrix& covariance() const { return filter.covariance(); }
};

}  // namespace

bool KalmanOptions::IsValid(std::string* why) const { return CheckKalman(*this, why); }

ExtendedKalmanFilter::ExtendedKalmanFilter(const models::TruckParams& truck, double dt,
                                           const KalmanOptions& options)
    : window_(truck, options.estimated, 1, dt, options.sigma),
      options_(options),
      initial_(InitialValues(options.estimated, options.initial, truck)) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const int np = window_.num_parameters();
  process_parameter_ = ParameterProcessNoise(options, np, dt);
  Reset(Eigen::Vector2d::Zero());
}

void ExtendedKalmanFilter::Reset(const Eigen::Vector2d& first_measurement) {
  const int np = window_.num_parameters();
  state_.resize(2 + np);
  state_ << first_measurement, initial_;
  covariance_ = InitialCovariance(options_, np);
}

void ExtendedKalmanFilter::SetParameters(const ParameterVector& rho,
                                         const ParameterMatrix& covariance) {
  const int np = window_.num_parameters();
  state_.tail(np) = rho;
  covariance_.bottomRightCorner(np, np) = covariance;
}

bool ExtendedKalmanFilter::Step(const Eigen::Vector2d& input, const Eigen::Vector2d& measurement,
                                double rolling) {
  const int np = window_.num_parameters();
  const int n = 2 + np;
  Jet rho[kMaxEstimated];
  for (int j = 0; j < np; ++j) rho[j] = Jet(state_(2 + j), 4 + j);
  const models::TruckState<Jet> x(Jet(state_(0), 0), Jet(state_(1), 1));
  const models::TruckState<Jet> next =
      window_.Transition<Jet>(x, Jet(input(0), 2), Jet(input(1), 3), rho, rolling);
  // Φ = [∂F/∂x ∂F/∂ρ; 0 I], Γ = [∂F/∂u; 0].
  AugmentedMatrix phi = AugmentedMatrix::Identity(n, n);
  Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxAugmented, 2> gamma =
      Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxAugmented, 2>::Zero(n, 2);
  AugmentedVector predicted = state_;
  for (int i = 0; i < 2; ++i) {
    predicted(i) = next(i).a;
    phi(i, 0) = next(i).v(0);
    phi(i, 1) = next(i).v(1);
    gamma(i, 0) = next(i).v(2);
    gamma(i, 1) = next(i).v(3);
    for (int j = 0; j < np; ++j) phi(i, 2 + j) = next(i).v(4 + j);
  }
  const Eigen::Vector2d input_variance(options_.sigma.tau * options_.sigma.tau,
                                       options_.sigma.theta * options_.sigma.theta);
  AugmentedMatrix covariance = phi * covariance_ * phi.transpose();
  covariance.noalias() += gamma * input_variance.asDiagonal() * gamma.transpose();
  covariance += process_parameter_;
  if (!predicted.allFinite() || !covariance.allFinite()) return false;
  if (!JosephUpdate(measurement, options_.sigma, &predicted, &covariance)) return false;
  state_ = predicted;
  covariance_ = covariance;
  return true;
}

MheResult RunEkf(const MeasurementLog& log, const models::TruckParams& truck,
                 const KalmanOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  ValidateLog(log, 2);
  const MeasurementLog samples = ModelSamples(log);
  ExtendedKalmanFilter filter(truck, samples.dt(), options);
  EkfAdapter adapter{filter, filter.num_parameters()};
  return RunFilter(samples, options.estimated, adapter, "EKF");
}

MheResult RunUkf(const MeasurementLog& log, const models::TruckParams& truck,
                 const KalmanOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  ValidateLog(log, 2);
  const MeasurementLog samples = ModelSamples(log);
  UnscentedKalmanFilter filter(truck, samples.dt(), options);
  return RunFilter(samples, options.estimated, filter, "UKF");
}

}  // namespace longhaul
