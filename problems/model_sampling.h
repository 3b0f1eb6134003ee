// The log as every estimator's model reads it (issue 21; docs/method.md, "Standstill and
// sampling").
//
// The model of every estimator is the forward Euler step (2.5) of (2.4s) (models/truck.h): the
// state at the instant t_k, the inputs τ_k, θ_k held from t_k to t_{k+1}, and the fraction φ_k
// of that step during which the truck rolls. ModelSamples maps a log of any stated sampling
// (formats/measurement_log.h, the `# sampling:` line) onto it; every estimator (the MHE with each
// solver, the EKF, UKF, RLS and batch estimates, the study) reads its log through it.
//
//  v=instant, s=instant: t, s, v, τ, θ as they are; φ_k = 0 where the truck stands at t_k and at
//    t_{k+1} (v[k] ≤ v_stop and v[k+1] ≤ v_stop, v_stop = the standstill speed), 1 otherwise.
//  v=step_mean: under a constant acceleration within a step the mean speed of step k is the
//    speed at its middle t_k, so v stays and the model's speeds are those of the steps' middles.
//    The position enters the model only through ṡ = v, whose Euler step s_{k+1} = s_k + Δt·v_k
//    is exact for the position at the steps' starts (s_{k+1} − s_k = Δt·v̄_k by the definition of
//    the mean), so that is the model's position:
//      s=step_end: s[k] − Δt·v[k] (= s[k−1]),   s=step_start: s[k],   s=instant: s[k] − Δt·v[k]/2
//    (the last off by Δt²·a/8: 0.13 m at Δt = 1 s and a = 1 m/s², far below σ_s). The position at
//    the steps' middles would be off the Euler step by Δt·(v̄_{k+1} − v̄_k)/2, and a window fits
//    that by shifting its speeds by half a step, which gives back the bias of the raw means.
//    From t_k to t_{k+1} the truck spends half a step in step k and half in step k+1, so the
//    model's step k takes the two halves' mean where they roll:
//      r_k = 1 if v[k] > v_stop (step k rolls) else 0,   φ_k = (r_k + r_{k+1}) / 2,
//      τ'_k = (r_k τ_k + r_{k+1} τ_{k+1}) / (r_k + r_{k+1})   (τ_k where both stand), θ' alike,
//    which keeps the impulse ∫τ dt of the step, and gives back VECTO's own balance between
//    consecutive mean speeds, v[k+1] − v[k] = Δt·(a_k + a_{k+1})/2. The averaged inputs carry
//    half the variance of one sample's noise, correlated with their neighbours'; the estimators
//    keep the stated σ_τ, σ_θ (conservative).
//  A column `rolling_fraction` (values in [0, 1]) gives φ_k (v=instant) or r_k (v=step_mean)
//    directly, for logs that know when the truck stood (a brake or standstill signal).
//
// The result has the log's columns, with t, s, v, tau, theta and rolling_fraction in the
// model's sampling and the sampling v=instant, s=instant; a log already in it (v=instant with a
// rolling_fraction column) comes back unchanged. The last row's φ and inputs belong to no step
// of the log (kept for the column's length).
#pragma once

#include <string>

#include "formats/measurement_log.h"
#include "models/truck.h"

namespace longhaul {

// The column of the rolling fraction φ_k (see above).
inline constexpr const char* kRollingFractionColumn = "rolling_fraction";

// The standstill rule of an instantaneous log: 0 where the truck stands at both ends of the step.
inline double RollingFraction(double v_start, double v_end, double standstill_speed) {
  return v_start <= standstill_speed && v_end <= standstill_speed ? 0.0 : 1.0;
}

// Throws InputError (naming the log and the row) for a rolling_fraction outside [0, 1] or a
// log without t, s, v, tau, theta, and OptionError for a standstill speed that is negative or
// not finite.
MeasurementLog ModelSamples(const MeasurementLog& log,
                            double standstill_speed = models::kStandstillSpeed);

}  // namespace longhaul
