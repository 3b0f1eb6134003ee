#include "problems/driver_mhe_window.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>

#include "formats/errors.h"

namespace longhaul {
namespace {

// Automatic differentiation with respect to w = (x, ρ, u): 3 states, ≤ 3 parameters, 2 inputs.
constexpr int kJetSize = kMaxStageVariables;
using Jet = ceres::Jet<double, kJetSize>;

bool Positive(double x) { return x > 0.0 && std::isfinite(x); }

// The stages whose drivers (the saturation's atan) are evaluated together (ObjectiveAndMaxDefect,
// LinearizeFixed): enough for the processor's reorder window to hold several independent chains,
// few enough for the block's outputs to stay in registers and the first level of cache.
constexpr int kStageBlock = 16;

}  // namespace

const char* DriverMheMethodName(DriverMheMethod method) {
  return method == DriverMheMethod::kThesis ? "thesis" : "augmented";
}

DriverMheMethod ParseDriverMheMethod(const std::string& name) {
  if (name == "thesis") return DriverMheMethod::kThesis;
  if (name == "augmented") return DriverMheMethod::kAugmented;
  throw OptionError("--method: unknown method '" + name + "' (allowed: thesis, augmented)");
}

const char* DriverParameterName(DriverParameter parameter) {
  switch (parameter) {
    case DriverParameter::kKp:
      return "Kp";
    case DriverParameter::kKi:
      return "Ki";
    case DriverParameter::kKb:
      break;
  }
  return "Kb";
}

DriverParameter ParseDriverParameter(const std::string& name) {
  if (name == "Kp") return DriverParameter::kKp;
  if (name == "Ki") return DriverParameter::kKi;
  if (name == "Kb") return DriverParameter::kKb;
  throw OptionError("unknown driver parameter '" + name + "' (allowed: Kp, Ki, Kb)");
}

bool DriverMheSigma::IsValid(std::string* why) const {
  if (Positive(s) && Positive(v) && Positive(p) && Positive(vref) && Positive(theta) &&
      Positive(I)) {
    return true;
  }
  if (why != nullptr) *why = "every measurement deviation (--sigma) must be positive and finite";
  return false;
}

DriverMheSigma DriverMheSigma::ForConstructedData(double speed_noise) {
  DriverMheSigma sigma;
  sigma.v = speed_noise;
  sigma.theta = 1e-5;
  sigma.vref = 1e-4;
  return sigma;
}

DriverMheData DriverMheData::FromLog(const MeasurementLog& log) {
  DriverMheData data;
  data.t = log.Column("t");
  data.s = log.Column("s");
  data.v = log.Column("v");
  data.p = log.Column("p");
  data.vref = log.Column("vref");
  data.theta = log.Column("theta");
  data.dt = log.dt();
  data.integrator.assign(data.rows(), 0.0);
  return data;
}

void DriverMheData::ExtendThesisIntegrator(std::size_t rows_wanted,
                                           const models::DriverParams& arrival) {
  rows_wanted = std::min(rows_wanted, rows());
  if (integrator_rows == 0 && rows_wanted > 0) {
    integrator[0] = models::Driver2IntegratorFromPower(arrival, p[0], vref[0] - v[0]);
    integrator_rows = 1;
  }
  for (std::size_t k = integrator_rows; k < rows_wanted; ++k) {
    const double error = vref[k - 1] - v[k - 1];
    const double power = models::Driver2Power(arrival, error, integrator[k - 1]);
    const double delivered = models::SaturatePower(arrival, power, models::Saturation::kSmooth);
    integrator[k] =
        integrator[k - 1] + dt * models::Driver2IntegratorRate(arrival, error, power, delivered);
  }
  integrator_rows = std::max(integrator_rows, rows_wanted);
}

DriverMheWindow::DriverMheWindow(const models::TruckParams& truck,
                                 const models::DriverParams& nominal,
                                 std::vector<DriverParameter> estimated, DriverMheMethod method,
                                 int horizon, double dt, const DriverMheSigma& sigma)
    : truck_(truck),
      nominal_(nominal),
      estimated_(std::move(estimated)),
      method_(method),
      horizon_(horizon),
      dt_(dt),
      sigma_(sigma) {
  if (horizon_ < 1) throw OptionError("the horizon must be at least 1 sample");
  if (!Positive(dt_)) throw OptionError("the time step must be positive");
  std::string why;
  if (!sigma_.IsValid(&why)) throw OptionError(why);
  if (estimated_.empty() || num_parameters() > kMaxDriverEstimated) {
    throw OptionError("estimate between 1 and 3 of Kp, Ki, Kb");
  }
  for (std::size_t i = 0; i < estimated_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (estimated_[i] == estimated_[j]) {
        throw OptionError(std::string("driver parameter ") + DriverParameterName(estimated_[i]) +
                          " named twice");
      }
    }
  }
  if (!Positive(nominal_.pmax) || !Positive(nominal_.smoothness) || !Positive(nominal_.Kb) ||
      !(nominal_.Kp >= 0.0) || !(nominal_.Ki >= 0.0)) {
    throw OptionError("the driver needs pmax, smoothness and Kb > 0 and Kp, Ki >= 0");
  }
  nominal_values_.resize(num_parameters());
  for (int j = 0; j < num_parameters(); ++j) {
    nominal_values_(j) = DriverParameterField(nominal_, estimated_[j]);
    if (!Positive(nominal_values_(j))) {
      throw OptionError(std::string("the initial ") + DriverParameterName(estimated_[j]) +
                        " must be positive (the estimate is scaled by it)");
    }
  }
  measured_s_.assign(horizon_ + 1, 0.0);
  measured_v_ = measured_p_ = measured_I_ = measured_vref_ = measured_theta_ = measured_s_;
  arrival_.mean = StageStateVector::Zero(state_size());
  arrival_.mean.tail(num_parameters()).setOnes();
  arrival_.information = StageStateMatrix::Zero(state_size(), state_size());
}

