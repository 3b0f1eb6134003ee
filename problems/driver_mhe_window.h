// One window of the closed-loop driver identification (Section 4.2.2, (4.18)–(4.23)), defined
// without solving it.
//
// Samples k = K..K+N of the log, N = horizon. Closed loop #2 in time (4.18), forward Euler (2.5)
// with the log's Δt, the smooth saturation (4.17):
//   x = (s, v, I),  u = (v_ref, θ),  e = v_ref − v,  p = K_p e + I,
//   x_{k+1} = F(x_k, u_k, ρ) = x_k + Δt·(v, v̇(p_sat(p), θ), K_i e + (p_sat(p) − p)/K_b)   (4.18)
// with ρ ⊆ {K_p, K_i, K_b} constant over the window (stored once: (4.21)'s ρ_{k+1} = ρ_k) and the
// others at the driver's values. Decision variables z: x_k (k = 0..N), u_k (k < N), ρ.
//
// Objective, two methods (σ the measurement deviations, A the arrival cost on ξ_0 = (x_0, ρ)):
//  - kThesis (4.19)–(4.23): the integrator is "measured" by I^m, constructed from the measured
//    speed error and the arrival parameters (DriverMheData::ExtendThesisIntegrator):
//      J = Σ_{k<N} [(s_k−s^m_k)²/σ_s² + (v_k−v^m_k)²/σ_v² + (I_k−I^m_k)²/σ_I²
//                   + (v_ref,k−v_ref^m_k)²/σ_vref² + (θ_k−θ^m_k)²/σ_θ²]
//          + (s_N−s^m_N)²/σ_s² + (v_N−v^m_N)²/σ_v² + (I_N−I^m_N)²/σ_I² + A(ξ_0)
//  - kAugmented (Section 7.4): I is an unmeasured state; the measured wheel power enters instead,
//      J = Σ_{k<N} [(s_k−s^m_k)²/σ_s² + (v_k−v^m_k)²/σ_v² + (p_sat(p_k)−p^m_k)²/σ_p²
//                   + (v_ref,k−v_ref^m_k)²/σ_vref² + (θ_k−θ^m_k)²/σ_θ²]
//          + (s_N−s^m_N)²/σ_s² + (v_N−v^m_N)²/σ_v² + A(ξ_0)
//    and the arrival cost A carries the information on I (and on ρ) from window to window.
// A(ξ_0) = (ξ_0 − ξ̄)ᵀ Π (ξ_0 − ξ̄).
//
// Scaling. The variables are stored scaled so that the subproblem is well conditioned: I in
// units of kPowerScale, each parameter relative to its nominal value (ρ_j = K_j / K_j,nominal,
// so the nominal driver is ρ = 1). Arrival means and informations are in these scaled units.
//
// Linearize() fills the stage QP (stage_qp.h): the Gauss-Newton Hessian J_kᵀJ_k of the stage
// residuals (dense: the power residual couples v, I, v_ref and K_p), the gradient, and the
// dynamics, all from automatic differentiation (ceres::Jet) of the templated closed loop in
// models/closed_loop.h. LinearizeGeneric() is the run-time sized form (a Jet of 8 derivatives),
// kept as the reference of Linearize()'s fixed-size one (issue 14).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "formats/measurement_log.h"
#include "models/closed_loop.h"
#include "models/integrators.h"
#include "models/truck.h"
#include "problems/mhe_window.h"
#include "problems/stage_qp.h"

