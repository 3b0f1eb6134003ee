// The open-loop fit of driver model #1 (4.11), by Ceres with the Huber penalty (4.12).
//
// Ceres' HuberLoss with scale a is ρ(r²) = r² for |r| ≤ a and 2a|r| − a² beyond, which is exactly
// a²·Φ(r/a) with Φ of (4.12): the thesis's Huber fit on residuals divided by a. The scale is the
// user's (`huber_scale` > 0) or, with huber_scale = 0, chosen from the data: a plain least-squares
// fit first, then a = 1.345·σ̂ with σ̂ = 1.4826·median|r − median r| of its residuals (a robust
// estimate of the noise spread; 1.345σ gives 95 % efficiency under Gaussian noise). Without the
// Huber penalty (`robust` false) the fit is plain least squares (4.9). The start is the linear
// least-squares solution of p = K_p e + K_i S + c_j (c_j = K_i I_0,j per segment), exact for (4.9).
#pragma once

#include <string>
#include <vector>

#include "estimation/solver_summary.h"
#include "problems/driver_data.h"

namespace longhaul {

struct DriverFitOptions {
  bool robust = true;         // Huber penalty (4.12); false: plain least squares (4.9)
  // One integrator offset for all samples (the thesis's I_0) instead of one per segment (see
  // problems/driver_data.h).
  bool single_offset = false;
  double huber_scale = 0.0;   // a [W]; 0: from the residual spread (see above)
  int max_iterations = 200;   // Ceres iterations
  // σ of the speed noise [m/s] to correct for (least squares only): the regressor e carries that
  // noise, which biases K_p (and through it K_i) towards zero (attenuation,
  // K̂_p ≈ K_p·var(e)/(var(e) + σ_v²)); with σ_v > 0 the normal equations subtract its
  // contribution, (XᵀX − n σ_v² e₁e₁ᵀ)β = Xᵀy, the classical errors-in-variables correction.
  // The noise the integral S accumulates (a random walk, partly absorbed by the segment offsets)
  // is not corrected.
  double speed_noise = 0.0;

  bool IsValid(std::string* why) const;
};

struct DriverFitResult {
  double Kp = 0.0;      // [W s/m]
  double Ki = 0.0;      // [W/m]
  double I0 = 0.0;      // integrator at the first sample [m]
  int offsets = 0;      // integrator offsets fitted (1: the thesis form)
  std::vector<double> offset_values;  // c_j = K_i I_0,j per offset [W]
  double cost = 0.0;    // Σ η ρ(r²) at the solution (Ceres' cost × 2) [W²]
  double rms = 0.0;     // root mean square of the residuals over the fitted samples [W]
  double huber_scale = 0.0;  // the a used [W] (0 for least squares)
  int fitted_samples = 0;
  int saturated_samples = 0;
  SolverSummary summary;
};

// Throws OptionError for invalid options; a failed solve is a status in the summary.
DriverFitResult FitDriver(const DriverFitData& data, const DriverFitOptions& options = {});

// The fitted model's power p̂_k at every sample of `data` (saturated to ±p_max, as the driver's
// output is) [W].
std::vector<double> FittedPower(const DriverFitData& data, const DriverFitResult& fit, double p_max);

}  // namespace longhaul
