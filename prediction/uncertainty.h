// The uncertainty of a prediction (Section 5.4): how the spread of the parameters, the initial
// state and the road slope carries into the predicted speed and torque, by Monte Carlo (5.4.1)
// and by first-order propagation (5.4.2). Both integrate the thesis form (Function 1, forward
// Euler in space on the road plan's grid, thesis_integrator.h), so their grid, rows and nominal
// trajectory are those of `longhaul predict --integrator thesis`.
//
// Perturbations, normal with zero mean and the deviations of Table 5.1 (UncertaintyDeviations):
// one draw per prediction for CdAf, C_roll, W, the initial speed v_0 and the initial integrator
// state I_0 (0.30 in driver #1's unit, the integrated speed error [m]; K_i·0.30 [W] for driver
// #2, whose integrator is the power itself); one independent draw per grid step for the slope,
// θ_i + δθ_i, i = 0..n−1 (5.0e-4 rad; the table prints 5.0·10⁴, a sign typo of the exponent).
//
// Monte Carlo (RunMonteCarlo). N predictions of closed loop #1 (5.3) or #2 (5.6), hard (4.5) or
// smooth (4.17) saturation. Sample k draws from its own counter-based stream (counter_normal.h):
//   draw 0 → CdAf, 1 → C_roll, 2 → W, 3 → v_0, 4 → I_0 (5 unused), 6 + i → δθ_i,
// so the result depends on the seed alone, not on the number of threads (byte for byte). The
// samples run in batches of kMonteCarloLanes side by side (structure of arrays: one SIMD lane a
// sample), the batches spread over threads; no allocation inside the sample loop. Per grid
// point: mean and σ (the unbiased sample deviation) of v and τ, and the fraction of samples whose
// unsaturated power is at or past ±p_max there; per sample: the final v and τ.
// The per-sample recursion is Function 1 with the perturbed values, rewritten lane-wise with one
// division per step (1/v), and cos(θ_i + δθ_i), sin(θ_i + δθ_i) by the angle sum with the series
// of cos δθ and sin δθ to δθ⁴ and δθ⁵ (what is left out, δθ⁶/720, is below 1e-16 for |δθ| < 6e-3
// rad, 12σ at Table 5.1's σ_θ, and 2e-11 at 5σ of the largest σ_θ allowed, 0.01 rad); a test checks
// each sample against PredictThesisForm with the same perturbations (SampleClosedLoop, SamplePlan).
//
// First order (PropagateFirstOrder). Closed loop #2 with the smooth saturation (4.17):
//   (5.10)  x̃_{i+1} = F(x̃_i, θ_i) = x̃_i + ds·f(x̃_i, θ_i),  Euler in space on the plan's grid
//   (5.11)  x̃ = (v, I, C_roll, CdAf, W)
//   (5.12)  f = ((5.2) with p_sat, (5.6)'s dI/ds, 0, 0, 0): models::ClosedLoopSpaceDynamics
//   (5.13)  Δx̃_{i+1} = A_i Δx̃_i + B_i Δθ_i,  A_i = ∂F/∂x̃, B_i = ∂F/∂θ at the nominal (x̃_i, θ_i),
//           by automatic differentiation (ceres::Jet) of that same model function
//   (5.14)  P_{i+1} = A_i P_i A_iᵀ + B_i σ_θ² B_iᵀ,  P_0 = diag(σ_v², σ_I², σ_Croll², σ_CdAf²,
//   σ_W²) (5.15)–(5.18)  σ²(τ) = (∂τ/∂ε) P (∂τ/∂ε)ᵀ. The rows' torque is Function 1's
//           τ_{i+1} = p_sat(v_i, I_i) r_wheel / v_{i+1} (and τ_0 = p_sat(v_0, I_0) r_wheel / v_0),
//           so ε extends (5.16)'s (v, I) to what τ_{i+1} depends on: x̃_i and θ_i. With
//           g = ∂τ_{i+1}/∂x̃_i and h = ∂τ_{i+1}/∂θ_i (autodiff through the step),
//           σ²(τ_{i+1}) = g P_i gᵀ + h² σ_θ².
// The mean is the nominal prediction (the first-order mean). A_i has the identity in its last
// three rows (the parameters are constant), so (5.14) is computed as M = A_i[0:2, :] P_i, then
// P[0:2, 0:2] = M A_i[0:2, :]ᵀ + B σ_θ² Bᵀ and P[0:2, 2:5] = M[:, 2:5].
//
// Errors: bad options or deviations, an invalid closed loop or an empty plan give status
// kInvalidInput with a message; a sample whose speed falls below the floor gives
// kSpeedBelowFloor naming the sample and where; nothing throws.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "models/saturation.h"
#include "prediction/prediction.h"
#include "prediction/road_plan.h"