namespace longhaul {

enum class DriverMheMethod {
  kThesis,     // (4.19)–(4.23): constructed integrator measurement
  kAugmented,  // I unmeasured, measured power in the objective (Section 7.4)
};
const char* DriverMheMethodName(DriverMheMethod method);
// "thesis" / "augmented"; throws OptionError naming the allowed values.
DriverMheMethod ParseDriverMheMethod(const std::string& name);

enum class DriverParameter { kKp, kKi, kKb };
// At most these three are estimated (the truck's kMaxEstimated, which sizes ParameterVector, is 4).
inline constexpr int kMaxDriverEstimated = 3;
const char* DriverParameterName(DriverParameter parameter);  // "Kp", "Ki", "Kb"
// Throws OptionError naming the allowed values.
DriverParameter ParseDriverParameter(const std::string& name);
// The driver's field of one parameter (for any scalar: double, ceres::Jet).
template <typename T>
T& DriverParameterField(models::BasicDriverParams<T>& driver, DriverParameter parameter) {
  switch (parameter) {
    case DriverParameter::kKp:
      return driver.Kp;
    case DriverParameter::kKi:
      return driver.Ki;
    case DriverParameter::kKb:
      break;
  }
  return driver.Kb;
}
template <typename T>
const T& DriverParameterField(const models::BasicDriverParams<T>& driver,
                              DriverParameter parameter) {
  return DriverParameterField(const_cast<models::BasicDriverParams<T>&>(driver), parameter);
}

// The measurement deviations behind the weights 1/σ².
struct DriverMheSigma {
  double s = 7.0;         // position [m] (Table 6.3)
  double v = 0.5;         // speed [m/s] (Table 6.3)
  double p = 2000.0;      // wheel power [W] (the constructed data's power noise)
  double vref = 0.01;     // reference speed [m/s] (known from the map: a tight weight)
  double theta = 1.7e-3;  // road slope [rad] (Table 6.3)
  double I = 2000.0;      // the thesis method's constructed integrator [W]

  bool IsValid(std::string* why) const;

  // The deviations of constructed driver data (problems/driver_data.h): the given speed noise,
  // and θ and v_ref, which are exact there, weighted far above anything that matters (1e-5 rad
  // moves v by 1e-5 m/s per step; 1e-4 m/s of v_ref is 76 W of power); the rest the defaults.
  static DriverMheSigma ForConstructedData(double speed_noise);
};

// The driver-identification columns of a log (t, s, v, p, vref, theta) and the thesis method's
// constructed integrator measurement.
struct DriverMheData {
  double dt = 0.0;
  std::vector<double> t, s, v, p, vref, theta;
  // I^m_k of (4.22), filled up to `integrator_rows` by ExtendThesisIntegrator.
  std::vector<double> integrator;
  std::size_t integrator_rows = 0;

  // Reads the columns; throws InputError naming the log if one is missing.
  static DriverMheData FromLog(const MeasurementLog& log);
  std::size_t rows() const { return t.size(); }

  // (4.22)–(4.23): extends I^m up to row `rows` (exclusive) with the driver `arrival` (the
  // arrival parameters K̄ of the previous window):
  //   I^m_{k+1} = I^m_k + Δt (K̄_i e^m_k + (p_sat(p) − p)/K̄_b),  p = K̄_p e^m_k + I^m_k,
  // starting, at row 0, from (5.9): I^m_0 = p^m_0 − K̄_p e^m_0.
  void ExtendThesisIntegrator(std::size_t rows, const models::DriverParams& arrival);
};

// The decision variables of one window, scaled (see above).
struct DriverMheVariables {
  std::vector<Eigen::Vector3d> x;  // (s_k, v_k, I_k / kPowerScale), k = 0..N
  std::vector<Eigen::Vector2d> u;  // (v_ref,k, θ_k), k = 0..N−1
  ParameterVector rho;             // K_j / K_j,nominal
};

// A(ξ_0) on ξ_0 = (x_0, ρ), scaled.
struct DriverArrival {
  StageStateVector mean;
  StageStateMatrix information;
};

// The smooth saturation (4.17) sat_a(p_k) and its slope at the driver's power p_k of each stage of
// the iterate that DriverMheWindow::ObjectiveAndMaxDefect last evaluated, for the next Linearize
// (issue 14): the real-time iteration's end-of-step evaluation is at the point where the next
// step linearizes, stage k at stage k or, after the runner's shift by one sample, at k − 1. An
// entry is used only where its power equals the stage's bit for bit (and p_max and a the
// window's), so a stale memo costs a comparison and never changes a result: sat_a is a function
// of p alone.
struct DriverSaturationMemo {
  double p_max = 0.0;
  double smoothness = 0.0;
  std::vector<double> power;
  std::vector<models::SaturationWithSlope<double>> saturation;
};

class DriverMheWindow {
 public:
  static constexpr double kPowerScale = 1.0e4;  // [W] per unit of the scaled I
  static constexpr int kStates = 3;
  static constexpr int kInputs = 2;
  static constexpr int kStageResiduals = 5;

