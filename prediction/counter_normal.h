// Counter-based standard normal draws for the Monte Carlo (uncertainty.h): draw number `index` of
// sample `sample` under `seed` is a pure function of the three, so a sample's draws do not depend
// on which thread computes it, in which batch, or in which order, and a batch of samples can
// compute its draws side by side in SIMD lanes (no generator state to carry).
//
//   key(seed, k)   = Mix(Mix(seed + γ) + (k + 1)·γ')           one stream per sample k
//   bits(key, j)   = Mix(key + (j + 1)·γ)                       SplitMix64's output number j
//   pair j (draws 2j, 2j + 1) from the 64 bits of bits(key, j), by Box–Muller in single precision:
//     u₁ = (h + ½)·2⁻³¹ ∈ [2⁻³², 1],  h the top 31 bits
//     q = bits 30–31, f = (bits 0–23)·2⁻²⁴ ∈ [0, 1),  a = (f − ½)·π/2
//     r = √(−2 ln u₁),  (z_{2j}, z_{2j+1}) = r·(cos φ, sin φ),  φ = q·π/2 + a  (uniform on a turn)
//
// Mix is SplitMix64's finalizer (Steele, Lea, Flood 2014), γ = 0x9E3779B97F4A7C15 its increment.
// ln, cos and sin are evaluated here by series (Log, QuarterTurnCosSin), branch-free and from
// + − × ÷ √ only, so that a loop over lanes vectorizes and every lane computes the same IEEE bits
// as the scalar call (tests/prediction/test_uncertainty.cc checks both against <cmath> and the
// draws' distribution).
//
// Why single precision. A draw is a perturbation (σ·z with σ of Table 5.1), whose statistics,
// not its last bits, are what the Monte Carlo estimates: the transform's relative error of a few
// 1e-7 is far below any Monte Carlo's standard error (1/√N = 1e-2 at N = 10⁴). Single precision
// puts 8 lanes in an AVX2 register instead of 4 and needs half the series terms, and one 64-bit
// hash feeds a pair instead of two: the draws cost about a quarter of the double-precision form
// they replace (docs/benchmarks.md). The price is stated: u₁ ≥ 2⁻³² bounds |z| by √(64 ln 2) =
// 6.660, a tail of probability P(|z| > 6.66) = 2.7e-11, i.e. about 0.02 of the 6.5e8 draws of a
// 10 000-sample, 65 km run would have fallen there.
#pragma once

#include <bit>
#include <cstdint>

