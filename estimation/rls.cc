// RLS with multiple forgetting on the linear-in-parameters form of (2.4) (see
// estimation/baseline_estimators.h for the regression, the acceleration and how W enters).
#include <ceres/jet.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "estimation/baseline_estimators.h"
#include "formats/errors.h"

namespace longhaul {
namespace {

constexpr double kDefaultPriorWeight = 0.5;  // Table 6.2's q_A
// The nuisance unknown's prior deviation, in multiples of its delta-method deviation: weak, so
// that the data decide it.
constexpr double kNuisancePriorScale = 10.0;
constexpr int kMaxUnknowns = kMaxEstimated + 1;  // (1/M), C, CdAf, CdAf·W, CdAf·W² (nuisance)
using UnknownVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnknowns, 1>;
using UnknownMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnknowns, kMaxUnknowns>;
using Clock = std::chrono::steady_clock;

// Which unknowns the estimated subset needs, and where they sit in β. With the mass estimated
// (`normalized`), the regression is (2.4) divided by M (see the header): β = (1/M, C_roll·m/M,
// CdAf/M, CdAf·W/M, CdAf·W²/M), each present as the subset needs.
struct Layout {
  int mass = -1, c = -1, a = -1, aw = -1, nuisance = -1;  // indices in β, −1 if absent
  int rho_m = -1, rho_c = -1, rho_a = -1, rho_w = -1;     // indices in ρ
  int size = 0;
  bool lumped = false;      // CdAf·W²·φ_AW2 lumped into C_roll's coefficient
  bool normalized = false;  // the mass is estimated: the form divided by M
};

Layout MakeLayout(const std::vector<TruckParameter>& estimated) {
  Layout l;
  for (int j = 0; j < static_cast<int>(estimated.size()); ++j) {
    if (estimated[j] == TruckParameter::kMass) l.rho_m = j;
    if (estimated[j] == TruckParameter::kRollingResistance) l.rho_c = j;
    if (estimated[j] == TruckParameter::kDragArea) l.rho_a = j;
    if (estimated[j] == TruckParameter::kWind) l.rho_w = j;
  }
  if (l.rho_m >= 0) {
    l.normalized = true;
    l.mass = l.size++;
  }
  if (l.rho_c >= 0) l.c = l.size++;
  if (l.rho_a >= 0) l.a = l.size++;
  if (l.rho_w >= 0) {
    l.aw = l.size++;
    if (l.rho_c >= 0) {
      l.lumped = true;
    } else {
      l.nuisance = l.size++;
    }
  }
  return l;
}

// The parameter values (estimated from ρ, physical units, the others from the truck).
template <typename T>
void Values(const Layout& l, const models::TruckParams& truck, const T* rho, T* m, T* c, T* a,
            T* w) {
  *m = l.rho_m >= 0 ? rho[l.rho_m] : T(truck.m);
  *c = l.rho_c >= 0 ? rho[l.rho_c] : T(truck.C_roll);
  *a = l.rho_a >= 0 ? rho[l.rho_a] : T(truck.CdAf);
  *w = l.rho_w >= 0 ? rho[l.rho_w] : T(truck.W);
}

// β = T(ρ), with κ = φ_AW2/φ_C at θ = 0 (normalized: at m = 1, so κ = ½ρ_a/g).
template <typename T>
void Forward(const Layout& l, const models::TruckParams& truck, double kappa, const T* rho,
             T* beta) {
  T m, c, a, w;
  Values(l, truck, rho, &m, &c, &a, &w);
  // The known form divides by nothing; the normalized one by M = m + J/r².
  const T inverse_mass =
      l.normalized ? T(1.0) / (m + T(truck.J_wheel / (truck.r_wheel * truck.r_wheel))) : T(1.0);
  const T rolling = l.normalized ? c * m * inverse_mass : c;
  if (l.mass >= 0) beta[l.mass] = inverse_mass;
  if (l.c >= 0) beta[l.c] = l.lumped ? rolling + a * w * w * T(kappa) * inverse_mass : rolling;
  if (l.a >= 0) beta[l.a] = a * inverse_mass;
  if (l.aw >= 0) beta[l.aw] = a * w * inverse_mass;
  if (l.nuisance >= 0) beta[l.nuisance] = a * w * w * inverse_mass;
}

// ρ = T⁻¹(β) (the nuisance unknown is not needed).
template <typename T>
void Inverse(const Layout& l, const models::TruckParams& truck, double kappa, const T* beta,
             T* rho) {
  const double wheel = truck.J_wheel / (truck.r_wheel * truck.r_wheel);
  const T equivalent_mass = l.normalized ? T(1.0) / beta[l.mass] : T(1.0);
  const T m = l.normalized ? equivalent_mass - T(wheel) : T(truck.m);
  const T a = l.a >= 0 ? beta[l.a] * equivalent_mass : T(truck.CdAf);
  const T w = l.aw >= 0 ? beta[l.aw] * equivalent_mass / a : T(truck.W);
  if (l.rho_m >= 0) rho[l.rho_m] = m;
  if (l.rho_a >= 0) rho[l.rho_a] = a;
  if (l.rho_w >= 0) rho[l.rho_w] = w;
  if (l.rho_c >= 0) {
    const T rolling = l.lumped ? beta[l.c] - a * w * w * T(kappa) / equivalent_mass : beta[l.c];
    rho[l.rho_c] = l.normalized ? rolling * equivalent_mass / m : rolling;
  }
}

// ResistanceForce with C_roll = c, CdAf = a, W = w (and the truck's m).
double Resistance(models::TruckParams p, double c, double a, double w, double v, double theta) {
  p.C_roll = c;
  p.CdAf = a;
  p.W = w;
  return models::ResistanceForce(p, v, theta);
}

}  // namespace

bool RlsOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!EstimatedAndInitialAreValid(estimated, initial, why)) return false;
  const int np = static_cast<int>(estimated.size());
  if (prior_weight.size() != 0 &&
      (prior_weight.size() != np || !(prior_weight.array() > 0.0).all() ||
       !prior_weight.allFinite())) {
    return fail("RLS needs a positive, finite prior weight (--arrival-weight) per parameter");
  }
  if (window < 1) return fail("the RLS window must be at least 1 sample");
  if (forgetting.size() != 0 && (forgetting.size() != np || !(forgetting.array() > 0.0).all() ||
                                 !(forgetting.array() <= 1.0).all())) {
    return fail("one forgetting factor in (0, 1] per estimated parameter");
  }
  if (!(sigma.s > 0.0 && sigma.v > 0.0 && sigma.tau > 0.0 && sigma.theta > 0.0)) {
    return fail("the noise deviations must be positive");
  }
  return true;
}