void DriverMheWindow::SetMeasurements(const DriverMheData& data, std::size_t start) {
  const std::size_t end = start + static_cast<std::size_t>(horizon_);
  if (end >= data.rows()) {
    throw InputError("the window at row " + std::to_string(start) + " runs past the log's " +
                     std::to_string(data.rows()) + " rows");
  }
  if (method_ == DriverMheMethod::kThesis && end >= data.integrator_rows) {
    throw InputError("the constructed integrator measurement does not reach the window's end");
  }
  for (int k = 0; k <= horizon_; ++k) {
    const std::size_t row = start + static_cast<std::size_t>(k);
    measured_s_[k] = data.s[row];
    measured_v_[k] = data.v[row];
    measured_p_[k] = data.p[row];
    measured_I_[k] = data.integrator[row];
    measured_vref_[k] = data.vref[row];
    measured_theta_[k] = data.theta[row];
  }
}

Eigen::Vector3d DriverMheWindow::state_sigma() const {
  const double integrator_sigma =
      (method_ == DriverMheMethod::kThesis ? sigma_.I : sigma_.p) / kPowerScale;
  return {sigma_.s, sigma_.v, integrator_sigma};
}

int DriverMheWindow::TerminalResiduals(const Eigen::Vector3d& x, double* r) const {
  r[0] = (x(0) - measured_s_[horizon_]) / sigma_.s;
  r[1] = (x(1) - measured_v_[horizon_]) / sigma_.v;
  if (method_ == DriverMheMethod::kAugmented) return 2;
  r[2] = (x(2) * kPowerScale - measured_I_[horizon_]) / sigma_.I;
  return 3;
}

double DriverMheWindow::TerminalAndArrivalCost(const DriverMheVariables& z) const {
  double r[kStageResiduals];
  double total = 0.0;
  const int terminal = TerminalResiduals(z.x[horizon_], r);
  for (int i = 0; i < terminal; ++i) total += r[i] * r[i];
  StageStateVector xi(state_size());
  xi << z.x[0], z.rho;
  const StageStateVector delta = xi - arrival_.mean;
  total += delta.dot(arrival_.information * delta);
  return total;
}

double DriverMheWindow::Objective(const DriverMheVariables& z) const {
  double total = 0.0;
  double r[kStageResiduals];
  for (int k = 0; k < horizon_; ++k) {
    StageResiduals<double>(k, z.x[k], z.u[k](0), z.u[k](1), z.rho.data(), r);
    for (double value : r) total += value * value;
  }
  return total + TerminalAndArrivalCost(z);
}

