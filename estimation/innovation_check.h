// Does the log's noise match the stated σ? The one-step innovations of the measured position and
// speed under the truck model (2.4), whitened by the deviation the stated σ imply. Unlike a fit's
// residuals they absorb none of the noise, so with the right σ their RMS is 1 up to sampling
// error (about 1/√n per channel), whatever the estimator.
//
// With the log's step Δt_k = t_{k+1} − t_k and the forward Euler step (2.5) of (2.4), the
// innovations of sample k are
//
//   e_s = s̃_{k+1} − s̃_k − Δt_k ṽ_k
//   e_v = ṽ_{k+1} − ṽ_k − Δt_k f(ṽ_k, τ̃_k, θ̃_k; ρ̂)          f = v̇ of (2.4s)
//
// on the log in the model's sampling (problems/model_sampling.h: a log of step means is read at
// the steps' middles, and f is φ_k times (2.4)'s, 0 where the truck stands).
// where ˜ marks a measured value (true value plus white noise of Table 6.3's kind). To first
// order in the noise, and with the model's own error (discretization, ρ̂ − ρ) left out:
//
//   Var e_s = 2σ_s² + Δt_k² σ_v²
//   Var e_v = σ_v² + (1 + Δt_k ∂f/∂v)² σ_v² + Δt_k² ((∂f/∂τ)² σ_τ² + (∂f/∂θ)² σ_θ²)
//
// with the derivatives by autodiff of models::TruckAcceleration (no physics re-derived here).
// Only σ_s and σ_v are checked this way: the torque's and the slope's noise enter e_v through
// Δt ∂f/∂τ σ_τ, Δt ∂f/∂θ σ_θ, about 1e-4 m/s at Table 6.3's values and Δt = 0.1 s, far below
// the speed noise's share. Consecutive innovations share a noise sample (an MA(1) sequence), which
// leaves the mean of e²/Var unbiased. The parameters' error hardly matters: a wind wrong by
// 2 m/s moves e_v by Δt·ρ_a CdAf v ΔW / m ≈ 1e-3 m/s.
#pragma once

#include <string>
#include <vector>

#include "formats/measurement_log.h"
#include "models/truck.h"
#include "problems/measurement_noise.h"
#include "problems/model_sampling.h"

namespace longhaul {

struct InnovationCheck {
  double s_ratio = 0.0;  // RMS of e_s / √Var e_s over the log
  double v_ratio = 0.0;  // RMS of e_v / √Var e_v
  int samples = 0;       // innovations used (pairs of samples with Δt > 0)
};

// The innovations of `log` (columns t, s, v, tau, theta) with the parameters `truck`. A log of
// fewer than two samples gives samples = 0.
InnovationCheck CheckInnovations(const MeasurementLog& log, const models::TruckParams& truck,
                                 const NoiseDeviations& sigma);

// A line per channel whose ratio is above `factor` (the data are noisier than stated, or the
// model does not fit them: with factor 2, the estimator weights that channel at least 4× too
// much) or below 1/factor (the measurements are more exact than stated, or their noise is not
// white), each with the σ the innovations suggest; none when both fit.
std::vector<std::string> InnovationWarnings(const InnovationCheck& check,
                                            const NoiseDeviations& sigma, double factor = 2.0);

}  // namespace longhaul