MheResult RunRls(const MeasurementLog& data, const models::TruckParams& truck,
                 const RlsOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  const MeasurementLog log = ModelSamples(data);  // the model's sampling and φ_k (issue 21)
  const std::size_t window = static_cast<std::size_t>(options.window);
  if (log.rows() < window + 1) {
    throw InputError(log.source(), 0, 0,
                     "the log has " + std::to_string(log.rows()) +
                         " samples, fewer than one RLS window of " + std::to_string(window) +
                         " + 1");
  }
  const int np = static_cast<int>(options.estimated.size());
  const Layout layout = MakeLayout(options.estimated);
  const int nb = layout.size;
  const double dt = log.dt();
  const double wheel = truck.J_wheel / (truck.r_wheel * truck.r_wheel);
  const auto& t = log.Column("t");
  const auto& v = log.Column("v");
  const auto& tau = log.Column("tau");
  const auto& theta = log.Column("theta");
  const auto& rolling = log.Column(kRollingFractionColumn);

  // The truck of the regressors: with the mass estimated, per unit mass (m = 1; the coefficients
  // carry m/M), else the truck itself. Differences of resistances cancel the gravity term.
  models::TruckParams unit = truck;
  if (layout.normalized) unit.m = 1.0;
  // The truck whose resistance is the known part: the estimated contributions removed (C_roll → 0;
  // CdAf → 0 if estimated; W → 0 if estimated, leaving CdAf·½ρ_a v²).
  models::TruckParams known = truck;
  if (layout.rho_c >= 0) known.C_roll = 0.0;
  if (layout.rho_a >= 0) known.CdAf = 0.0;
  if (layout.rho_w >= 0) known.W = 0.0;
  // Normalized: the known gravity and rolling per unit mass, and the known air drag.
  models::TruckParams gravity = known;
  gravity.m = 1.0;
  gravity.CdAf = 0.0;
  models::TruckParams air = known;
  air.m = 0.0;
  const double kappa = (Resistance(unit, 0, 1, 1, 0, 0) + Resistance(unit, 0, 1, -1, 0, 0) -
                        2.0 * Resistance(unit, 0, 1, 0, 0, 0)) /
                       2.0 / (Resistance(unit, 1, 0, 0, 0, 0) - Resistance(unit, 0, 0, 0, 0, 0));
  // The known form: M·(v_k − v_{k−L})/(LΔt) leaves the left side; the normalized form:
  // (v_k − v_{k−L})/(LΔt) joins it, and the regressors of the unknowns other than 1/M change sign.
  const double mass = layout.normalized ? -1.0 : models::EquivalentMass(truck);
  const double sign = layout.normalized ? -1.0 : 1.0;

  // The per-transition left side and regressors of a rolling truck.
  auto row_unscaled = [&](std::size_t j, double* y, double* phi) {
    if (layout.normalized) {
      *y = models::ResistanceForce(gravity, v[j], theta[j]);
      phi[layout.mass] =
          tau[j] / truck.r_wheel + wheel * *y - models::ResistanceForce(air, v[j], theta[j]);
    } else {
      *y = mass * models::TruckAcceleration(known, v[j], tau[j], theta[j]);
    }
    const double g0 = Resistance(unit, 0, 0, 0, v[j], theta[j]);
    const double w = layout.rho_w >= 0 ? 0.0 : truck.W;
    if (layout.c >= 0) phi[layout.c] = sign * (Resistance(unit, 1, 0, 0, v[j], theta[j]) - g0);
    if (layout.a >= 0) phi[layout.a] = sign * (Resistance(unit, 0, 1, w, v[j], theta[j]) - g0);
    if (layout.aw >= 0) {
      phi[layout.aw] =
          sign *
          (Resistance(unit, 0, 1, 1, v[j], theta[j]) - Resistance(unit, 0, 1, -1, v[j], theta[j])) /
          2.0;
    }
    if (layout.nuisance >= 0) {
      phi[layout.nuisance] = sign * ((Resistance(unit, 0, 1, 1, v[j], theta[j]) +
                                      Resistance(unit, 0, 1, -1, v[j], theta[j])) /
                                         2.0 -
                                     Resistance(unit, 0, 1, 0, v[j], theta[j]));
    }
  };  // The per-transition left side and regressors, both times the transition's rolling fraction
  // φ_j (2.4s: M (v_{j+1} − v_j)/Δt = φ_j (τ_j/r − R_j)), so a standing transition adds nothing.
  auto row = [&](std::size_t j, double* y, double* phi) {
    row_unscaled(j, y, phi);
    *y *= rolling[j];
    for (int i = 0; i < nb; ++i) phi[i] *= rolling[j];
  };

  // Prior: β̄ = T(ρ̄), P = J_T diag(1/q_A) J_Tᵀ (q_A in window units: physical variance
  // WindowUnit²/q_A), the nuisance widened.
  ParameterVector initial(np);
  for (int j = 0; j < np; ++j) {
    initial(j) = options.initial.size() == np ? options.initial(j)
                                              : ParameterField(truck, options.estimated[j]);
  }
  ParameterVector prior_variance = options.prior_weight.size() == np
                                       ? ParameterVector(options.prior_weight.cwiseInverse())
                                       : ParameterVector::Constant(np, 1.0 / kDefaultPriorWeight);
  for (int j = 0; j < np; ++j) prior_variance(j) *= std::pow(WindowUnit(options.estimated[j]), 2);
  using Jet4 = ceres::Jet<double, kMaxEstimated>;
  Jet4 rho_jet[kMaxEstimated], beta_jet[kMaxUnknowns];
  for (int j = 0; j < np; ++j) rho_jet[j] = Jet4(initial(j), j);
  Forward(layout, truck, kappa, rho_jet, beta_jet);
  UnknownVector beta(nb);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnknowns, kMaxEstimated> forward(nb,
                                                                                                np);
  for (int i = 0; i < nb; ++i) {
    beta(i) = beta_jet[i].a;
    for (int j = 0; j < np; ++j) forward(i, j) = beta_jet[i].v(j);
  }

  // σ_e² of a row: the speed difference, and the τ and θ noise averaged over L transitions
  // (normalized: through the left side and the regressor of 1/M at the prior's 1/M).
  using Jet2 = ceres::Jet<double, 2>;
  const Jet2 tau0(tau[0], 0), theta0(theta[0], 1);
  Jet2 y0;
  if (layout.normalized) {
    const Jet2 g0 = models::ResistanceForce(gravity.Cast<Jet2>(), Jet2(v[0]), theta0);
    y0 = g0 - Jet2(beta(layout.mass)) * (tau0 / Jet2(truck.r_wheel) + Jet2(wheel) * g0);
  } else {
    y0 = Jet2(mass) * models::TruckAcceleration(known.Cast<Jet2>(), Jet2(v[0]), tau0, theta0);
  }
  const double speed_term = std::abs(mass) * options.sigma.v / (static_cast<double>(window) * dt);
  const double error_variance =
      2.0 * speed_term * speed_term +
      (std::pow(y0.v(0) * options.sigma.tau, 2) + std::pow(y0.v(1) * options.sigma.theta, 2)) /
          static_cast<double>(window);

  UnknownMatrix p = forward * prior_variance.asDiagonal() * forward.transpose();
  if (layout.nuisance >= 0) {
    const int i = layout.nuisance;
    const double deviation = std::sqrt(p(i, i)) + std::abs(beta(i)) + 1.0;
    p.row(i).setZero();
    p.col(i).setZero();
    p(i, i) = std::pow(kNuisancePriorScale * deviation, 2);
  }
  // Λ^{-1/2} per unknown; the nuisance takes the smallest λ.
  UnknownVector inflate = UnknownVector::Ones(nb);
  if (options.forgetting.size() == np) {
    const int from_rho[] = {layout.rho_m, layout.rho_c, layout.rho_a, layout.rho_w};
    const int in_beta[] = {layout.mass, layout.c, layout.a, layout.aw};
    for (int q = 0; q < 4; ++q) {
      if (in_beta[q] >= 0) inflate(in_beta[q]) = 1.0 / std::sqrt(options.forgetting(from_rho[q]));
    }
    if (layout.nuisance >= 0) {
      inflate(layout.nuisance) = 1.0 / std::sqrt(options.forgetting.minCoeff());
    }
  }

  MheResult result;
  result.samples.reserve(log.rows() - window);
  const auto run_begin = Clock::now();
  double y_sum = 0.0;
  UnknownVector phi_sum = UnknownVector::Zero(nb);
  double y_j;
  double phi_j[kMaxUnknowns];
  for (std::size_t j = 0; j < window; ++j) {
    row(j, &y_j, phi_j);
    y_sum += y_j;
    for (int i = 0; i < nb; ++i) phi_sum(i) += phi_j[i];
  }
  for (std::size_t k = window; k < log.rows(); ++k) {
    const auto begin = Clock::now();
    if (k > window) {  // slide: add transition k−1, drop transition k−1−L
      row(k - 1, &y_j, phi_j);
      y_sum += y_j;
      for (int i = 0; i < nb; ++i) phi_sum(i) += phi_j[i];
      row(k - 1 - window, &y_j, phi_j);
      y_sum -= y_j;
      for (int i = 0; i < nb; ++i) phi_sum(i) -= phi_j[i];
    }
    const double inverse_length = 1.0 / static_cast<double>(window);
    const double y = (y_sum - mass * (v[k] - v[k - window]) / dt) * inverse_length;
    const UnknownVector phi = phi_sum * inverse_length;
    p = inflate.asDiagonal() * p * inflate.asDiagonal();
    const UnknownVector p_phi = p * phi;
    const double denominator = error_variance + phi.dot(p_phi);
    const UnknownVector gain = p_phi / denominator;
    const UnknownVector next_beta = beta + gain * (y - phi.dot(beta));
    UnknownMatrix next_p = p - gain * p_phi.transpose();
    next_p = 0.5 * (next_p + next_p.transpose());
    MheSample sample;
    sample.t = t[k];
    sample.status = SolverStatus::kConverged;
    if (next_beta.allFinite() && next_p.allFinite() && denominator > 0.0) {
      beta = next_beta;
      p = next_p;
    } else {
      sample.status = SolverStatus::kNonFinite;
      ++result.failed_steps;
      if (result.first_failure.empty()) {
        result.first_failure = "t = " + std::to_string(t[k]) + " s: non-finite RLS update";
      }
    }
    // ρ and its covariance by the delta method.
    Jet4 beta_in[kMaxUnknowns], rho_out[kMaxEstimated];
    for (int i = 0; i < nb; ++i) beta_in[i] = Jet4(beta(i));
    Inverse(layout, truck, kappa, beta_in, rho_out);
    // The Jacobian ∂ρ/∂β, column by column (β has up to 4 entries, the Jet 3 slots: two passes).
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxEstimated, kMaxUnknowns> inverse(
        np, nb);
    for (int first = 0; first < nb; first += kMaxEstimated) {
      for (int i = 0; i < nb; ++i) {
        beta_in[i] = Jet4(beta(i));
        if (i >= first && i < first + kMaxEstimated) beta_in[i].v(i - first) = 1.0;
      }
      Inverse(layout, truck, kappa, beta_in, rho_out);
      for (int j = 0; j < np; ++j) {
        for (int i = first; i < std::min(nb, first + kMaxEstimated); ++i) {
          inverse(j, i) = rho_out[j].v(i - first);
        }
      }
    }
    sample.estimate.resize(np);
    for (int j = 0; j < np; ++j) sample.estimate(j) = rho_out[j].a;
    sample.covariance = inverse * p * inverse.transpose();
    sample.deviation = sample.covariance.diagonal().cwiseSqrt();
    sample.step_time_us = std::chrono::duration<double, std::micro>(Clock::now() - begin).count();
    result.samples.push_back(sample);
  }
  result.total_time_us =
      std::chrono::duration<double, std::micro>(Clock::now() - run_begin).count();
  return result;
}

}  // namespace longhaul
