// The Monte Carlo of Section 5.4.1 for closed loop #3 (models/closed_loop3.h): N predictions by
// the driver #3 integrator (prediction/driver3_integrator.h), each under the Table 5.1
// perturbations drawn exactly as RunMonteCarlo draws them for #1 and #2 (uncertainty.h): sample
// k's counter-based stream (counter_normal.h), draw 0 → CdAf, 1 → C_roll, 2 → W, 3 → v_0,
// 4 → I_0 (σ = K_i·0.30 W: #3's integrator is a power, as #2's), 6 + i → δθ_i on grid step i.
// The gear, the shifts and the preview are each sample's own (the discrete states follow the
// perturbed trajectory); every sample starts in the same gear (`start_gear`, 0: the shift
// strategy's choice at each sample's own start speed and power).
//
// A scalar loop over the samples (the integrator's discrete states do not fit SIMD lanes):
// chunks of kChunkSamples samples are taken in order by the worker threads from an atomic
// counter; each worker sums its rows into its own accumulator, added into the result in chunk
// order, so the result is the same to the bit for any number of threads. Per worker everything
// (the perturbed plan, the closed loop, the prediction's columns, the integrator) is set up
// before its first sample: the sample loop allocates nothing. Sums are of the deviations from
// the nominal prediction (the unperturbed one), per grid point: mean and σ (unbiased) of v and
// τ; per sample: the final v and τ. `saturated_fraction` is the share of the samples whose step
// from the row is inside a shift's traction interruption (φ_i > 0).
//
// First-order propagation does not apply (the gear is discrete: the trajectory is not
// differentiable at a shift); the caller refuses it.
#pragma once

#include <cstdint>

#include "prediction/driver3_integrator.h"
#include "prediction/uncertainty.h"

namespace longhaul::prediction {

inline constexpr std::size_t kMonteCarlo3ChunkSamples = 64;

// The footprint (uncertainty.h) of RunMonteCarloDriver3 over `plan` for `loop` with `options`:
// each worker holds a copy of both.
MonteCarloFootprint MonteCarloDriver3Footprint(const RoadPlan& plan, const Driver3Loop& loop,
                                               const MonteCarloOptions& options);

MonteCarloResult RunMonteCarloDriver3(const RoadPlan& plan, const Driver3Loop& loop,
                                      const InitialState& initial, int start_gear,
                                      const UncertaintyDeviations& deviations = {},
                                      const MonteCarloOptions& options = {});

// Sample k as data, for tests: `sample_loop` and `sample_initial` with draws 0..4 applied (σ_I
// = K_i·deviations.I); SamplePlan (uncertainty.h) gives its slopes. Driver3Integrator with the
// start gear on them is sample k.
void SampleDriver3Loop(const Driver3Loop& loop, const InitialState& initial,
                       const UncertaintyDeviations& deviations, std::uint64_t seed,
                       std::uint64_t sample, Driver3Loop* sample_loop,
                       InitialState* sample_initial);

}  // namespace longhaul::prediction
