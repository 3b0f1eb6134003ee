// Constructed data (Section 6.1): noise statistics, the truth obeys the Euler step of (2.4), the
// speed stays in a long-haul range, and the same seed gives the same bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "problems/constructed.h"

namespace longhaul {
namespace {

// Sample standard deviation of measured − true, computed here without the library's helper.
double Deviation(const MeasurementLog& log, const std::string& name) {
  const auto& measured = log.Column(name);
  const auto& truth = log.Column(name + "_true");
  double sum = 0.0, sum_squares = 0.0;
  const auto n = static_cast<double>(measured.size());
  for (std::size_t k = 0; k < measured.size(); ++k) sum += measured[k] - truth[k];
  const double mean = sum / n;
  for (std::size_t k = 0; k < measured.size(); ++k) {
    sum_squares += std::pow(measured[k] - truth[k] - mean, 2);
  }
  return std::sqrt(sum_squares / (n - 1.0));
}

class ConstructedKinds : public ::testing::TestWithParam<ConstructedKind> {};

// Over 6001 samples the sample deviation of a normal draw has a relative spread of
// 1/sqrt(2n) ≈ 0.9 %, so the 5 % bound is more than five spreads wide.
TEST_P(ConstructedKinds, NoiseDeviationsMatchTable63) {
  ConstructOptions options;
  options.kind = GetParam();
  options.seed = 7;
  const MeasurementLog log = ConstructData(models::TruckParams{}, options);
  ASSERT_EQ(log.rows(), 6001u);
  const NoiseDeviations table63;
  constexpr double kRelativeBound = 0.05;
  EXPECT_NEAR(Deviation(log, "s"), table63.s, kRelativeBound * table63.s);
  EXPECT_NEAR(Deviation(log, "v"), table63.v, kRelativeBound * table63.v);
  EXPECT_NEAR(Deviation(log, "tau"), table63.tau, kRelativeBound * table63.tau);
  EXPECT_NEAR(Deviation(log, "theta"), table63.theta, kRelativeBound * table63.theta);
  EXPECT_NEAR(MeasuredNoiseDeviation(log, "v"), Deviation(log, "v"), 1e-12);
}

// The truth columns satisfy the forward Euler step (2.5) of (2.4), written out here from the
// thesis with the Table 6.1 constants. The log holds 17 significant digits, so the only error is
// the rounding of these sums: |Δ| ≲ 1e-15·|s| ≈ 1e-11 m, far inside the 1e-9.
TEST_P(ConstructedKinds, TruthSatisfiesTheEulerStepOfTheTruckModel) {
  ConstructOptions options;
  options.kind = GetParam();
  const MeasurementLog log = ParseLog(FormatLog(ConstructData(models::TruckParams{}, options)),
                                      "constructed", {"t", "s_true", "v_true"});
  const double m = 35737.0, J = 14.0, r = 0.49, CdAf = 0.53 * 9.0, C_roll = 4.8e-3, rho = 1.18,
               g = 9.82, W = 5.0;
  const auto& t = log.Column("t");
  const auto& s = log.Column("s_true");
  const auto& v = log.Column("v_true");
  const auto& tau = log.Column("tau_true");
  const auto& theta = log.Column("theta_true");
  constexpr double kEulerTolerance = 1e-9;
  double worst = 0.0;
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    const double dt = t[k + 1] - t[k];
    const double a = (tau[k] / r - C_roll * m * g * std::cos(theta[k]) -
                      0.5 * CdAf * rho * (v[k] - W) * (v[k] - W) - m * g * std::sin(theta[k])) /
                     (m + J / (r * r));
    worst = std::max(worst, std::abs(s[k + 1] - (s[k] + dt * v[k])));
    worst = std::max(worst, std::abs(v[k + 1] - (v[k] + dt * a)));
  }
  EXPECT_LT(worst, kEulerTolerance);
}

TEST_P(ConstructedKinds, SameSeedSameBytesOtherSeedOtherNoise) {
  ConstructOptions options;
  options.kind = GetParam();
  options.seed = 42;
  const std::string first = FormatLog(ConstructData(models::TruckParams{}, options));
  const std::string second = FormatLog(ConstructData(models::TruckParams{}, options));
  EXPECT_EQ(first, second);
  options.seed = 43;
  EXPECT_NE(first, FormatLog(ConstructData(models::TruckParams{}, options)));
}

INSTANTIATE_TEST_SUITE_P(RichAndPoor, ConstructedKinds,
                         ::testing::Values(ConstructedKind::kRich, ConstructedKind::kPoor),
                         [](const auto& info) {
                           return info.param == ConstructedKind::kRich ? "rich" : "poor";
                         });

// Rich data: speed inside a long-haul range (60–95 km/h) and inputs that really fluctuate —
// torque and slope each span a range far above their noise.
TEST(Constructed, RichDataExcitesAndStaysInTheLongHaulRange) {
  const MeasurementLog log = ConstructData(models::TruckParams{}, ConstructOptions{});
  const auto& v = log.Column("v_true");
  const auto [v_low, v_high] = std::minmax_element(v.begin(), v.end());
  EXPECT_GT(*v_low, 60.0 / 3.6);
  EXPECT_LT(*v_high, 95.0 / 3.6);
  EXPECT_GT(*v_high - *v_low, 4.0);  // several m/s of speed change separate CdAf from W
  const auto& tau = log.Column("tau_true");
  const auto [tau_low, tau_high] = std::minmax_element(tau.begin(), tau.end());
  EXPECT_GT(*tau_high - *tau_low, 100.0 * NoiseDeviations{}.tau);
  const auto& theta = log.Column("theta_true");
  const auto [theta_low, theta_high] = std::minmax_element(theta.begin(), theta.end());
  EXPECT_GT(*theta_high - *theta_low, 10.0 * NoiseDeviations{}.theta);
}

// Poor data: constant inputs at the steady state, so the true speed does not move. The residual
// acceleration of the steady-state torque is a rounding error (~1e-16 m/s²), over 6000 steps of
// 0.1 s at most ~1e-12 m/s.
TEST(Constructed, PoorDataIsConstantAtTheSteadyState) {
  ConstructOptions options;
  options.kind = ConstructedKind::kPoor;
  const MeasurementLog log = ConstructData(models::TruckParams{}, options);
  const auto& v = log.Column("v_true");
  const auto& tau = log.Column("tau_true");
  const auto& theta = log.Column("theta_true");
  for (std::size_t k = 0; k < log.rows(); ++k) {
    ASSERT_NEAR(v[k], kPoorSpeed, 1e-9) << "row " << k;
    ASSERT_EQ(tau[k], tau[0]);
    ASSERT_EQ(theta[k], kPoorSlope);
  }
}

TEST(Constructed, NoNoiseMeansMeasuredEqualsTruth) {
  ConstructOptions options;
  options.add_noise = false;
  const MeasurementLog log = ConstructData(models::TruckParams{}, options);
  EXPECT_EQ(log.Column("v"), log.Column("v_true"));
  EXPECT_EQ(log.Column("s"), log.Column("s_true"));
}

TEST(Constructed, DefaultOptionsAreValidAndBadOnesAreRejected) {
  std::string why;
  EXPECT_TRUE(ConstructOptions{}.IsValid(&why)) << why;
  ConstructOptions bad;
  bad.dt = 0.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("dt"), std::string::npos);
  EXPECT_THROW(ConstructData(models::TruckParams{}, bad), OptionError);
  bad = ConstructOptions{};
  bad.duration = 0.05;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("duration"), std::string::npos);
  bad = ConstructOptions{};
  bad.noise.v = -1.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("noise"), std::string::npos);
}

}  // namespace
}  // namespace longhaul