double DriverMheWindow::MaxDefect(const DriverMheVariables& z) const {
  double worst = 0.0;
  for (int k = 0; k < horizon_; ++k) {
    const Eigen::Vector3d next = Transition<double>(z.x[k], z.u[k](0), z.u[k](1), z.rho.data());
    worst = std::max(worst, (next - z.x[k + 1]).lpNorm<Eigen::Infinity>());
  }
  return worst;
}

models::SaturationWithSlope<double> DriverMheWindow::StageSaturation(
    const DriverSaturationMemo* memo, int k, double power) const {
  if (memo != nullptr && memo->p_max == nominal_.pmax && memo->smoothness == nominal_.smoothness) {
    const std::size_t size = memo->power.size();
    const std::size_t entry = static_cast<std::size_t>(k);
    if (entry < size && memo->power[entry] == power) return memo->saturation[entry];
    if (entry + 1 < size && memo->power[entry + 1] == power) return memo->saturation[entry + 1];
  }
  return models::SmoothSaturationWithSlope(power, nominal_.pmax, nominal_.smoothness);
}

void DriverMheWindow::ObjectiveAndMaxDefect(const DriverMheVariables& z, double* objective,
                                            double* max_defect, DriverSaturationMemo* memo) const {
  const models::DriverParams driver = Driver(z.rho.data());
  const bool augmented = method_ == DriverMheMethod::kAugmented;
  const double inverse_sigma_s = 1.0 / sigma_.s, inverse_sigma_v = 1.0 / sigma_.v;
  const double inverse_sigma_vref = 1.0 / sigma_.vref, inverse_sigma_theta = 1.0 / sigma_.theta;
  const double inverse_sigma_power = 1.0 / (augmented ? sigma_.p : sigma_.I);
  double total = 0.0, worst = 0.0;
  // Transition's operations (ClosedLoopTimeDynamicsOnSlope's: the driver, then the rate), with the
  // driver's output kept for the power residual. The drivers of a block of stages come first: each
  // is a chain of two atan and their divisions, independent from stage to stage, which the
  // processor then runs side by side (one stage's chain after another's, as ClosedLoopTimeDynamics
  // would run them, left most of the step's time waiting on them).
  models::DriverOutput<double> drives[kStageBlock];
  const bool keep = memo != nullptr;
  if (keep) {
    memo->p_max = driver.pmax;
    memo->smoothness = driver.smoothness;
    memo->power.resize(horizon_);
    memo->saturation.resize(horizon_);
  }
  for (int k = 0; k < horizon_; ++k) {
    const int in_block = k % kStageBlock;
    if (in_block == 0) {
      const int end = std::min(horizon_, k + kStageBlock);
      for (int j = k; j < end; ++j) {
        const double error = z.u[j](0) - z.x[j](1);
        const double integral = z.x[j](2) * kPowerScale;
        const double power = models::Driver2Power(driver, error, integral);
        // SmoothSaturationWithSlope's value is SmoothSaturation's (the same operations).
        const models::SaturationWithSlope<double> saturation =
            keep ? models::SmoothSaturationWithSlope(power, driver.pmax, driver.smoothness)
                 : models::SaturationWithSlope<double>{
                       models::SmoothSaturation(power, driver.pmax, driver.smoothness), 0.0};
        if (keep) {
          memo->power[j] = power;
          memo->saturation[j] = saturation;
        }
        drives[j - k] = models::Driver2Output(driver, error, power, saturation.value);
      }
    }
    const models::DriverOutput<double>& drive = drives[in_block];
    const Eigen::Vector3d& x = z.x[k];
    const double v_ref = z.u[k](0), theta = z.u[k](1);
    const models::TimeLoopState<double> state(x(0), x(1), x(2) * kPowerScale);
    const models::TimeLoopState<double> rate =
        models::ClosedLoopTimeRate(truck_, state, models::SlopeSinCos(theta), drive);
    const Eigen::Vector3d& next = z.x[k + 1];
    worst = std::max(worst, std::abs((state(0) + dt_ * rate(0)) - next(0)));
    worst = std::max(worst, std::abs((state(1) + dt_ * rate(1)) - next(1)));
    worst = std::max(worst, std::abs((state(2) + dt_ * rate(2)) / kPowerScale - next(2)));
    const double r0 = (x(0) - measured_s_[k]) * inverse_sigma_s;
    const double r1 = (x(1) - measured_v_[k]) * inverse_sigma_v;
    const double r2 = ((augmented ? drive.saturated_power : state(2)) -
                       (augmented ? measured_p_[k] : measured_I_[k])) *
                      inverse_sigma_power;
    const double r3 = (v_ref - measured_vref_[k]) * inverse_sigma_vref;
    const double r4 = (theta - measured_theta_[k]) * inverse_sigma_theta;
    total += r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3 + r4 * r4;
  }
  *objective = total + TerminalAndArrivalCost(z);
  *max_defect = worst;
}