  // `nominal` gives the fixed parameters (p_max, smoothness a, and those not estimated) and the
  // scale of the estimated ones. Throws OptionError on a horizon < 1, dt ≤ 0, invalid σ, a
  // nominal gain that is not positive, or no or repeated parameters.
  DriverMheWindow(const models::TruckParams& truck, const models::DriverParams& nominal,
                  std::vector<DriverParameter> estimated, DriverMheMethod method, int horizon,
                  double dt, const DriverMheSigma& sigma);

  // Rows start..start+N of `data` as the measurements (for kThesis, I^m must reach them).
  // Throws InputError if the window runs past the data. Allocates nothing.
  void SetMeasurements(const DriverMheData& data, std::size_t start);
  void SetArrival(const DriverArrival& arrival) { arrival_ = arrival; }

  // The driver with the scaled parameters ρ substituted.
  template <typename T>
  models::BasicDriverParams<T> Driver(const T* rho) const {
    models::BasicDriverParams<T> driver = nominal_.Cast<T>();
    for (int j = 0; j < num_parameters(); ++j) {
      DriverParameterField(driver, estimated_[j]) = rho[j] * T(nominal_values_(j));
    }
    return driver;
  }

  // F of (4.18): one forward Euler step on the scaled state, with sin θ and cos θ from
  // models::SlopeSinCos (the linearization's closed form uses them too: issue 14).
  template <typename T>
  Eigen::Matrix<T, 3, 1> Transition(const Eigen::Matrix<T, 3, 1>& x, const T& v_ref, const T& theta,
                                    const T* rho) const {
    return Transition(truck_.Cast<T>(), Driver(rho), x, v_ref, theta);
  }
  // The same with the truck in T and the driver of Driver(ρ) given: the casts done once for many
  // stages (Linearize).
  template <typename T>
  Eigen::Matrix<T, 3, 1> Transition(const models::BasicTruckParams<T>& truck,
                                    const models::BasicDriverParams<T>& driver,
                                    const Eigen::Matrix<T, 3, 1>& x, const T& v_ref,
                                    const T& theta) const {
    const models::TimeLoopState<T> state(x(0), x(1), x(2) * T(kPowerScale));
    const models::SinCos<T> slope = models::SlopeSinCos(theta);
    const models::TimeLoopState<T> next = models::EulerStep(
        [&](double, const models::TimeLoopState<T>& y) {
          models::DriverOutput<T> drive;
          return models::ClosedLoopTimeDynamicsOnSlope(truck, driver, models::DriverModel::kModel2,
                                                       models::Saturation::kSmooth, y, v_ref, slope,
                                                       &drive);
        },
        state, dt_);
    return {next(0), next(1), next(2) / T(kPowerScale)};
  }

  // The weighted stage residuals r_k (kStageResiduals of them), J = Σ‖r_k‖² + ….
  template <typename T>
  void StageResiduals(int k, const Eigen::Matrix<T, 3, 1>& x, const T& v_ref, const T& theta,
                      const T* rho, T* r) const {
    StageResiduals(k, Driver(rho), x, v_ref, theta, r);
  }
  // The same with the driver of Driver(ρ) given.
  template <typename T>
  void StageResiduals(int k, const models::BasicDriverParams<T>& driver,
                      const Eigen::Matrix<T, 3, 1>& x, const T& v_ref, const T& theta, T* r) const {
    r[0] = (x(0) - T(measured_s_[k])) / T(sigma_.s);
    r[1] = (x(1) - T(measured_v_[k])) / T(sigma_.v);
    if (method_ == DriverMheMethod::kAugmented) {
      const T power = models::Driver2Power(driver, T(v_ref - x(1)), T(x(2) * T(kPowerScale)));
      const T delivered = models::SaturatePower(driver, power, models::Saturation::kSmooth);
      r[2] = (delivered - T(measured_p_[k])) / T(sigma_.p);
    } else {
      r[2] = (x(2) * T(kPowerScale) - T(measured_I_[k])) / T(sigma_.I);
    }
    r[3] = (v_ref - T(measured_vref_[k])) / T(sigma_.vref);
    r[4] = (theta - T(measured_theta_[k])) / T(sigma_.theta);
  }
  // The terminal residuals: s and v, and I for kThesis (the rest are zero).
  int TerminalResiduals(const Eigen::Vector3d& x, double* r) const;

