// The Monte Carlo of Section 5.4.1; uncertainty.h says what it computes.
//
// Layout. A batch is kMonteCarloLanes consecutive samples; every per-sample quantity is an array
// over the lanes and every loop over the lanes is branch-free, so the compiler turns it into SIMD
// instructions (a version per instruction set, picked at run time: ChooseVersion). Batches are
// grouped into chunks of kChunkBatches; worker threads take chunks in order, sum their rows into an
// accumulator of their own and the accumulators are added into the result in chunk order. Every
// sum therefore runs in the same order whatever the number of threads, and so the result is the
// same to the bit (for one version: the versions with FMA round differently from the baseline).
// Sums are of the deviations from the nominal trajectory (v − v_nom, τ − τ_nom), which keeps the
// one-pass variance free of cancellation.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

#include "prediction/counter_normal.h"
#include "prediction/number_text.h"
#include "prediction/thesis_integrator.h"
#include "prediction/uncertainty.h"
#include "problems/worker_threads.h"

namespace longhaul::prediction {
namespace {

constexpr std::size_t kLanes = kMonteCarloLanes;
constexpr std::size_t kChunkBatches = 4;  // 256 samples per chunk
constexpr std::size_t kNoiseBlock = 32;   // grid steps whose δθ are drawn at once (even)
constexpr std::size_t kBlockPairs = kNoiseBlock / 2;
// Draw indices of a sample's stream (uncertainty.h).
constexpr std::uint64_t kFirstSlopeDraw = 6;

using internal::NumberText;

// What every batch reads.
struct Kernel {
  models::DriverModel model = models::DriverModel::kModel1;
  models::Saturation saturation = models::Saturation::kHard;
  double Kp = 0.0, Ki = 0.0, inverse_Kb = 0.0, pmax = 0.0, smoothness = 0.0;
  double inverse_mass = 0.0;  // 1/(m + J/r²)
  double r_wheel = 0.0;
  double weight = 0.0;  // m g [N]
  double half_rho = 0.0;
  double CdAf = 0.0, C_roll = 0.0, W = 0.0, v0 = 0.0, I0 = 0.0;
  // The step's constants with ds folded in (StepLanes): ds/(m + J/r²), ds·K_i, ds/K_b.
  double step_over_mass = 0.0, step_Ki = 0.0, step_inverse_Kb = 0.0;
  UncertaintyDeviations deviation;  // with I already in the driver's unit
  double ds = 1.0;
  std::size_t steps = 0;
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  const double* vlim = nullptr;       // n + 1
  const double* cos_theta = nullptr;  // n
  const double* sin_theta = nullptr;  // n
  const double* v_nominal = nullptr;  // n + 1
  const double* tau_nominal = nullptr;
};

using Accumulator = MonteCarloRowSums;

struct alignas(64) BatchScratch {
  double noise[kNoiseBlock][kLanes];  // σ_θ·z for the block's steps
  // The draws' intermediate values, pair by pair and lane by lane (the passes of the draws).
  // Single precision, as counter_normal.h computes them: 8 lanes to an AVX2 register.
  float u1[kBlockPairs][kLanes];  // then the radius
  float fraction[kBlockPairs][kLanes];
  std::uint32_t quarter[kBlockPairs][kLanes];
};

// Σ over the lanes in a fixed tree order (the same in every clone): halves added lane by lane
// until one is left, i.e. x_l + x_{l+W/2} for l < W/2, then the same on the W/2 partial sums, and
// so on. Written on 4-lane vectors (GCC's vector extension: one AVX register in the AVX2 and
// AVX-512 clones, two SSE registers in the default one) so that the partial sums stay in
// registers: the first levels add whole vectors (lanes l and l + W/2 sit in vectors i and
// i + W/8), the last two add within the last vector, (x_0 + x_2) + (x_1 + x_3).
using Double4 = double __attribute__((vector_size(32)));
template <std::size_t kCount>
[[gnu::always_inline]] inline void HalvesSum(const Double4* v, Double4* sum) {
  if constexpr (kCount == 1) {
    *sum = v[0];
  } else {
    Double4 half[kCount / 2];
    for (std::size_t i = 0; i < kCount / 2; ++i) half[i] = v[i] + v[i + kCount / 2];
    HalvesSum<kCount / 2>(half, sum);
  }
}
// (Out-parameters, not return values, for the 4-lane vectors: GCC warns that returning one changes
// the ABI between the versions; everything here is inlined.)
[[gnu::always_inline]] inline void LaneVectorSum(const double* x, Double4* sum) {
  static_assert(kLanes >= 4 && (kLanes & (kLanes - 1)) == 0, "the tree needs a power of two");
  Double4 v[kLanes / 4];
  std::memcpy(v, x, sizeof v);
  HalvesSum<kLanes / 4>(v, sum);
}
// The same tree over the squares x_l².
[[gnu::always_inline]] inline void LaneVectorSumOfSquares(const double* x, Double4* sum) {
  Double4 v[kLanes / 4];
  std::memcpy(v, x, sizeof v);
  for (Double4& vector : v) vector *= vector;
  HalvesSum<kLanes / 4>(v, sum);
}
[[gnu::always_inline]] inline double LaneSum(const double* x) {
  Double4 sum;
  LaneVectorSum(x, &sum);
  return (sum[0] + sum[2]) + (sum[1] + sum[3]);
}
// LaneSum of a, a², b and b² in the same order (the squares rounded before they are summed, as
// a row's a·a would be), the last two levels for all four at once: (x_0 + x_2, x_1 + x_3) of a and
// a² side by side, and of b and b², then the pairs interleaved and added (3 + 3 vector
// instructions instead of 4 × 3 scalar ones). The squares are taken here rather than in the
// step's loop, which then stores two quantities fewer. Writes (Σa, Σb, Σa², Σb²).
[[gnu::always_inline]] inline void LaneSums(const double* a, const double* b, Double4* sums) {
  Double4 va, vb, vc, vd;
  LaneVectorSum(a, &va);
  LaneVectorSumOfSquares(a, &vb);
  LaneVectorSum(b, &vc);
  LaneVectorSumOfSquares(b, &vd);
  const Double4 ab = __builtin_shufflevector(va, vb, 0, 1, 4, 5) +
                     __builtin_shufflevector(va, vb, 2, 3, 6, 7);  // a0+a2, a1+a3, b0+b2, b1+b3
  const Double4 cd =
      __builtin_shufflevector(vc, vd, 0, 1, 4, 5) + __builtin_shufflevector(vc, vd, 2, 3, 6, 7);
  *sums = __builtin_shufflevector(ab, cd, 0, 4, 2, 6) + __builtin_shufflevector(ab, cd, 1, 5, 3, 7);
}

// The state of the batch's lanes and the per-sample constants.
struct alignas(64) Lanes {
  double v[kLanes], I[kLanes], power_out[kLanes];
  // C_roll m g and −½ ρ CdAf of the lane, times ds/(m + J/r²) (the step's factor, folded in).
  double rolling[kLanes], air[kLanes], wind[kLanes];
  double weight[kLanes];  // 1 for a sample of the run, 0 for the padding of the last batch
  double v_min[kLanes];
  std::uint64_t key[kLanes];
  // A row's terms of the sums, per lane (StepLanes; their squares are taken by LaneSums): beside
  // the state, so that one pointer and fixed offsets address everything the step's loop reads and
  // writes.
  double dv[kLanes], dtau[kLanes], saturated[kLanes];
};

// Accumulates row `row` (state v, I; torque from power_out) and returns nothing; `power`,
// `inverse_v` are this row's unsaturated power and 1/v.
[[gnu::always_inline]] inline void AccumulateRow(const Kernel& kernel, const Lanes& lanes,
                                                 const double* power, const double* inverse_v,
                                                 std::size_t row, Accumulator* accumulator,
                                                 double* tau_row) {
  double dv[kLanes], dv2[kLanes], dtau[kLanes], dtau2[kLanes], saturated[kLanes];
  const double v_nominal = kernel.v_nominal[row];
  const double tau_nominal = kernel.tau_nominal[row];
  for (std::size_t l = 0; l < kLanes; ++l) {
    const double tau = lanes.power_out[l] * kernel.r_wheel * inverse_v[l];
    tau_row[l] = tau;
    const double a = (lanes.v[l] - v_nominal) * lanes.weight[l];
    const double b = (tau - tau_nominal) * lanes.weight[l];
    dv[l] = a;
    dv2[l] = a * a;
    dtau[l] = b;
    dtau2[l] = b * b;
    const bool at_limit = power[l] >= kernel.pmax || power[l] <= -kernel.pmax;
    saturated[l] = at_limit ? lanes.weight[l] : 0.0;
  }
  accumulator->dv[row] += LaneSum(dv);
  accumulator->dv2[row] += LaneSum(dv2);
  accumulator->dtau[row] += LaneSum(dtau);
  accumulator->dtau2[row] += LaneSum(dtau2);
  accumulator->flagged[row] += LaneSum(saturated);
}

// p of (5.5)/(5.8) and p_sat for every lane.
template <models::DriverModel kModel, models::Saturation kSaturation>
[[gnu::always_inline]] inline void LanePowers(const Kernel& kernel, const Lanes& lanes,
                                              double v_limit, double* error, double* power,
                                              double* saturated_power) {
  for (std::size_t l = 0; l < kLanes; ++l) {
    error[l] = v_limit - lanes.v[l];
    power[l] = kModel == models::DriverModel::kModel1
                   ? kernel.Kp * error[l] + kernel.Ki * lanes.I[l]
                   : kernel.Kp * error[l] + lanes.I[l];
    if constexpr (kSaturation == models::Saturation::kHard) {
      saturated_power[l] = std::min(std::max(power[l], -kernel.pmax), kernel.pmax);
    }
  }
  if constexpr (kSaturation == models::Saturation::kSmooth) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      saturated_power[l] = models::SmoothSaturation(power[l], kernel.pmax, kernel.smoothness);
    }
  }
}