namespace longhaul::prediction {

// Samples per batch: the SIMD lanes of the Monte Carlo's integrator (64 doubles: 16 AVX2 or 8
// AVX-512 registers per quantity, the step a loop over them; the sums over the lanes and the
// per-step set-up shared by 64 samples: 3 % fewer instructions than 32 lanes in callgrind and 5–20
// % less CPU time on AVX2 (docs/benchmarks.md, issue 15; in issue 8, before the step became one
// loop, 32 had been 30 % faster than 16 and 64 slower again on AVX-512).
inline constexpr std::size_t kMonteCarloLanes = 64;

// The version of the Monte Carlo's batch integrator that the run-time dispatch picks on this CPU
// (prediction/monte_carlo.cc): "x86-64-v4 (avx512, fma)", "avx2, fma" or "baseline (the build's
// -march, no fma)". The versions with FMA round the dynamics differently from the baseline (the
// last bits of a result differ between them; the draws are the same bits); one version gives the
// same bytes for any number of threads.
const char* MonteCarloInstructionSet();

// Table 5.1: the deviations of the normal perturbations.
struct UncertaintyDeviations {
  double CdAf = 1.29;      // drag area [m²]
  double C_roll = 0.0012;  // rolling resistance [-]
  double W = 1.25;         // wind [m/s]
  double v = 0.47;         // initial speed [m/s]
  double I = 0.30;         // initial integrator state in driver #1's unit [m]; ×K_i for driver #2
  double theta = 5.0e-4;   // road slope, independently at every grid step [rad]

  // True if every deviation is finite and not negative, and σ_θ < 0.01 rad (the series of the
  // perturbed slope); otherwise says which.
  bool IsValid(std::string* why) const;
  // σ of I_0 in the unit of `loop`'s driver: I (#1) or K_i·I (#2).
  double IntegratorDeviation(const ClosedLoop& loop) const;
};

enum class UncertaintyStatus {
  kSuccess,
  kInvalidInput,     // options, deviations, closed loop or plan not usable (see `message`)
  kSpeedBelowFloor,  // a sample's (or the nominal) speed fell below the floor
  kNonFinite,        // a sample's state became NaN or infinite
};
const char* ToString(UncertaintyStatus status);

// Per grid point of the plan: the mean and σ of v [m/s] and τ [Nm].
struct UncertaintyBands {
  std::vector<double> s;
  std::vector<double> v_mean, v_std;
  std::vector<double> tau_mean, tau_std;

  std::size_t rows() const { return s.size(); }
};

struct MonteCarloOptions {
  std::size_t samples = 10000;  // N, the number of predictions (≥ 2)
  std::uint64_t seed = 1;       // the result depends on it alone
  // Worker threads; 0: one per core (WorkerThreads, problems/worker_threads.h). The run starts
  // at most one per chunk of samples (MonteCarloFootprint::threads). The result does not depend on
  // it.
  int threads = 0;
  // kHard: Function 1 as `longhaul predict`; kSmooth: (4.17), the model of the first-order
  // propagation (slower: its atan is not vectorized).
  models::Saturation saturation = models::Saturation::kHard;
  double speed_floor = kDefaultSpeedFloor;  // [m/s]
  // Called with (samples done, samples in all) each time about another tenth of the samples is
  // done, from whichever worker finishes it, one call at a time; empty: no calls.
  std::function<void(std::size_t, std::size_t)> progress;
  // true: the baseline version of the batch integrator (MonteCarloInstructionSet) whatever the
  // CPU, so that tests on a machine with FMA check that version too.
  bool baseline_version = false;

  bool IsValid(std::string* why) const;
};

struct MonteCarloResult {
  UncertaintyStatus status = UncertaintyStatus::kSuccess;
  std::string message;  // empty on success
  Prediction nominal;   // the unperturbed prediction (thesis form, the same saturation)
  UncertaintyBands bands;
  std::vector<double> saturated_fraction;  // per grid point: samples with |p_i| ≥ p_max, ÷ N
  std::vector<double> final_v;             // per sample: v_n [m/s]
  std::vector<double> final_tau;           // per sample: τ_n [Nm]
  std::size_t samples = 0;
  int threads = 0;       // threads used
  double seconds = 0.0;  // wall time of the whole call [s]
  // The version of the batch integrator that ran (MonteCarloInstructionSet's names).
  std::string instruction_set;

