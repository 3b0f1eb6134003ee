// Counter-based standard normal draws for the Monte Carlo (uncertainty.h): draw number `index` of
// sample `sample` under `seed` is a pure function of the three, so a sample's draws do not depend
// on which thread computes it, in which batch, or in which order, and a batch of samples can
// compute its draws side by side in SIMD lanes (no generator state to carry).
//
//   key(seed, k)   = Mix(Mix(seed + γ) + (k + 1)·γ')           one stream per sample k
//   bits(key, c)   = Mix(key + (c + 1)·γ)                       SplitMix64's output number c
//   pair j (draws 2j, 2j + 1) from c = 2j and 2j + 1, by Box–Muller:
//     u₁ = 2 − m₁ ∈ (0, 1],  m₁ ∈ [1, 2) made of 52 bits of bits(key, 2j)
//     q = the top 2 bits of bits(key, 2j + 1), f ∈ [0, 1) its next 51 bits, a = (f − ½)·π/2
//     r = √(−2 ln u₁),  (z_{2j}, z_{2j+1}) = r·(cos φ, sin φ),  φ = q·π/2 + a  (uniform on a turn)
//
// Mix is SplitMix64's finalizer (Steele, Lea, Flood 2014), γ = 0x9E3779B97F4A7C15 its increment.
// ln, cos and sin are evaluated here by series (Log, QuarterTurnCosSin), branch-free and from
// + − × ÷ √ only, so that a loop over lanes vectorizes and every lane computes the same IEEE bits
// as the scalar call (tests/prediction/test_uncertainty.cc checks both against <cmath> and the
// draws' distribution).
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

// A non-negative integer below 2^52 as a double, exactly, by integer operations only (the
// mantissa of 2^52 + x), which vectorize where a 64-bit integer conversion does not.
inline double SmallIntegerToDouble(std::uint64_t x) {
  return std::bit_cast<double>(x | 0x4330000000000000ull) - 4503599627370496.0;
}

// ln x for a positive normal double, to about 1 ulp: x = m·2^e with m ∈ [√½, √2], f = (m − 1)/(m +
// 1), ln m = 2 atanh f = 2f (1 + f²/3 + f⁴/5 + … + f²⁰/21) (|f| ≤ 0.172: the first term left out is
// below 2e-18 of the sum), ln x = e·ln 2 + ln m with ln 2 split in two (fdlibm's ln2_hi, ln2_lo)
// for an exact e·ln2_hi.
inline double Log(double x) {
  // The reduction on the bits, with no floating-point select (GCC's if-conversion of one needs
  // AVX-512's masks; without them the loops over lanes stayed scalar on AVX2 machines): m ∈ [1, 2)
  // from the mantissa, and where m > √2 (its mantissa above √2's) m/2 through the exponent field
  // and e + 1. Both are exact, so the values are those of the plain form.
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(x);
  const std::uint64_t mantissa = bits & 0x000FFFFFFFFFFFFFull;
  const std::uint64_t high = mantissa > 0x6A09E667F3BCDull ? 1 : 0;  // √2 = 0x3FF6A09E667F3BCD
  const double exponent = SmallIntegerToDouble((bits >> 52) + high) - 1023.0;
  const double m = std::bit_cast<double>(mantissa | (0x3FF0000000000000ull - (high << 52)));
  const double f = (m - 1.0) / (m + 1.0);
  const double f2 = f * f;
  double series = 1.0 / 21.0;
  series = series * f2 + 1.0 / 19.0;
  series = series * f2 + 1.0 / 17.0;
  series = series * f2 + 1.0 / 15.0;
  series = series * f2 + 1.0 / 13.0;
  series = series * f2 + 1.0 / 11.0;
  series = series * f2 + 1.0 / 9.0;
  series = series * f2 + 1.0 / 7.0;
  series = series * f2 + 1.0 / 5.0;
  series = series * f2 + 1.0 / 3.0;
  const double log_m = 2.0 * f + 2.0 * f * f2 * series;
  constexpr double kLn2High = 6.93147180369123816490e-01;  // fdlibm's: 21 trailing zero bits,
  constexpr double kLn2Low = 1.90821492927058770002e-10;   // so exponent·kLn2High is exact
  return exponent * kLn2High + (exponent * kLn2Low + log_m);
}