// a·b + c: fused (one rounding) in the instantiations for the instruction sets with FMA, which
// only the AVX2 + FMA and x86-64-v4 versions use; two roundings in the baseline one.
// The file is built with -ffp-contract=off, so nothing else is fused: the draws (counter_normal.h)
// are the same bits in every version, and only the dynamics' rounding differs between them.
template <bool kFma>
[[gnu::always_inline]] inline double MulAdd(double a, double b, double c) {
  if constexpr (kFma) {
    return __builtin_fma(a, b, c);
  } else {
    return a * b + c;
  }
}

// Row i and the step from s_i to s_{i+1}, for every lane, in one loop (one pass over the lanes'
// state, which stays in registers from the row's sums to the step): the row's power, torque and
// deviations from the nominal, their lane sums into the accumulator, then (5.2) and the driver's
// integrator by an Euler step of ds with the slope θ_i + δ (δ from `noise`).
//   v_{i+1} = v + (1/v)·(k p_sat/v − k (R cos(θ+δ) + G sin(θ+δ)) − k A (v − W)²),  k = ds/(m+J/r²)
// with k folded into the lane's R = C_roll m g and A = ½ρ CdAf and into the step's G = m g, and
// cos δ, sin δ by their series to δ⁴ and δ⁵ (docs/method.md: exact to rounding for |δ| < 6e-3).
// kFull: a batch of samples only (no padding lanes), whose weights are all 1 and need no
// multiplication.
template <models::DriverModel kModel, models::Saturation kSaturation, bool kFma, bool kFull>
[[gnu::always_inline]] inline void StepLanes(const Kernel& kernel, std::size_t i,
                                             const double* noise, Lanes* lanes,
                                             Accumulator* accumulator) {
  double* const dv = lanes->dv;
  double* const dtau = lanes->dtau;
  double* const saturated = lanes->saturated;
  const double v_limit = kernel.vlim[i];
  const double v_nominal = kernel.v_nominal[i];
  const double tau_nominal = kernel.tau_nominal[i];
  const double c = kernel.cos_theta[i];
  const double s = kernel.sin_theta[i];
  const double weight_s = kernel.step_over_mass * kernel.weight * s;
  const double weight_c = kernel.step_over_mass * kernel.weight * c;
  const double Kp = kernel.Kp, Ki = kernel.Ki, pmax = kernel.pmax, r_wheel = kernel.r_wheel;
  const double step_over_mass = kernel.step_over_mass, ds = kernel.ds;
  const double step_Ki = kernel.step_Ki, step_inverse_Kb = kernel.step_inverse_Kb;
  // The smooth saturation's atan is a library call, which would keep the whole loop scalar: it
  // gets a loop of its own (LanePowers).
  double smooth_error[kLanes], smooth_power[kLanes], smooth_saturated[kLanes];
  if constexpr (kSaturation == models::Saturation::kSmooth) {
    LanePowers<kModel, kSaturation>(kernel, *lanes, v_limit, smooth_error, smooth_power,
                                    smooth_saturated);
  }
  for (std::size_t l = 0; l < kLanes; ++l) {
    const double v = lanes->v[l];
    const double error = v_limit - v;
    const double power = kModel == models::DriverModel::kModel1
                             ? MulAdd<kFma>(Kp, error, Ki * lanes->I[l])
                             : MulAdd<kFma>(Kp, error, lanes->I[l]);
    double saturated_power;
    if constexpr (kSaturation == models::Saturation::kHard) {
      saturated_power = std::min(std::max(power, -pmax), pmax);
    } else {
      saturated_power = smooth_saturated[l];
    }
    const double iv = 1.0 / v;
    // The row: τ from the power the truck had arriving here (AccumulateRow's sums).
    const double tau = lanes->power_out[l] * r_wheel * iv;
    const double at_limit_power = std::abs(power);
    if constexpr (kFull) {
      dv[l] = v - v_nominal;
      dtau[l] = tau - tau_nominal;
      saturated[l] = at_limit_power >= pmax ? 1.0 : 0.0;
    } else {
      const double weight = lanes->weight[l];
      dv[l] = (v - v_nominal) * weight;
      dtau[l] = (tau - tau_nominal) * weight;
      saturated[l] = at_limit_power >= pmax ? weight : 0.0;
    }
    // The step.
    const double d = noise[l];
    const double d2 = d * d;
    const double cos_d = MulAdd<kFma>(d2, MulAdd<kFma>(d2, 1.0 / 24.0, -0.5), 1.0);
    const double sin_d = MulAdd<kFma>(d * d2, MulAdd<kFma>(d2, 1.0 / 120.0, -1.0 / 6.0), d);
    // k (F_r + m g sin θ) of (2.1) at θ + δ by the angle sum, gathered by cos δ and sin δ:
    // R cos(θ + δ) + G sin(θ + δ) = cos δ (R c + G s) + sin δ (G c − R s), with R = C_roll m g
    // (the lane's), G = m g, c = cos θ_i, s = sin θ_i.
    const double rolling = lanes->rolling[l];
    const double grade = MulAdd<kFma>(cos_d, MulAdd<kFma>(rolling, c, weight_s),
                                      sin_d * MulAdd<kFma>(-rolling, s, weight_c));
    const double relative_air = v - lanes->wind[l];
    // (5.2) with p_sat, times ds.
    const double force = MulAdd<kFma>(step_over_mass * saturated_power, iv, -grade);
    const double v_next =
        MulAdd<kFma>(MulAdd<kFma>(lanes->air[l] * relative_air, relative_air, force), iv, v);
    double I_next;
    if constexpr (kModel == models::DriverModel::kModel1) {
      // (4.4)/v: integrate only while unsaturated.
      const bool free = at_limit_power < pmax;
      I_next = MulAdd<kFma>((free ? ds * error : 0.0), iv, lanes->I[l]);
    } else {
      // (5.6): back-calculation.
      I_next =
          MulAdd<kFma>(MulAdd<kFma>(step_Ki, error, (saturated_power - power) * step_inverse_Kb),
                       iv, lanes->I[l]);
    }
    lanes->v[l] = v_next;
    lanes->I[l] = I_next;
    lanes->power_out[l] = saturated_power;
    lanes->v_min[l] = std::min(lanes->v_min[l], v_next);
  }
  Double4 sums;
  LaneSums(dv, dtau, &sums);
  accumulator->dv[i] += sums[0];
  accumulator->dv2[i] += sums[2];
  accumulator->dtau[i] += sums[1];
  accumulator->dtau2[i] += sums[3];
  accumulator->flagged[i] += LaneSum(saturated);
}