  bool ok() const { return status == UncertaintyStatus::kSuccess; }
};

// The row sums of one Monte Carlo worker (and of the whole run): Σ over its samples of
// (v − v_nom), (v − v_nom)², the same for τ, and the count of samples flagged (saturated for #1
// and #2, in a shift for #3), per grid point. Sums of deviations keep the one-pass variance free
// of cancellation. For the Monte Carlo runners.
struct MonteCarloRowSums {
  static constexpr std::size_t kColumns = 5;  // the columns below
  std::vector<double> dv, dv2, dtau, dtau2, flagged;
  void Resize(std::size_t rows);
  void Zero();
  void Add(const MonteCarloRowSums& other);  // row by row, in a fixed order
};
static_assert(sizeof(MonteCarloRowSums) ==
                  MonteCarloRowSums::kColumns * sizeof(std::vector<double>),
              "kColumns counts MonteCarloRowSums' columns");

// What a Monte Carlo run holds for its worker threads, said before it starts: the threads it
// starts, its row sums and their bytes. The run builds what this says (RunMonteCarlo's pool of
// row sums, RunMonteCarloDriver3's workers), and a command checks `bytes` against the memory
// before the run (apps/uncertainty_command.cc): with many threads on a long plan this state, not
// the samples, is what fills the memory.
struct MonteCarloFootprint {
  // WorkerThreads(options.threads), at most one per chunk of samples (a thread more would have no
  // work), at least 1.
  int threads = 0;
  // The MonteCarloRowSums over every row of the plan, the run's total included: #1/#2 the total
  // and a pool of threads + 2 (monte_carlo.cc); #3 the total and one per worker.
  std::size_t row_sums = 0;
  // The heap those hold [bytes], an upper bound: the row sums, and per worker its scratch (#1/#2)
  // or its own plan, closed loop, prediction and trace (#3), with its thread's bookkeeping. Not
  // counted: what does not grow with the threads (the samples' finals, the nominal prediction,
  // the bands) and the threads' stacks (not heap).
  double bytes = 0.0;
};

namespace internal {
// What the runners count per worker thread for its bookkeeping in MonteCarloFootprint::bytes: the
// std::thread's state (in libstdc++ a vtable pointer, a copy of the worker's closure, a reference
// to each of the run's variables it uses, and the worker's index) and the thread's slots in the
// vector of threads (8 bytes each; the vector grows by doubling, so at most 2 slots a thread in
// all its allocations). Each runner checks at compile time that its closure fits.
inline constexpr double kMonteCarloThreadBytes = 512.0;
template <typename Closure>
inline constexpr bool kFitsThreadBytes = sizeof(Closure) + 4 * sizeof(void*) <=
                                         static_cast<std::size_t>(kMonteCarloThreadBytes);
}  // namespace internal

// The start both Monte Carlo runners share: `options`, `deviations` and `loop` (a ClosedLoop or
// a Driver3Loop) valid by their IsValid, and a plan that is not empty; false with the reason in
// *why otherwise.
template <typename Loop>
bool MonteCarloInputIsValid(const RoadPlan& plan, const Loop& loop,
                            const UncertaintyDeviations& deviations,
                            const MonteCarloOptions& options, std::string* why) {
  if (!options.IsValid(why) || !deviations.IsValid(why) || !loop.IsValid(why)) return false;
  if (plan.s.empty()) {
    *why = "the road plan is empty";
    return false;
  }
  return true;
}
// `result` with `status` and `message`: a runner's early return.
MonteCarloResult FailedMonteCarlo(MonteCarloResult result, UncertaintyStatus status,
                                  std::string message);
// The status of a run whose nominal prediction or sample stopped with `status`.
UncertaintyStatus UncertaintyStatusOf(PredictionStatus status);

// The bands and the per-row flagged share of result->nominal's plan `s` from the sums over
// `count` samples.
void BandsFromDeviationSums(const std::vector<double>& s, double count,
                            const MonteCarloRowSums& sums, MonteCarloResult* result);

// The footprint of RunMonteCarlo over `plan` with `options` (its samples and threads).
MonteCarloFootprint MonteCarloRunFootprint(const RoadPlan& plan, const MonteCarloOptions& options);

MonteCarloResult RunMonteCarlo(const RoadPlan& plan, const ClosedLoop& loop,
                               const InitialState& initial,
                               const UncertaintyDeviations& deviations = {},
                               const MonteCarloOptions& options = {});

// Sample k of the Monte Carlo as data, for tests and the scalar baseline: the closed loop and
// initial state with its draws 0..4 applied, and the plan with its slopes perturbed (θ_i + δθ_i;
// `plan` is overwritten, reusing its memory). PredictThesisForm on them is sample k.
void SampleClosedLoop(const ClosedLoop& loop, const InitialState& initial,
                      const UncertaintyDeviations& deviations, std::uint64_t seed,
                      std::uint64_t sample, ClosedLoop* sample_loop, InitialState* sample_initial);
void SamplePlan(const RoadPlan& nominal, const UncertaintyDeviations& deviations,
                std::uint64_t seed, std::uint64_t sample, RoadPlan* plan);

// The pieces of those two, for a Monte Carlo of another closed loop (monte_carlo3.h): draws 0..4
// of sample k applied to `truck` and `initial` (CdAf, C_roll, W, v0, and I0 with
// `integrator_deviation`, in the driver's unit), written to *sample_truck, *sample_initial; and
// the slopes θ_i + δθ_i written over plan->theta (the rest of *plan left as it is: a plan that is
// already a copy of `nominal` needs nothing else).
void SampleParameters(const models::TruckParams& truck, const InitialState& initial,
                      const UncertaintyDeviations& deviations, double integrator_deviation,
                      std::uint64_t seed, std::uint64_t sample, models::TruckParams* sample_truck,
                      InitialState* sample_initial);
void SampleSlopes(const RoadPlan& nominal, const UncertaintyDeviations& deviations,
                  std::uint64_t seed, std::uint64_t sample, RoadPlan* plan);

struct FirstOrderOptions {
  double speed_floor = kDefaultSpeedFloor;  // [m/s]
  bool IsValid(std::string* why) const;
};

struct FirstOrderResult {
  UncertaintyStatus status = UncertaintyStatus::kSuccess;
  std::string message;
  Prediction nominal;      // closed loop #2, smooth saturation, thesis form: the first-order mean
  UncertaintyBands bands;  // mean = nominal, σ from (5.14) and (5.18)
  Eigen::Matrix<double, 5, 5> final_covariance = Eigen::Matrix<double, 5, 5>::Zero();  // P_n
  double seconds = 0.0;