// cos a and sin a for |a| ≤ π/4 by their Taylor series to a¹⁶ and a¹⁷ (the first terms left out
// are below 2e-18).
inline void QuarterTurnCosSin(double a, double* cos_a, double* sin_a) {
  const double a2 = a * a;
  double c = 1.0 / 20922789888000.0;  // 1/16!
  c = c * a2 - 1.0 / 87178291200.0;   // 1/14!
  c = c * a2 + 1.0 / 479001600.0;     // 1/12!
  c = c * a2 - 1.0 / 3628800.0;       // 1/10!
  c = c * a2 + 1.0 / 40320.0;         // 1/8!
  c = c * a2 - 1.0 / 720.0;           // 1/6!
  c = c * a2 + 1.0 / 24.0;            // 1/4!
  c = c * a2 - 0.5;
  double s = 1.0 / 355687428096000.0;  // 1/17!
  s = s * a2 - 1.0 / 1307674368000.0;  // 1/15!
  s = s * a2 + 1.0 / 6227020800.0;     // 1/13!
  s = s * a2 - 1.0 / 39916800.0;       // 1/11!
  s = s * a2 + 1.0 / 362880.0;         // 1/9!
  s = s * a2 - 1.0 / 5040.0;           // 1/7!
  s = s * a2 + 1.0 / 120.0;            // 1/5!
  s = s * a2 - 1.0 / 6.0;
  *cos_a = 1.0 + a2 * c;
  *sin_a = a + a * a2 * s;
}

// Draws 2j and 2j + 1 of the stream `key` (header comment), in two halves that a caller may run as
// separate passes over many pairs (each pass is then a loop of independent iterations, bound by
// throughput rather than by the latency of one long chain): the uniforms, then the transform.
// NormalPair is the two in one; the values are the same either way.
struct NormalPairUniforms {
  double u1;        // ∈ (0, 1]
  double fraction;  // ∈ [0, 1)
  std::uint64_t quarter;
};

inline NormalPairUniforms PairUniforms(std::uint64_t key, std::uint64_t pair) {
  const std::uint64_t b1 = Mix64(key + (2 * pair + 1) * kGoldenGamma);
  const std::uint64_t b2 = Mix64(key + (2 * pair + 2) * kGoldenGamma);
  NormalPairUniforms u;
  u.u1 = 2.0 - std::bit_cast<double>((b1 >> 12) | 0x3FF0000000000000ull);
  u.quarter = b2 >> 62;
  u.fraction = SmallIntegerToDouble((b2 >> 11) & 0x0007FFFFFFFFFFFFull) * 0x1.0p-51;
  return u;
}

// r = √(−2 ln u₁) of Box–Muller.
inline double BoxMullerRadius(double u1) { return __builtin_sqrt(-2.0 * Log(u1)); }

// r·(cos φ, sin φ) with φ = q·π/2 + (f − ½)·π/2.
inline void BoxMullerRotate(double radius, double fraction, std::uint64_t quarter, double* first,
                            double* second) {
  double c, s;
  QuarterTurnCosSin((fraction - 0.5) * 1.5707963267948966, &c, &s);
  // Rotation by q quarter turns: (c, s), (−s, c), (−c, −s), (s, −c).
  const double x = quarter == 0 ? c : quarter == 1 ? -s : quarter == 2 ? -c : s;
  const double y = quarter == 0 ? s : quarter == 1 ? c : quarter == 2 ? -s : -c;
  *first = radius * x;
  *second = radius * y;
}

inline void NormalPair(std::uint64_t key, std::uint64_t pair, double* first, double* second) {
  const NormalPairUniforms u = PairUniforms(key, pair);
  BoxMullerRotate(BoxMullerRadius(u.u1), u.fraction, u.quarter, first, second);
}

// Draw `index` of sample `sample` under `seed`: the scalar reference of the batched draws.
inline double CounterNormal(std::uint64_t seed, std::uint64_t sample, std::uint64_t index) {
  double first, second;
  NormalPair(StreamKey(seed, sample), index / 2, &first, &second);
  return index % 2 == 0 ? first : second;
}

}  // namespace longhaul::prediction