// One batch: samples first..first + kLanes − 1 over the whole plan.
template <models::DriverModel kModel, models::Saturation kSaturation, bool kFma, bool kFull>
[[gnu::always_inline]] inline void IntegrateBatchImpl(const Kernel& shared_kernel,
                                                      std::uint64_t first, BatchScratch* scratch,
                                                      Accumulator* accumulator, double* final_v,
                                                      double* final_tau, double* v_min) {
  // A copy on this stack frame: the accumulator's stores cannot alias it, so the compiler keeps
  // the constants (and the plan's pointers) out of the per-step set-up instead of reloading and
  // re-broadcasting them at every step.
  const Kernel kernel = shared_kernel;
  Lanes lanes;
  for (std::size_t l = 0; l < kLanes; ++l) {
    const std::uint64_t sample = first + l;
    lanes.key[l] = StreamKey(kernel.seed, sample);
    double z[6];
    for (std::uint64_t pair = 0; pair < 3; ++pair) {
      NormalPair(lanes.key[l], pair, &z[2 * pair], &z[2 * pair + 1]);
    }
    lanes.air[l] =
        -kernel.step_over_mass * (kernel.half_rho * (kernel.CdAf + kernel.deviation.CdAf * z[0]));
    lanes.rolling[l] =
        kernel.step_over_mass * (kernel.weight * (kernel.C_roll + kernel.deviation.C_roll * z[1]));
    lanes.wind[l] = kernel.W + kernel.deviation.W * z[2];
    lanes.v[l] = kernel.v0 + kernel.deviation.v * z[3];
    lanes.I[l] = kernel.I0 + kernel.deviation.I * z[4];
    lanes.weight[l] = sample < kernel.samples ? 1.0 : 0.0;
    lanes.v_min[l] = lanes.v[l];
  }
  double error[kLanes], power[kLanes], saturated_power[kLanes], inverse_v[kLanes], tau[kLanes];
  const double sigma_theta = kernel.deviation.theta;
  for (std::size_t block = 0; block < kernel.steps; block += kNoiseBlock) {
    const std::size_t block_steps = std::min(kNoiseBlock, kernel.steps - block);
    // δθ for the block: draws 6 + i, pairs 3 + i/2; in three passes over all of the block's pairs
    // (NormalPair's halves), each a loop of independent iterations.
    const std::size_t block_pairs = (block_steps + 1) / 2;
    for (std::size_t b = 0; b < block_pairs; ++b) {
      const std::uint64_t pair = (kFirstSlopeDraw + block) / 2 + b;
      for (std::size_t l = 0; l < kLanes; ++l) {
        const NormalPairUniforms u = PairUniforms(lanes.key[l], pair);
        scratch->u1[b][l] = u.u1;
        scratch->fraction[b][l] = u.fraction;
        scratch->quarter[b][l] = u.quarter;
      }
    }
    for (std::size_t b = 0; b < block_pairs; ++b) {
      for (std::size_t l = 0; l < kLanes; ++l) {
        scratch->u1[b][l] = BoxMullerRadius(scratch->u1[b][l]);
      }
    }
    for (std::size_t b = 0; b < block_pairs; ++b) {
      for (std::size_t l = 0; l < kLanes; ++l) {
        float z0, z1;
        BoxMullerRotate(scratch->u1[b][l], scratch->fraction[b][l], scratch->quarter[b][l], &z0,
                        &z1);
        scratch->noise[2 * b][l] = sigma_theta * static_cast<double>(z0);
        scratch->noise[2 * b + 1][l] = sigma_theta * static_cast<double>(z1);
      }
    }
    for (std::size_t j = 0; j < block_steps; ++j) {
      const std::size_t i = block + j;
      // Line 1 of Function 1: row 0's power is p_sat of the first step.
      if (i == 0) {
        LanePowers<kModel, kSaturation>(kernel, lanes, kernel.vlim[0], error, power,
                                        saturated_power);
        for (std::size_t l = 0; l < kLanes; ++l) lanes.power_out[l] = saturated_power[l];
      }
      StepLanes<kModel, kSaturation, kFma, kFull>(kernel, i, scratch->noise[j], &lanes,
                                                  accumulator);
    }
  }
  // The last row, s_n: its power for the saturation count and, with no step, row 0's torque.
  LanePowers<kModel, kSaturation>(kernel, lanes, kernel.vlim[kernel.steps], error, power,
                                  saturated_power);
  for (std::size_t l = 0; l < kLanes; ++l) {
    inverse_v[l] = 1.0 / lanes.v[l];
    if (kernel.steps == 0) lanes.power_out[l] = saturated_power[l];
  }
  AccumulateRow(kernel, lanes, power, inverse_v, kernel.steps, accumulator, tau);
  for (std::size_t l = 0; l < kLanes; ++l) {
    final_v[l] = lanes.v[l];
    final_tau[l] = tau[l];
    v_min[l] = lanes.v_min[l];
  }
}