  // J(z), not halved.
  double Objective(const DriverMheVariables& z) const;
  // max_k ‖x_{k+1} − F(x_k, u_k, ρ)‖∞ (scaled units).
  double MaxDefect(const DriverMheVariables& z) const;
  // Both in one pass over the stages, one evaluation of the closed loop per stage (the RTI step's
  // summary, issue 14): MaxDefect(z) exactly (the same operations), and Objective(z) up to the
  // rounding of the residuals, which are multiplied by 1/σ here instead of divided by σ.
  // With `memo`, the stages' saturations are kept in it (sized on the first call of a horizon).
  void ObjectiveAndMaxDefect(const DriverMheVariables& z, double* objective, double* max_defect,
                             DriverSaturationMemo* memo = nullptr) const;
  // The Gauss-Newton subproblem of ½J at z into *qp (sized by MakeQp); allocates nothing. Returns
  // J(z) (Objective(z) up to the rounding of the sums: the residuals are evaluated here anyway).
  // With `memo`, a stage whose power it holds takes its saturation from it: the same QP.
  double Linearize(const DriverMheVariables& z, StageQp* qp,
                   const DriverSaturationMemo* memo = nullptr) const;
  double LinearizeGeneric(const DriverMheVariables& z, StageQp* qp) const;
  StageQp MakeQp() const;

  // z from x_0 = (s^m_0, v^m_0, I_0) and ρ, the measured inputs, and the states simulated by F
  // (so that z satisfies the dynamics).
  DriverMheVariables Rollout(const Eigen::Vector3d& x0, const ParameterVector& rho) const;
  // x_1..x_N of *z simulated by F from its x_0, inputs and ρ (z then satisfies the dynamics).
  void Simulate(DriverMheVariables* z) const;

  // Scaled ↔ physical parameters.
  ParameterVector Physical(const ParameterVector& rho) const;
  ParameterVector Scaled(const ParameterVector& physical) const;

  int horizon() const { return horizon_; }
  int num_parameters() const { return static_cast<int>(estimated_.size()); }
  int state_size() const { return kStates + num_parameters(); }
  double dt() const { return dt_; }
  DriverMheMethod method() const { return method_; }
  const std::vector<DriverParameter>& estimated() const { return estimated_; }
  const models::DriverParams& nominal() const { return nominal_; }
  const DriverMheSigma& sigma() const { return sigma_; }
  const DriverArrival& arrival() const { return arrival_; }
  // Measured inputs at stage k (k < N).
  Eigen::Vector2d measured_input(int k) const { return {measured_vref_[k], measured_theta_[k]}; }
  // The deviations of the scaled state and input (for scaled step norms).
  Eigen::Vector3d state_sigma() const;
  Eigen::Vector2d input_sigma() const { return {sigma_.vref, sigma_.theta}; }

 private:
  // The terminal residuals' squares and the arrival cost ‖ξ_0 − ξ̄‖²_P of J(z).
  double TerminalAndArrivalCost(const DriverMheVariables& z) const;

  models::TruckParams truck_;
  models::DriverParams nominal_;
  std::vector<DriverParameter> estimated_;
  ParameterVector nominal_values_;
  DriverMheMethod method_;
  int horizon_;
  double dt_;
  DriverMheSigma sigma_;
  std::vector<double> measured_s_, measured_v_, measured_p_, measured_I_, measured_vref_,
      measured_theta_;
  DriverArrival arrival_;

  // Linearize() with n_ρ = Np known at compile time: the closed loop's partials in closed form
  // (models::ClosedLoopTimeDynamicsWithPartials, one evaluation per stage), fixed-size stage
  // blocks, H = JᵀJ from the diagonal of J and its one dense (power) row. Returns J(z).
  template <int Np>
  double LinearizeFixed(const DriverMheVariables& z, StageQp* qp,
                        const DriverSaturationMemo* memo) const;
  // sat_a of the driver's power at stage k, from the memo's entry k or k + 1 where it holds that
  // power, else evaluated.
  models::SaturationWithSlope<double> StageSaturation(const DriverSaturationMemo* memo, int k,
                                                      double power) const;
  // The rest of Linearize(): the arrival cost on stage 0 and the terminal residuals; returns
  // their part of J(z).
  double LinearizeEnds(const DriverMheVariables& z, StageQp* qp) const;
};

}  // namespace longhaul