StageQp DriverMheWindow::MakeQp() const {
  StageQp qp;
  qp.Resize(horizon_, state_size(), kInputs);
  return qp;
}

double DriverMheWindow::LinearizeGeneric(const DriverMheVariables& z, StageQp* qp) const {
  const int np = num_parameters();
  const int nx = state_size();
  const int nw = nx + kInputs;
  Eigen::Matrix<double, kStageResiduals, Eigen::Dynamic, 0, kStageResiduals, kMaxStageVariables>
      jacobian(kStageResiduals, nw);
  Eigen::Matrix<double, kStageResiduals, 1> residual;
  for (int k = 0; k < horizon_; ++k) {
    Eigen::Matrix<Jet, 3, 1> x;
    for (int i = 0; i < kStates; ++i) x(i) = Jet(z.x[k](i), i);
    Jet rho[kMaxEstimated];
    for (int j = 0; j < np; ++j) rho[j] = Jet(z.rho(j), kStates + j);
    const Jet v_ref(z.u[k](0), nx), theta(z.u[k](1), nx + 1);
    Jet r[kStageResiduals];
    StageResiduals<Jet>(k, x, v_ref, theta, rho, r);
    for (int i = 0; i < kStageResiduals; ++i) {
      residual(i) = r[i].a;
      for (int c = 0; c < nw; ++c) jacobian(i, c) = r[i].v(c);
    }
    StageMatrix& H = qp->hessian[k];
    StageVector& g = qp->gradient[k];
    H.noalias() = jacobian.transpose() * jacobian;
    g.noalias() = jacobian.transpose() * residual;
    const Eigen::Matrix<Jet, 3, 1> next = Transition<Jet>(x, v_ref, theta, rho);
    StageStateMatrix& A = qp->A[k];
    StageInputMatrix& B = qp->B[k];
    StageStateVector& c = qp->c[k];
    A.setZero();
    B.setZero();
    c.setZero();
    for (int i = 0; i < kStates; ++i) {
      for (int col = 0; col < nx; ++col) A(i, col) = next(i).v(col);
      for (int col = 0; col < kInputs; ++col) B(i, col) = next(i).v(nx + col);
      c(i) = next(i).a - z.x[k + 1](i);
    }
    for (int j = 0; j < np; ++j) A(kStates + j, kStates + j) = 1.0;
  }
  LinearizeEnds(z, qp);
  return Objective(z);
}

double DriverMheWindow::LinearizeEnds(const DriverMheVariables& z, StageQp* qp) const {
  const int nx = state_size();
  // The arrival cost on ξ_0.
  StageStateVector xi(nx);
  xi << z.x[0], z.rho;
  const StageStateVector delta = xi - arrival_.mean;
  const StageStateVector arrival_gradient = arrival_.information * delta;
  qp->hessian[0].topLeftCorner(nx, nx) += arrival_.information;
  qp->gradient[0].head(nx) += arrival_gradient;
  // The terminal residuals are linear with a diagonal Jacobian 1/σ (I scaled).
  qp->terminal_hessian.setZero();
  qp->terminal_gradient.setZero();
  double r[3];
  const int terminal = TerminalResiduals(z.x[horizon_], r);
  const double inverse_sigma[3] = {1.0 / sigma_.s, 1.0 / sigma_.v, kPowerScale / sigma_.I};
  double objective = delta.dot(arrival_gradient);
  for (int i = 0; i < terminal; ++i) {
    qp->terminal_hessian(i, i) = inverse_sigma[i] * inverse_sigma[i];
    qp->terminal_gradient(i) = inverse_sigma[i] * r[i];
    objective += r[i] * r[i];
  }
  return objective;
}