using BatchFunction = void (*)(const Kernel&, std::uint64_t, BatchScratch*, Accumulator*, double*,
                               double*, double*);

// The batch functions, one per driver model, saturation and instruction set: x86-64-v4
// (AVX-512, FMA), AVX2 with FMA (x86-64-v3's vector part), and the build's own target (the x86-64
// baseline, SSE2, unless LONGHAUL_MARCH says otherwise; never fused).
// The first two fuse the dynamics' a·b + c (MulAdd); the draws are the same bits in all three.
// Each picks the full-batch instantiation (no padding lanes: no weights) where it can.
#define LONGHAUL_BATCH_VERSION(NAME, ATTRIBUTE, MODEL, SATURATION, FMA)                      \
  ATTRIBUTE void NAME(const Kernel& kernel, std::uint64_t first, BatchScratch* scratch,      \
                      Accumulator* accumulator, double* final_v, double* final_tau,          \
                      double* v_min) {                                                       \
    if (first + kLanes <= kernel.samples) {                                                  \
      IntegrateBatchImpl<MODEL, SATURATION, FMA, true>(kernel, first, scratch, accumulator,  \
                                                       final_v, final_tau, v_min);           \
    } else {                                                                                 \
      IntegrateBatchImpl<MODEL, SATURATION, FMA, false>(kernel, first, scratch, accumulator, \
                                                        final_v, final_tau, v_min);          \
    }                                                                                        \
  }