  bool ok() const { return status == UncertaintyStatus::kSuccess; }
};

// (5.10)–(5.18) for closed loop #2 (`loop.model` must be kModel2) with the smooth saturation.
FirstOrderResult PropagateFirstOrder(const RoadPlan& plan, const ClosedLoop& loop,
                                     const InitialState& initial,
                                     const UncertaintyDeviations& deviations = {},
                                     const FirstOrderOptions& options = {});
// The same into `out`, reusing its memory: no allocation once its columns have grown to the plan.
const FirstOrderResult& PropagateFirstOrder(const RoadPlan& plan, const ClosedLoop& loop,
                                            const InitialState& initial,
                                            const UncertaintyDeviations& deviations,
                                            const FirstOrderOptions& options,
                                            FirstOrderResult* out);

// The distribution of a set of values: moments and the Jarque–Bera test of normality,
//   JB = n/6 · (S² + K²/4),  S the skewness, K the excess kurtosis (moment estimators),
// which is χ²(2) under normality for large n: p = exp(−JB/2).
struct DistributionSummary {
  std::size_t count = 0;
  double mean = 0.0;
  double std = 0.0;  // unbiased sample deviation
  double skewness = 0.0;
  double excess_kurtosis = 0.0;
  double jarque_bera = 0.0;
  double jarque_bera_p = 1.0;  // the p-value: small means "not normal"
};
DistributionSummary Summarize(const std::vector<double>& values);

// `bins` equal bins from the least to the largest value (edges: bins + 1).
struct Histogram {
  std::vector<double> edges;
  std::vector<std::size_t> counts;
};
Histogram MakeHistogram(const std::vector<double>& values, std::size_t bins);

}  // namespace longhaul::prediction