template <int Np>
double DriverMheWindow::LinearizeFixed(const DriverMheVariables& z, StageQp* qp,
                                       const DriverSaturationMemo* memo) const {
  constexpr int kNx = kStates + Np;
  constexpr int kNw = kNx + kInputs;
  const models::DriverParams driver = Driver(z.rho.data());
  // The column of each estimated gain in ∂ẋ/∂(K_p, K_i, K_b), and its nominal value (ρ's scale).
  int driver_column[Np];
  double nominal[Np];
  for (int j = 0; j < Np; ++j) {
    driver_column[j] = static_cast<int>(estimated_[j]);
    nominal[j] = nominal_values_(j);
  }
  const bool augmented = method_ == DriverMheMethod::kAugmented;
  const double scale = kPowerScale;
  const double inverse_scale = 1.0 / kPowerScale;
  const double inverse_sigma_s = 1.0 / sigma_.s, inverse_sigma_v = 1.0 / sigma_.v;
  const double inverse_sigma_vref = 1.0 / sigma_.vref, inverse_sigma_theta = 1.0 / sigma_.theta;
  const double inverse_sigma_power = 1.0 / (augmented ? sigma_.p : sigma_.I);
  // H = JᵀJ: J is diagonal in (s, v, v_ref, θ) but for the power (or integrator) row.
  Eigen::Matrix<double, kNw, 1> diagonal = Eigen::Matrix<double, kNw, 1>::Zero();
  diagonal(0) = inverse_sigma_s * inverse_sigma_s;
  diagonal(1) = inverse_sigma_v * inverse_sigma_v;
  diagonal(kNx) = inverse_sigma_vref * inverse_sigma_vref;
  diagonal(kNx + 1) = inverse_sigma_theta * inverse_sigma_theta;
  Eigen::Matrix<double, kNw, 1> power_row = Eigen::Matrix<double, kNw, 1>::Zero();
  if (!augmented) power_row(2) = scale * inverse_sigma_power;
  double objective = 0.0;
  const double dt = dt_;
  // The saturations of a block of stages first (see ObjectiveAndMaxDefect).
  models::SaturationWithSlope<double> saturations[kStageBlock];
  for (int k = 0; k < horizon_; ++k) {
    const int in_block = k % kStageBlock;
    if (in_block == 0) {
      const int end = std::min(horizon_, k + kStageBlock);
      for (int j = k; j < end; ++j) {
        // ClosedLoopSaturation's power, its saturation from the memo where it holds it.
        const double power = models::Driver2Power(driver, z.u[j](0) - z.x[j](1), z.x[j](2) * scale);
        saturations[j - k] = StageSaturation(memo, j, power);
      }
    }
    const Eigen::Vector3d& x = z.x[k];
    const double v_ref = z.u[k](0), theta = z.u[k](1);
    const models::TimeLoopState<double> state(x(0), x(1), x(2) * scale);
    const models::ClosedLoopTimePartials<double> loop = models::ClosedLoopTimeDynamicsWithPartials(
        truck_, driver, state, v_ref, theta, saturations[in_block]);
    // The residuals (StageResiduals) and the power row of their Jacobian.
    const double r0 = (x(0) - measured_s_[k]) * inverse_sigma_s;
    const double r1 = (x(1) - measured_v_[k]) * inverse_sigma_v;
    const double r3 = (v_ref - measured_vref_[k]) * inverse_sigma_vref;
    const double r4 = (theta - measured_theta_[k]) * inverse_sigma_theta;
    double r2;
    if (augmented) {
      r2 = (loop.drive.saturated_power - measured_p_[k]) * inverse_sigma_power;
      power_row(1) = loop.d_saturated_power(0) * inverse_sigma_power;
      power_row(2) = loop.d_saturated_power(1) * scale * inverse_sigma_power;
      power_row(kNx) = loop.d_saturated_power(2) * inverse_sigma_power;
      for (int j = 0; j < Np; ++j) {
        power_row(kStates + j) = driver_column[j] == 0
                                     ? loop.d_saturated_power(3) * nominal[j] * inverse_sigma_power
                                     : 0.0;
      }
    } else {
      r2 = (state(2) - measured_I_[k]) * inverse_sigma_power;
    }
    objective += r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3 + r4 * r4;
    Eigen::Map<Eigen::Matrix<double, kNw, kNw>> H(qp->hessian[k].data());
    Eigen::Map<Eigen::Matrix<double, kNw, 1>> g(qp->gradient[k].data());
    H.noalias() = power_row * power_row.transpose();
    H.diagonal() += diagonal;
    g = power_row * r2;
    g(0) += inverse_sigma_s * r0;
    g(1) += inverse_sigma_v * r1;
    g(kNx) += inverse_sigma_vref * r3;
    g(kNx + 1) += inverse_sigma_theta * r4;
    // F = x + Δt ẋ on the scaled state (Transition's operations) and its Jacobians: row i and
    // column j of ∂ẋ/∂(s, v, I) carry the scales 1/s_i and s_j, s = (1, 1, kPowerScale).
    Eigen::Map<Eigen::Matrix<double, kNx, kNx>> A(qp->A[k].data());
    Eigen::Map<Eigen::Matrix<double, kNx, kInputs>> B(qp->B[k].data());
    Eigen::Map<Eigen::Matrix<double, kNx, 1>> c(qp->c[k].data());
    c(0) = (state(0) + dt * loop.rate(0)) - z.x[k + 1](0);
    c(1) = (state(1) + dt * loop.rate(1)) - z.x[k + 1](1);
    c(2) = (state(2) + dt * loop.rate(2)) / scale - z.x[k + 1](2);
    const double row_scale[kStates] = {dt, dt, dt * inverse_scale};
    for (int i = 0; i < kStates; ++i) {
      A(i, 0) = row_scale[i] * loop.d_state(i, 0);
      A(i, 1) = row_scale[i] * loop.d_state(i, 1);
      A(i, 2) = row_scale[i] * loop.d_state(i, 2) * scale;
      for (int j = 0; j < Np; ++j) {
        A(i, kStates + j) = row_scale[i] * loop.d_driver(i, driver_column[j]) * nominal[j];
      }
      A(i, i) += 1.0;
      B(i, 0) = row_scale[i] * loop.d_input(i, 0);
      B(i, 1) = row_scale[i] * loop.d_input(i, 1);
    }
    A.template bottomRows<Np>().setZero();
    A.template bottomRightCorner<Np, Np>().setIdentity();
    B.template bottomRows<Np>().setZero();
    c.template tail<Np>().setZero();
  }
  return objective + LinearizeEnds(z, qp);
}