#define LONGHAUL_BATCH_VERSIONS(NAME, MODEL, SATURATION)                                         \
  LONGHAUL_BATCH_VERSION(NAME##V4, __attribute__((target("arch=x86-64-v4"))), MODEL, SATURATION, \
                         true)                                                                   \
  LONGHAUL_BATCH_VERSION(NAME##Avx2Fma, __attribute__((target("avx2,fma"))), MODEL, SATURATION,  \
                         true)                                                                   \
  LONGHAUL_BATCH_VERSION(NAME##Baseline, , MODEL, SATURATION, false)
LONGHAUL_BATCH_VERSIONS(BatchModel1Hard, models::DriverModel::kModel1, models::Saturation::kHard)
LONGHAUL_BATCH_VERSIONS(BatchModel2Hard, models::DriverModel::kModel2, models::Saturation::kHard)
LONGHAUL_BATCH_VERSIONS(BatchModel1Smooth, models::DriverModel::kModel1,
                        models::Saturation::kSmooth)
LONGHAUL_BATCH_VERSIONS(BatchModel2Smooth, models::DriverModel::kModel2,
                        models::Saturation::kSmooth)
#undef LONGHAUL_BATCH_VERSIONS
#undef LONGHAUL_BATCH_VERSION

enum class Version { kV4, kAvx2Fma, kBaseline };

// The dispatcher's rule: the highest of the three that the CPU runs.
Version ChooseVersion() {
  static const Version version = [] {
    __builtin_cpu_init();
#if defined(__clang__)
    // clang (14, the fuzz build's) knows no architecture levels here: x86-64-v4's AVX-512 subsets
    // (every CPU that has them has the rest of x86-64-v4).
    const bool v4 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                    __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
                    __builtin_cpu_supports("avx512vl");
#else
    const bool v4 = __builtin_cpu_supports("x86-64-v4");
#endif
    if (v4) return Version::kV4;
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Version::kAvx2Fma;
    return Version::kBaseline;
  }();
  return version;
}

const char* VersionName(Version version) {
  switch (version) {
    case Version::kV4:
      return "x86-64-v4 (avx512, fma)";
    case Version::kAvx2Fma:
      return "avx2, fma";
    default:
      return "baseline (the build's -march, no fma)";
  }
}

BatchFunction ChooseBatch(models::DriverModel model, models::Saturation saturation,
                          Version version) {
  const bool first = model == models::DriverModel::kModel1;
  const bool hard = saturation == models::Saturation::kHard;
  const int which = (first ? 0 : 1) + (hard ? 0 : 2);
  static constexpr BatchFunction kV4[] = {BatchModel1HardV4, BatchModel2HardV4, BatchModel1SmoothV4,
                                          BatchModel2SmoothV4};
  static constexpr BatchFunction kAvx2Fma[] = {BatchModel1HardAvx2Fma, BatchModel2HardAvx2Fma,
                                               BatchModel1SmoothAvx2Fma, BatchModel2SmoothAvx2Fma};
  static constexpr BatchFunction kBaseline[] = {BatchModel1HardBaseline, BatchModel2HardBaseline,
                                                BatchModel1SmoothBaseline,
                                                BatchModel2SmoothBaseline};
  switch (version) {
    case Version::kV4:
      return kV4[which];
    case Version::kAvx2Fma:
      return kAvx2Fma[which];
    default:
      return kBaseline[which];
  }
}

// The batches of kLanes samples and the chunks of kChunkBatches batches of a run.
std::size_t BatchCount(std::size_t samples) { return (samples + kLanes - 1) / kLanes; }
std::size_t ChunkCount(std::size_t samples) {
  return (BatchCount(samples) + kChunkBatches - 1) / kChunkBatches;
}

}  // namespace