namespace longhaul::prediction {

inline constexpr std::uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ull;
inline constexpr std::uint64_t kStreamGamma = 0xD1B54A32D192ED03ull;

// SplitMix64's finalizer: a bijection of 64-bit words with full avalanche.
inline std::uint64_t Mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The stream key of sample `sample` under `seed`.
inline std::uint64_t StreamKey(std::uint64_t seed, std::uint64_t sample) {
  return Mix64(Mix64(seed + kGoldenGamma) + (sample + 1) * kStreamGamma);
}

// ln x for a positive normal float, to a few ulp: x = m·2^e with m ∈ [√½, √2], f = (m − 1)/(m +
// 1), ln m = 2 atanh f = 2f (1 + f²/3 + f⁴/5 + f⁶/7 + f⁸/9) (|f| ≤ 0.172: the first term left out,
// f¹⁰/11, is below 3e-9 of the sum, a twentieth of an ulp), ln x = e·ln 2 + ln m with ln 2 split in
// two (ln2_hi with 16 significant bits, so that e·ln2_hi is exact for |e| < 2⁸).
inline float Log(float x) {
  // The reduction on the bits, with no floating-point select (GCC's if-conversion of one needs
  // AVX-512's masks; without them the loops over lanes stayed scalar on AVX2 machines): m ∈ [1, 2)
  // from the mantissa, and where m > √2 (its mantissa above √2's) m/2 through the exponent field
  // and e + 1. Both are exact.
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(x);
  const std::uint32_t mantissa = bits & 0x007FFFFFu;
  const std::uint32_t high = mantissa > 0x3504F3u ? 1u : 0u;  // √2 = 0x3FB504F3
  const float exponent = static_cast<float>(static_cast<std::int32_t>((bits >> 23) + high) - 127);
  const float m = std::bit_cast<float>(mantissa | (0x3F800000u - (high << 23)));
  const float f = (m - 1.0f) / (m + 1.0f);
  const float f2 = f * f;
  float series = 1.0f / 9.0f;
  series = series * f2 + 1.0f / 7.0f;
  series = series * f2 + 1.0f / 5.0f;
  series = series * f2 + 1.0f / 3.0f;
  const float log_m = 2.0f * f + 2.0f * f * f2 * series;
  constexpr float kLn2High = 0.693145751953125f;    // 0x3F317200: 16 significant bits
  constexpr float kLn2Low = 1.428606765330187e-6f;  // ln 2 − kLn2High
  return exponent * kLn2High + (exponent * kLn2Low + log_m);
}

// cos a and sin a for |a| ≤ π/4 by their Taylor series to a¹⁰ and a⁹ (the first terms left out,
// a¹²/12! and a¹¹/11!, are below 2e-9, a thirtieth of an ulp).
inline void QuarterTurnCosSin(float a, float* cos_a, float* sin_a) {
  const float a2 = a * a;
  float c = -1.0f / 3628800.0f;  // −1/10!
  c = c * a2 + 1.0f / 40320.0f;  // 1/8!
  c = c * a2 - 1.0f / 720.0f;    // 1/6!
  c = c * a2 + 1.0f / 24.0f;     // 1/4!
  c = c * a2 - 0.5f;
  float s = 1.0f / 362880.0f;   // 1/9!
  s = s * a2 - 1.0f / 5040.0f;  // 1/7!
  s = s * a2 + 1.0f / 120.0f;   // 1/5!
  s = s * a2 - 1.0f / 6.0f;
  *cos_a = 1.0f + a2 * c;
  *sin_a = a + a * a2 * s;
}

// Draws 2j and 2j + 1 of the stream `key` (header comment), in two halves that a caller may run as
// separate passes over many pairs (each pass is then a loop of independent iterations, bound by
// throughput rather than by the latency of one long chain): the uniforms, then the transform.
// NormalPair is the two in one; the values are the same either way.
struct NormalPairUniforms {
  float u1;        // ∈ [2⁻³², 1]
  float fraction;  // ∈ [0, 1)
  std::uint32_t quarter;
};

inline NormalPairUniforms PairUniforms(std::uint64_t key, std::uint64_t pair) {
  const std::uint64_t bits = Mix64(key + (pair + 1) * kGoldenGamma);
  NormalPairUniforms u;
  // h + ½ rounds to 24 bits where h ≥ 2²³, i.e. only where u₁ ≥ 2⁻⁸, a relative 6e-8 of u₁.
  u.u1 = (static_cast<float>(static_cast<std::int32_t>(bits >> 33)) + 0.5f) * 0x1.0p-31f;
  const auto low = static_cast<std::uint32_t>(bits);
  u.quarter = low >> 30;
  u.fraction = static_cast<float>(static_cast<std::int32_t>(low & 0x00FFFFFFu)) * 0x1.0p-24f;
  return u;
}

// r = √(−2 ln u₁) of Box–Muller.
inline float BoxMullerRadius(float u1) { return __builtin_sqrtf(-2.0f * Log(u1)); }

// r·(cos φ, sin φ) with φ = q·π/2 + (f − ½)·π/2.
inline void BoxMullerRotate(float radius, float fraction, std::uint32_t quarter, float* first,
                            float* second) {
  float c, s;
  QuarterTurnCosSin((fraction - 0.5f) * 1.57079632679489662f, &c, &s);
  // Rotation by q quarter turns: (c, s), (−s, c), (−c, −s), (s, −c). An odd q swaps c and s; the
  // first is negative for q = 1, 2 and the second for q = 2, 3: sign bits set by an exclusive or,
  // which negates exactly, as the unary minus would (one select and two xors per lane instead of
  // a chain of compares and selects).
  const bool swap = (quarter & 1u) != 0;
  const float x = swap ? s : c;
  const float y = swap ? c : s;
  const std::uint32_t sign_x = ((quarter + 1u) & 2u) << 30;
  const std::uint32_t sign_y = (quarter & 2u) << 30;
  *first = std::bit_cast<float>(std::bit_cast<std::uint32_t>(radius * x) ^ sign_x);
  *second = std::bit_cast<float>(std::bit_cast<std::uint32_t>(radius * y) ^ sign_y);
}

inline void NormalPair(std::uint64_t key, std::uint64_t pair, double* first, double* second) {
  const NormalPairUniforms u = PairUniforms(key, pair);
  float z0, z1;
  BoxMullerRotate(BoxMullerRadius(u.u1), u.fraction, u.quarter, &z0, &z1);
  *first = z0;
  *second = z1;
}

// Draw `index` of sample `sample` under `seed`: the scalar reference of the batched draws.
inline double CounterNormal(std::uint64_t seed, std::uint64_t sample, std::uint64_t index) {
  double first, second;
  NormalPair(StreamKey(seed, sample), index / 2, &first, &second);
  return index % 2 == 0 ? first : second;
}

}  // namespace longhaul::prediction
