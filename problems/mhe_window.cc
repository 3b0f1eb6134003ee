#include "problems/mhe_window.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "formats/errors.h"

namespace longhaul {

namespace {

ParameterVector Scaled(const std::vector<TruckParameter>& estimated, const ParameterVector& values,
                       bool to_window) {
  ParameterVector out = values;
  for (int j = 0; j < static_cast<int>(values.size()); ++j) {
    const double unit = WindowUnit(estimated[j]);
    out(j) = to_window ? values(j) / unit : values(j) * unit;
  }
  return out;
}

ParameterMatrix ScaledCovariance(const std::vector<TruckParameter>& estimated,
                                 const ParameterMatrix& values, bool to_window) {
  ParameterMatrix out = values;
  for (int i = 0; i < static_cast<int>(values.rows()); ++i) {
    for (int j = 0; j < static_cast<int>(values.cols()); ++j) {
      const double unit = WindowUnit(estimated[i]) * WindowUnit(estimated[j]);
      out(i, j) = to_window ? values(i, j) / unit : values(i, j) * unit;
    }
  }
  return out;
}

}  // namespace

ParameterVector ToWindowUnits(const std::vector<TruckParameter>& estimated,
                              const ParameterVector& physical) {
  return Scaled(estimated, physical, true);
}
ParameterVector ToPhysicalUnits(const std::vector<TruckParameter>& estimated,
                                const ParameterVector& window) {
  return Scaled(estimated, window, false);
}
ParameterMatrix CovarianceToPhysicalUnits(const std::vector<TruckParameter>& estimated,
                                          const ParameterMatrix& window) {
  return ScaledCovariance(estimated, window, false);
}
ParameterMatrix CovarianceToWindowUnits(const std::vector<TruckParameter>& estimated,
                                        const ParameterMatrix& physical) {
  return ScaledCovariance(estimated, physical, true);
}

ArrivalCost ArrivalCost::OnParameters(const ParameterVector& prior,
                                      const ParameterVector& weights) {
  const int np = static_cast<int>(prior.size());
  ArrivalCost arrival;
  arrival.mean = AugmentedVector::Zero(2 + np);
  arrival.mean.tail(np) = prior;
  arrival.information = AugmentedMatrix::Zero(2 + np, 2 + np);
  for (int j = 0; j < np; ++j) arrival.information(2 + j, 2 + j) = weights(j);
  return arrival;
}

MheWindow::MheWindow(const models::TruckParams& truck, std::vector<TruckParameter> estimated,
                     int horizon, double dt, const NoiseDeviations& sigma)
    : truck_(truck), estimated_(std::move(estimated)), horizon_(horizon), dt_(dt), sigma_(sigma) {
  if (horizon_ < 1) throw OptionError("the horizon must be at least 1 sample");
  if (!(dt_ > 0.0) || !std::isfinite(dt_)) throw OptionError("the time step must be positive");
  if (estimated_.empty() || num_parameters() > kMaxEstimated) {
    throw OptionError("estimate between 1 and 4 of m, C_roll, CdAf, W");
  }
  if (!(sigma_.s > 0.0 && sigma_.v > 0.0 && sigma_.tau > 0.0 && sigma_.theta > 0.0) ||
      !std::isfinite(sigma_.s + sigma_.v + sigma_.tau + sigma_.theta)) {
    throw OptionError("every noise deviation (--sigma) must be positive and finite");
  }
  measured_states_.assign(horizon_ + 1, Eigen::Vector2d::Zero());
  measured_inputs_.assign(horizon_, Eigen::Vector2d::Zero());
  rolling_.assign(horizon_, 1.0);
  arrival_ = ArrivalCost::OnParameters(TruckValues(), ParameterVector::Zero(num_parameters()));
}

ParameterVector MheWindow::TruckValues() const {
  ParameterVector values(num_parameters());
  for (int j = 0; j < num_parameters(); ++j) {
    values(j) = ParameterField(truck_, estimated_[j]) / WindowUnit(estimated_[j]);
  }
  return values;
}

Eigen::Vector2d MheWindow::state_weight() const {
  return {1.0 / (sigma_.s * sigma_.s), 1.0 / (sigma_.v * sigma_.v)};
}
Eigen::Vector2d MheWindow::input_weight() const {
  return {1.0 / (sigma_.tau * sigma_.tau), 1.0 / (sigma_.theta * sigma_.theta)};
}

void MheWindow::SetMeasurements(const MeasurementLog& log, std::size_t start) {
  if (start + static_cast<std::size_t>(horizon_) >= log.rows()) {
    throw InputError(log.source(), 0, 0,
                     "the window of samples " + std::to_string(start) + ".." +
                         std::to_string(start + horizon_) + " runs past the log's last sample " +
                         std::to_string(log.rows() == 0 ? 0 : log.rows() - 1) +
                         " (use a shorter --horizon or an earlier --start)");
  }
  if (log.sampling().speed != SpeedSampling::kInstant) {
    throw InputError(log.source(), 0, 0,
                     "the log's samples are step means (" + FormatSampling(log.sampling()) +
                         "); the window reads it through ModelSamples (problems/model_sampling.h)");
  }
  const auto& s = log.Column("s");
  const auto& v = log.Column("v");
  const auto& tau = log.Column("tau");
  const auto& theta = log.Column("theta");
  const std::vector<double>* rolling =
      log.Has(kRollingFractionColumn) ? &log.Column(kRollingFractionColumn) : nullptr;
  for (int k = 0; k <= horizon_; ++k) {
    measured_states_[k] = {s[start + k], v[start + k]};
    if (k < horizon_) {
      measured_inputs_[k] = {tau[start + k], theta[start + k]};
      rolling_[k] = rolling != nullptr
                        ? (*rolling)[start + k]
                        : RollingFraction(v[start + k], v[start + k + 1], models::kStandstillSpeed);
    }
  }
}

void MheWindow::SetMeasurements(const std::vector<Eigen::Vector2d>& states,
                                const std::vector<Eigen::Vector2d>& inputs,
                                const std::vector<double>& rolling) {
  if (states.size() != measured_states_.size() || inputs.size() != measured_inputs_.size() ||
      (!rolling.empty() && rolling.size() != rolling_.size())) {
    throw std::invalid_argument("MheWindow::SetMeasurements: sizes do not match the horizon");
  }
  measured_states_ = states;
  measured_inputs_ = inputs;
  if (rolling.empty()) {
    rolling_.assign(rolling_.size(), 1.0);
  } else {
    rolling_ = rolling;
  }
}

void MheWindow::SetArrival(const ArrivalCost& arrival) {
  if (arrival.mean.size() != 2 + num_parameters() ||
      arrival.information.rows() != 2 + num_parameters() ||
      arrival.information.cols() != 2 + num_parameters()) {
    throw std::invalid_argument("MheWindow::SetArrival: size does not match the parameters");
  }
  arrival_ = arrival;
}

double MheWindow::Objective(const MheVariables& z) const {
  const Eigen::Vector2d qx = state_weight();
  const Eigen::Vector2d qu = input_weight();
  double cost = 0.0;
  for (int k = 0; k <= horizon_; ++k) {
    const Eigen::Vector2d dx = z.x[k] - measured_states_[k];
    cost += qx(0) * dx(0) * dx(0) + qx(1) * dx(1) * dx(1);
    if (k < horizon_) {
      const Eigen::Vector2d du = z.u[k] - measured_inputs_[k];
      cost += qu(0) * du(0) * du(0) + qu(1) * du(1) * du(1);
    }
  }
  AugmentedVector xi(2 + num_parameters());
  xi << z.x[0], z.rho;
  const AugmentedVector deviation = xi - arrival_.mean;
  cost += deviation.dot(arrival_.information * deviation);
  return cost;
}

double MheWindow::MaxDefect(const MheVariables& z) const {
  double worst = 0.0;
  const models::TruckParams truck = TruckWith<double>(z.rho.data());
  for (int k = 0; k < horizon_; ++k) {
    // F_k of StageTransition (x + Δt·(v, φ_k v̇)) with the slope's sine and cosine of
    // models::SlopeSinCos.
    const double v = z.x[k](1);
    const models::SinCos<double> slope = models::SlopeSinCos(z.u[k](1));
    const double a =
        rolling_[k] * models::TruckAccelerationOnSlope(truck, v, z.u[k](0), slope.cos, slope.sin);
    worst = std::max({worst, std::abs((z.x[k](0) + dt_ * v) - z.x[k + 1](0)),
                      std::abs((v + dt_ * a) - z.x[k + 1](1))});
  }
  return worst;
}

template <int Np>
void MheWindow::LinearizeFixed(const MheVariables& z, WindowQp* qp) const {
  qp->horizon = horizon_;
  qp->num_parameters = Np;
  qp->state_weight = state_weight();
  qp->input_weight = input_weight();
  const models::TruckParams truck = TruckWith<double>(z.rho.data());
  // Which partial derivative of v̇ is column j of E: 0 C_roll, 1 CdAf, 2 W, 3 m (the window's
  // variable m / kMassUnit: ∂v̇/∂m times kMassUnit).
  int partial[Np];
  for (int j = 0; j < Np; ++j) {
    partial[j] = estimated_[j] == TruckParameter::kRollingResistance ? 0
                 : estimated_[j] == TruckParameter::kDragArea        ? 1
                 : estimated_[j] == TruckParameter::kWind            ? 2
                                                                     : 3;
  }
  for (int k = 0; k < horizon_; ++k) {
    const double v = z.x[k](1);
    // (2.4s): v̇ and its partials scale with the stage's rolling fraction φ_k.
    const double phi = rolling_[k];
    models::TruckAccelerationPartials<double> a =
        models::TruckAccelerationWithPartials(truck, v, z.u[k](0), z.u[k](1));
    a.value *= phi;
    a.d_v *= phi;
    a.d_tau *= phi;
    a.d_theta *= phi;
    a.d_C_roll *= phi;
    a.d_CdAf *= phi;
    a.d_W *= phi;
    a.d_m *= phi;
    StageLinearization& stage = qp->dynamics[k];
    // F = x + Δt·(v, φ v̇) (EulerStep of TruckDynamicsRolling, as StageTransition): A = I + …
    stage.A(0, 0) = 1.0;
    stage.A(0, 1) = dt_;
    stage.A(1, 0) = 0.0;
    stage.A(1, 1) = 1.0 + dt_ * a.d_v;
    stage.B(0, 0) = 0.0;
    stage.B(0, 1) = 0.0;
    stage.B(1, 0) = dt_ * a.d_tau;
    stage.B(1, 1) = dt_ * a.d_theta;
    stage.E.resize(2, Np);
    const double d_rho[4] = {a.d_C_roll, a.d_CdAf, a.d_W, a.d_m * kMassUnit};
    for (int j = 0; j < Np; ++j) {
      stage.E(0, j) = 0.0;
      stage.E(1, j) = dt_ * d_rho[partial[j]];
    }
    stage.defect(0) = (z.x[k](0) + dt_ * v) - z.x[k + 1](0);
    stage.defect(1) = (v + dt_ * a.value) - z.x[k + 1](1);
    qp->input_gradient[k] = qp->input_weight.cwiseProduct(z.u[k] - measured_inputs_[k]);
  }
  for (int k = 0; k <= horizon_; ++k) {
    qp->state_gradient[k] = qp->state_weight.cwiseProduct(z.x[k] - measured_states_[k]);
  }
  AugmentedVector xi(2 + Np);
  xi << z.x[0], z.rho;
  qp->arrival_information = arrival_.information;
  qp->arrival_gradient = arrival_.information * (xi - arrival_.mean);
}

void MheWindow::Linearize(const MheVariables& z, WindowQp* qp) const {
  switch (num_parameters()) {
    case 1:
      return LinearizeFixed<1>(z, qp);
    case 2:
      return LinearizeFixed<2>(z, qp);
    case 3:
      return LinearizeFixed<3>(z, qp);
    default:
      return LinearizeFixed<4>(z, qp);
  }
}

MheVariables MheWindow::InitialGuess() const {
  MheVariables z;
  z.x = measured_states_;
  z.u = measured_inputs_;
  z.rho = arrival_.mean.tail(num_parameters());
  return z;
}

WindowQp MheWindow::MakeQp() const {
  WindowQp qp;
  qp.horizon = horizon_;
  qp.num_parameters = num_parameters();
  qp.dynamics.resize(horizon_);
  for (StageLinearization& stage : qp.dynamics) stage.E.setZero(2, num_parameters());
  qp.state_gradient.assign(horizon_ + 1, Eigen::Vector2d::Zero());
  qp.input_gradient.assign(horizon_, Eigen::Vector2d::Zero());
  qp.arrival_information = AugmentedMatrix::Zero(2 + num_parameters(), 2 + num_parameters());
  qp.arrival_gradient = AugmentedVector::Zero(2 + num_parameters());
  return qp;
}

}  // namespace longhaul
