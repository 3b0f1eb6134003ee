// The check of the stated σ against a log's noise (estimation/innovation_check.h).
#include <gtest/gtest.h>

#include <cmath>

#include "estimation/innovation_check.h"
#include "problems/constructed.h"

namespace longhaul {
namespace {

// The statistical bound. A ratio is √(mean of n terms e²/Var), each of mean 1 and variance 2
// (χ² with one degree of freedom) where the noise is Gaussian and the σ right; neighbouring
// innovations share a noise sample (correlation −½ for e_v, and for e_s the same), so the squares
// correlate with ¼ and the mean's variance is (2/n)(1 + 2·¼) = 3/n. The ratio's deviation is half
// that of its square: ½√(3/n); the tests allow kDeviations of them, and the model's own error (the
// log is built with the same Euler step and the true parameters) is zero.
constexpr double kDeviations = 5.0;
double Bound(int n) { return kDeviations * 0.5 * std::sqrt(3.0 / n); }

MeasurementLog RichLog(const NoiseDeviations& noise, std::uint64_t seed) {
  ConstructOptions options;
  options.noise = noise;
  options.seed = seed;
  return ConstructData(models::TruckParams{}, options);
}

TEST(InnovationCheck, RatiosAreOneWhereTheStatedSigmaIsTheNoise) {
  const NoiseDeviations table63;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const InnovationCheck check = CheckInnovations(RichLog(table63, seed), {}, table63);
    ASSERT_EQ(check.samples, 6000);
    EXPECT_NEAR(check.s_ratio, 1.0, Bound(check.samples)) << "seed " << seed;
    EXPECT_NEAR(check.v_ratio, 1.0, Bound(check.samples)) << "seed " << seed;
    EXPECT_TRUE(InnovationWarnings(check, table63).empty());
  }
}

TEST(InnovationCheck, FindsTheNoiseAStatedSigmaMisses) {
  // Data with a tenth of Table 6.3's speed noise (a wheel-speed sensor), stated as Table 6.3:
  // the speed ratio is the true σ_v over the stated one, to first order √((0.05² + 0.05²) /
  // (0.5² + 0.5²)) = 0.1 (the carried-over factor 1 + Δt ∂f/∂v differs from 1 by 1e-4).
  NoiseDeviations quiet;
  quiet.v = 0.05;
  const NoiseDeviations table63;
  const InnovationCheck check = CheckInnovations(RichLog(quiet, 4), {}, table63);
  EXPECT_NEAR(check.v_ratio, 0.1, 0.1 * Bound(check.samples) + 1e-3);
  EXPECT_NEAR(check.s_ratio, 1.0, Bound(check.samples));
  const std::vector<std::string> warnings = InnovationWarnings(check, table63);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("more exact than stated"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("--sigma v=0.05"), std::string::npos) << warnings[0];
  // And the other way: Table 6.3's noise stated as a tenth of it.
  const InnovationCheck loud = CheckInnovations(RichLog(table63, 5), {}, quiet);
  EXPECT_NEAR(loud.v_ratio, 10.0, 10.0 * Bound(loud.samples) + 0.1);
  const std::vector<std::string> loud_warnings = InnovationWarnings(loud, quiet);
  ASSERT_EQ(loud_warnings.size(), 1u);
  EXPECT_NE(loud_warnings[0].find("noisier than stated"), std::string::npos) << loud_warnings[0];
}

TEST(InnovationCheck, ShortLogsGiveNoVerdict) {
  MeasurementLog one = RichLog(NoiseDeviations{}, 1);
  MeasurementLog first;
  for (const char* name : {"t", "s", "v", "tau", "theta"}) {
    first.AddColumn(name, {one.Column(name).front()});
  }
  const InnovationCheck check = CheckInnovations(first, {}, NoiseDeviations{});
  EXPECT_EQ(check.samples, 0);
  EXPECT_TRUE(InnovationWarnings(check, NoiseDeviations{}).empty());
}

}  // namespace
}  // namespace longhaul