MonteCarloResult FailedMonteCarlo(MonteCarloResult result, UncertaintyStatus status,
                                  std::string message) {
  result.status = status;
  result.message = std::move(message);
  return result;
}

UncertaintyStatus UncertaintyStatusOf(PredictionStatus status) {
  return status == PredictionStatus::kSpeedBelowFloor ? UncertaintyStatus::kSpeedBelowFloor
         : status == PredictionStatus::kNonFinite     ? UncertaintyStatus::kNonFinite
                                                      : UncertaintyStatus::kInvalidInput;
}

const char* MonteCarloInstructionSet() { return VersionName(ChooseVersion()); }

bool MonteCarloOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (samples < 2)
    return fail("the Monte Carlo needs at least 2 samples, not " + NumberText(samples));
  if (threads < 0) return fail("the number of threads must not be negative");
  if (!(speed_floor > 0.0) || !std::isfinite(speed_floor)) {
    return fail("the speed floor " + NumberText(speed_floor) + " m/s must be positive");
  }
  return true;
}

MonteCarloFootprint MonteCarloRunFootprint(const RoadPlan& plan, const MonteCarloOptions& options) {
  MonteCarloFootprint footprint;
  footprint.threads = WorkerThreads(options.threads, ChunkCount(options.samples));
  const double threads = footprint.threads;
  // The total and a pool of threads + 2 (RunMonteCarlo says why).
  footprint.row_sums = static_cast<std::size_t>(footprint.threads) + 3;
  const double rows = static_cast<double>(plan.s.size());
  // Each row sums' columns, its place in the pool's vector and in its free list; each worker's
  // scratch and thread.
  footprint.bytes =
      static_cast<double>(footprint.row_sums) *
          (rows * static_cast<double>(MonteCarloRowSums::kColumns * sizeof(double)) +
           static_cast<double>(sizeof(MonteCarloRowSums) + sizeof(std::size_t))) +
      threads * (static_cast<double>(sizeof(BatchScratch)) + internal::kMonteCarloThreadBytes);
  return footprint;
}

void SampleParameters(const models::TruckParams& truck, const InitialState& initial,
                      const UncertaintyDeviations& deviations, double integrator_deviation,
                      std::uint64_t seed, std::uint64_t sample, models::TruckParams* sample_truck,
                      InitialState* sample_initial) {
  const std::uint64_t key = StreamKey(seed, sample);
  double z[6];
  for (std::uint64_t pair = 0; pair < 3; ++pair) {
    NormalPair(key, pair, &z[2 * pair], &z[2 * pair + 1]);
  }
  *sample_truck = truck;
  *sample_initial = initial;
  sample_truck->CdAf += deviations.CdAf * z[0];
  sample_truck->C_roll += deviations.C_roll * z[1];
  sample_truck->W += deviations.W * z[2];
  sample_initial->v += deviations.v * z[3];
  sample_initial->I += integrator_deviation * z[4];
}

void SampleSlopes(const RoadPlan& nominal, const UncertaintyDeviations& deviations,
                  std::uint64_t seed, std::uint64_t sample, RoadPlan* plan) {
  const std::uint64_t key = StreamKey(seed, sample);
  for (std::size_t i = 0; i < plan->theta.size(); i += 2) {
    double z0, z1;
    NormalPair(key, (kFirstSlopeDraw + i) / 2, &z0, &z1);
    plan->theta[i] = nominal.theta[i] + deviations.theta * z0;
    if (i + 1 < plan->theta.size())
      plan->theta[i + 1] = nominal.theta[i + 1] + deviations.theta * z1;
  }
}

void SampleClosedLoop(const ClosedLoop& loop, const InitialState& initial,
                      const UncertaintyDeviations& deviations, std::uint64_t seed,
                      std::uint64_t sample, ClosedLoop* sample_loop, InitialState* sample_initial) {
  *sample_loop = loop;
  SampleParameters(loop.truck, initial, deviations, deviations.IntegratorDeviation(loop), seed,
                   sample, &sample_loop->truck, sample_initial);
}