double DriverMheWindow::Linearize(const DriverMheVariables& z, StageQp* qp,
                                  const DriverSaturationMemo* memo) const {
  if (qp->state_size != state_size() || qp->input_size != kInputs || qp->horizon != horizon_) {
    return LinearizeGeneric(z, qp);
  }
  switch (num_parameters()) {
    case 1:
      return LinearizeFixed<1>(z, qp, memo);
    case 2:
      return LinearizeFixed<2>(z, qp, memo);
    default:
      return LinearizeFixed<3>(z, qp, memo);
  }
}

DriverMheVariables DriverMheWindow::Rollout(const Eigen::Vector3d& x0,
                                            const ParameterVector& rho) const {
  DriverMheVariables z;
  z.rho = rho;
  z.x.resize(horizon_ + 1);
  z.u.resize(horizon_);
  z.x[0] = x0;
  for (int k = 0; k < horizon_; ++k) z.u[k] = measured_input(k);
  Simulate(&z);
  return z;
}

void DriverMheWindow::Simulate(DriverMheVariables* z) const {
  for (int k = 0; k < horizon_; ++k) {
    z->x[k + 1] = Transition<double>(z->x[k], z->u[k](0), z->u[k](1), z->rho.data());
  }
}

ParameterVector DriverMheWindow::Physical(const ParameterVector& rho) const {
  return rho.cwiseProduct(nominal_values_);
}

ParameterVector DriverMheWindow::Scaled(const ParameterVector& physical) const {
  return physical.cwiseQuotient(nominal_values_);
}

}  // namespace longhaul