void SamplePlan(const RoadPlan& nominal, const UncertaintyDeviations& deviations,
                std::uint64_t seed, std::uint64_t sample, RoadPlan* plan) {
  *plan = nominal;
  SampleSlopes(nominal, deviations, seed, sample, plan);
}

void MonteCarloRowSums::Resize(std::size_t rows) {
  for (std::vector<double>* column : {&dv, &dv2, &dtau, &dtau2, &flagged}) {
    column->assign(rows, 0.0);
  }
}

void MonteCarloRowSums::Zero() {
  for (std::vector<double>* column : {&dv, &dv2, &dtau, &dtau2, &flagged}) {
    std::fill(column->begin(), column->end(), 0.0);
  }
}

void MonteCarloRowSums::Add(const MonteCarloRowSums& other) {
  for (std::size_t i = 0; i < dv.size(); ++i) {
    dv[i] += other.dv[i];
    dv2[i] += other.dv2[i];
    dtau[i] += other.dtau[i];
    dtau2[i] += other.dtau2[i];
    flagged[i] += other.flagged[i];
  }
}

void BandsFromDeviationSums(const std::vector<double>& s, double count,
                            const MonteCarloRowSums& sums, MonteCarloResult* result) {
  const std::size_t rows = s.size();
  UncertaintyBands& bands = result->bands;
  bands.s = s;
  bands.v_mean.resize(rows);
  bands.v_std.resize(rows);
  bands.tau_mean.resize(rows);
  bands.tau_std.resize(rows);
  result->saturated_fraction.resize(rows);
  for (std::size_t i = 0; i < rows; ++i) {
    const double dv = sums.dv[i], dtau = sums.dtau[i];
    bands.v_mean[i] = result->nominal.v[i] + dv / count;
    bands.tau_mean[i] = result->nominal.tau[i] + dtau / count;
    bands.v_std[i] = std::sqrt(std::max(0.0, (sums.dv2[i] - dv * dv / count) / (count - 1)));
    bands.tau_std[i] =
        std::sqrt(std::max(0.0, (sums.dtau2[i] - dtau * dtau / count) / (count - 1)));
    result->saturated_fraction[i] = sums.flagged[i] / count;
  }
}

MonteCarloResult RunMonteCarlo(const RoadPlan& plan, const ClosedLoop& loop,
                               const InitialState& initial, const UncertaintyDeviations& deviations,
                               const MonteCarloOptions& options) {
  const auto start_time = std::chrono::steady_clock::now();
  MonteCarloResult result;
  std::string why;
  if (!MonteCarloInputIsValid(plan, loop, deviations, options, &why)) {
    return FailedMonteCarlo(std::move(result), UncertaintyStatus::kInvalidInput, why);
  }
  ThesisIntegratorOptions nominal_options;
  nominal_options.speed_floor = options.speed_floor;
  nominal_options.saturation = options.saturation;
  PredictThesisForm(plan, loop, initial, &result.nominal, nominal_options);
  if (!result.nominal.summary.ok()) {
    return FailedMonteCarlo(std::move(result), UncertaintyStatusOf(result.nominal.summary.status),
                            "the nominal prediction failed: " + result.nominal.summary.message);
  }

  const std::size_t n = plan.steps();
  const std::size_t rows = n + 1;
  std::vector<double> cos_theta(n), sin_theta(n);
  for (std::size_t i = 0; i < n; ++i) {
    cos_theta[i] = std::cos(plan.theta[i]);
    sin_theta[i] = std::sin(plan.theta[i]);
  }
  Kernel kernel;
  kernel.model = loop.model;
  kernel.saturation = options.saturation;
  kernel.Kp = loop.driver.Kp;
  kernel.Ki = loop.driver.Ki;
  kernel.inverse_Kb = 1.0 / loop.driver.Kb;
  kernel.pmax = loop.driver.pmax;
  kernel.smoothness = loop.driver.smoothness;
  kernel.inverse_mass = 1.0 / models::EquivalentMass(loop.truck);
  kernel.step_over_mass = plan.ds * kernel.inverse_mass;
  kernel.step_Ki = plan.ds * loop.driver.Ki;
  kernel.step_inverse_Kb = plan.ds * kernel.inverse_Kb;
  kernel.r_wheel = loop.truck.r_wheel;
  kernel.weight = loop.truck.m * loop.truck.g;
  kernel.half_rho = 0.5 * loop.truck.rho_a;
  kernel.CdAf = loop.truck.CdAf;
  kernel.C_roll = loop.truck.C_roll;
  kernel.W = loop.truck.W;
  kernel.v0 = initial.v;
  kernel.I0 = initial.I;
  kernel.deviation = deviations;
  kernel.deviation.I = deviations.IntegratorDeviation(loop);
  kernel.ds = plan.ds;
  kernel.steps = n;
  kernel.samples = options.samples;
  kernel.seed = options.seed;
  kernel.vlim = plan.vlim.data();
  kernel.cos_theta = cos_theta.data();
  kernel.sin_theta = sin_theta.data();
  kernel.v_nominal = result.nominal.v.data();
  kernel.tau_nominal = result.nominal.tau.data();

  const std::size_t batches = BatchCount(options.samples);
  const std::size_t chunks = ChunkCount(options.samples);
  const std::size_t padded = batches * kLanes;
  const MonteCarloFootprint footprint = MonteCarloRunFootprint(plan, options);
  const int threads = footprint.threads;
  result.threads = threads;
  result.samples = options.samples;

  // Everything the workers write is allocated here. The chunks' row sums go into accumulators
  // from a pool of threads + 2: a worker takes one before it takes a chunk number, fills it, and
  // leaves it ready; whoever leaves a chunk ready adds every ready chunk into `total` in chunk
  // order and returns their accumulators to the pool. So the sums keep their order (the same bytes
  // for any number of threads) while a worker may run up to two chunks ahead of a slower one
  // instead of waiting for it at every chunk. (A worker holding a chunk number always holds an
  // accumulator, so the earliest unmerged chunk is always being computed: no deadlock.)
  std::vector<double> final_v(padded), final_tau(padded), v_min(padded);
  Accumulator total;
  total.Resize(rows);
  const std::size_t pool_size = footprint.row_sums - 1;  // beside `total`
  std::vector<Accumulator> accumulators(pool_size);
  for (Accumulator& a : accumulators) a.Resize(rows);
  std::vector<std::size_t> free_accumulators(pool_size);
  for (std::size_t k = 0; k < pool_size; ++k) free_accumulators[k] = k;
  constexpr std::size_t kNotReady = static_cast<std::size_t>(-1);
  std::vector<std::size_t> ready(chunks, kNotReady);  // the accumulator of a computed chunk
  std::vector<BatchScratch> scratch(static_cast<std::size_t>(threads));

  const Version version = options.baseline_version ? Version::kBaseline : ChooseVersion();
  result.instruction_set = VersionName(version);
  const BatchFunction batch = ChooseBatch(loop.model, options.saturation, version);
  std::size_t next_chunk = 0;  // under `mutex`
  std::size_t merged = 0;      // chunks added into `total`, in order
  std::mutex mutex;
  std::condition_variable pool_changed;
  auto work = [&](std::size_t worker) {
    for (;;) {
      std::size_t slot, chunk;
      {
        std::unique_lock<std::mutex> lock(mutex);
        pool_changed.wait(lock, [&] { return !free_accumulators.empty() || next_chunk >= chunks; });
        if (next_chunk >= chunks) return;
        slot = free_accumulators.back();
        free_accumulators.pop_back();
        chunk = next_chunk++;
      }
      Accumulator& accumulator = accumulators[slot];
      accumulator.Zero();
      const std::size_t end = std::min(batches, (chunk + 1) * kChunkBatches);
      for (std::size_t b = chunk * kChunkBatches; b < end; ++b) {
        const std::size_t first = b * kLanes;
        batch(kernel, first, &scratch[worker], &accumulator, &final_v[first], &final_tau[first],
              &v_min[first]);
      }
      std::unique_lock<std::mutex> lock(mutex);
      ready[chunk] = slot;
      while (merged < chunks && ready[merged] != kNotReady) {
        total.Add(accumulators[ready[merged]]);
        free_accumulators.push_back(ready[merged]);
        ++merged;
        if (options.progress) {
          // Every tenth of the chunks (and the last): the samples merged so far.
          const std::size_t tenth = std::max<std::size_t>(1, chunks / 10);
          if (merged % tenth == 0 || merged == chunks) {
            options.progress(std::min(options.samples, merged * kChunkBatches * kLanes),
                             options.samples);
          }
        }
      }
      pool_changed.notify_all();
    }
  };
  static_assert(internal::kFitsThreadBytes<decltype(work)>, "the footprint's thread bytes");
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, static_cast<std::size_t>(t));
  work(0);
  for (std::thread& t : pool) t.join();

  for (std::size_t sample = 0; sample < options.samples; ++sample) {
    if (!std::isfinite(final_v[sample]) || !std::isfinite(final_tau[sample])) {
      return FailedMonteCarlo(
          std::move(result), UncertaintyStatus::kNonFinite,
          "sample " + NumberText(static_cast<double>(sample)) +
              " became non-finite (its perturbed parameters are far out of range)");
    }
    if (!(v_min[sample] >= options.speed_floor)) {
      return FailedMonteCarlo(std::move(result), UncertaintyStatus::kSpeedBelowFloor,
                              "the speed of sample " + NumberText(static_cast<double>(sample)) +
                                  " fell to " + NumberText(v_min[sample]) +
                                  " m/s, below the floor " + NumberText(options.speed_floor) +
                                  " m/s");
    }
  }

  final_v.resize(options.samples);
  final_tau.resize(options.samples);
  result.final_v = std::move(final_v);
  result.final_tau = std::move(final_tau);
  BandsFromDeviationSums(plan.s, static_cast<double>(options.samples), total, &result);
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace longhaul::prediction
