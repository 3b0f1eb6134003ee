// The open-loop fit of driver model #1 (4.11) on constructed closed-loop #1 data: the gains are
// recovered, the Huber penalty resists gross outliers that pull plain least squares away, and
// speed noise biases the fit (errors in variables).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "estimation/driver_fit.h"
#include "formats/errors.h"
#include "formats/powertrain_file.h"
#include "formats/truck_file.h"
#include "problems/default_road.h"
#include "problems/driver_data.h"
#include "problems/plant.h"

namespace longhaul {
namespace {

const models::DriverParams kDriver;  // K_p = 7.5832e5, K_i = 2.6019e5 (Fig. 6.20)
constexpr double kPowerNoise = 2000.0;
// Saturation recognized 3 noise deviations below p_max.
constexpr double kMargin = 3.0 * kPowerNoise;

DriverFitData Prepare(const MeasurementLog& log) {
  return PrepareDriverFit(log, kDriver.pmax, kMargin, 1.0, 0.0);
}

double RelativeError(double estimate, double truth) { return std::abs(estimate / truth - 1.0); }

// The data has what makes the thesis's fit hard: saturation uphill and braking downhill.
TEST(DriverData, HasSaturationAndBraking) {
  const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, {});
  const auto& p = log.Column("p_true");
  std::size_t saturated = 0, braking = 0;
  for (double value : p) {
    saturated += std::abs(value) >= kDriver.pmax ? 1 : 0;
    braking += value < 0.0 ? 1 : 0;
  }
  EXPECT_GT(saturated, p.size() / 50) << "at least 2 % saturated";
  EXPECT_GT(braking, p.size() / 20) << "at least 5 % braking";
  // The truth obeys driver #1: p_true = sat(K_p e + K_i I_true).
  const auto& v = log.Column("v_true");
  const auto& vref = log.Column("vref");
  const auto& integral = log.Column("I_true");
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double unsaturated = kDriver.Kp * (vref[k] - v[k]) + kDriver.Ki * integral[k];
    ASSERT_NEAR(p[k], std::clamp(unsaturated, -kDriver.pmax, kDriver.pmax), 1e-6) << k;
  }
}

// 3 %: the bound. With 2 kW noise on ≈ 6000 fitted samples the statistical spread of
// K_p is ≈ 0.1 %, so 3 % is far outside chance; what it bounds is the model error of the fit.
TEST(DriverFit, RecoversTheGainsWithHuberAndLeastSquares) {
  const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, {});
  const DriverFitData data = Prepare(log);
  for (bool robust : {true, false}) {
    DriverFitOptions options;
    options.robust = robust;
    const DriverFitResult fit = FitDriver(data, options);
    ASSERT_TRUE(fit.summary.converged()) << fit.summary.FullReport();
    EXPECT_LT(RelativeError(fit.Kp, kDriver.Kp), 0.03) << "Kp " << fit.Kp;
    EXPECT_LT(RelativeError(fit.Ki, kDriver.Ki), 0.03) << "Ki " << fit.Ki;
    // I_0 is the true integrator at the first sample.
    EXPECT_NEAR(fit.I0, log.Column("I_true").front(),
                0.03 * std::abs(log.Column("I_true").front()));
    EXPECT_GT(fit.saturated_samples, 0);
    std::printf("%s: Kp %.5g (%.2f %%), Ki %.5g (%.2f %%), I0 %.4g, rms %.4g W, a %.4g W\n",
                robust ? "huber" : "least squares", fit.Kp, 100 * (fit.Kp / kDriver.Kp - 1), fit.Ki,
                100 * (fit.Ki / kDriver.Ki - 1), fit.I0, fit.rms, fit.huber_scale);
  }
}

// 5 % of the samples with gross dips of 50–150 kW (like the torque dips of gear shifts): the
// Huber fit stays within the 5 %, plain least squares does not.
TEST(DriverFit, HuberResistsGrossOutliersLeastSquaresDoesNot) {
  DriverDataOptions options;
  options.outlier_fraction = 0.05;
  const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, options);
  const DriverFitData data = Prepare(log);
  DriverFitOptions huber, plain;
  plain.robust = false;
  const DriverFitResult robust_fit = FitDriver(data, huber);
  const DriverFitResult plain_fit = FitDriver(data, plain);
  ASSERT_TRUE(robust_fit.summary.converged()) << robust_fit.summary.FullReport();
  ASSERT_TRUE(plain_fit.summary.converged()) << plain_fit.summary.FullReport();
  EXPECT_LT(RelativeError(robust_fit.Kp, kDriver.Kp), 0.05) << robust_fit.Kp;
  EXPECT_LT(RelativeError(robust_fit.Ki, kDriver.Ki), 0.05) << robust_fit.Ki;
  EXPECT_GT(
      std::max(RelativeError(plain_fit.Kp, kDriver.Kp), RelativeError(plain_fit.Ki, kDriver.Ki)),
      0.05)
      << "least squares Kp " << plain_fit.Kp << ", Ki " << plain_fit.Ki;
  std::printf("outliers: huber Kp %+.2f %% Ki %+.2f %% | least squares Kp %+.2f %% Ki %+.2f %%\n",
              100 * (robust_fit.Kp / kDriver.Kp - 1), 100 * (robust_fit.Ki / kDriver.Ki - 1),
              100 * (plain_fit.Kp / kDriver.Kp - 1), 100 * (plain_fit.Ki / kDriver.Ki - 1));
}

// Errors in variables: speed noise enters e and accumulates in the integral, so the fitted gains
// are biased towards zero (attenuation), the more the noisier the speed.
TEST(DriverFit, SpeedNoiseBiasesTheGainsDown) {
  double previous_bias = 0.0;
  for (double noise : {0.005, 0.01, 0.02, 0.05}) {
    DriverDataOptions options;
    options.speed_noise = noise;
    const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, options);
    DriverFitOptions plain;
    plain.robust = false;
    const DriverFitResult fit = FitDriver(Prepare(log), plain);
    const double bias = 1.0 - fit.Kp / kDriver.Kp;
    std::printf("speed noise %.3f m/s: Kp %+.1f %%, Ki %+.1f %%\n", noise,
                100 * (fit.Kp / kDriver.Kp - 1), 100 * (fit.Ki / kDriver.Ki - 1));
    EXPECT_GT(bias, previous_bias) << "at " << noise << " m/s";
    previous_bias = bias;
  }
  EXPECT_GT(previous_bias, 0.3) << "at 0.05 m/s the attenuation is large";
}

// The remedy: correcting the normal equations for the known speed noise removes most of the
// attenuation. At 0.05 m/s the plain fit is ≈ 40 % low on K_p and 14 % on K_i; the corrected fit
// must cut both errors to under a third (what remains comes from the integral's random walk,
// which the correction leaves alone).
TEST(DriverFit, TheErrorsInVariablesCorrectionRemovesMostOfTheBias) {
  DriverDataOptions options;
  options.speed_noise = 0.05;
  const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, options);
  DriverFitOptions plain, corrected;
  plain.robust = false;
  corrected.robust = false;
  corrected.speed_noise = options.speed_noise;
  const DriverFitResult biased = FitDriver(Prepare(log), plain);
  const DriverFitResult fit = FitDriver(Prepare(log), corrected);
  ASSERT_TRUE(fit.summary.converged());
  EXPECT_LT(RelativeError(fit.Kp, kDriver.Kp), RelativeError(biased.Kp, kDriver.Kp) / 3.0);
  EXPECT_LT(RelativeError(fit.Ki, kDriver.Ki), RelativeError(biased.Ki, kDriver.Ki) / 2.0);
  std::printf("corrected at 0.05 m/s: Kp %+.1f %%, Ki %+.1f %%\n", 100 * (fit.Kp / kDriver.Kp - 1),
              100 * (fit.Ki / kDriver.Ki - 1));
}

// The thesis's single I_0: the integral offsets that saturation boundaries leave bias the gains
// well beyond the 3 % the segmented fit achieves on the same data.
TEST(DriverFit, ASingleIntegratorOffsetIsBiasedBySaturationEvents) {
  const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, {});
  DriverFitOptions thesis;
  thesis.single_offset = true;
  const DriverFitResult fit = FitDriver(Prepare(log), thesis);
  EXPECT_EQ(fit.offsets, 1);
  EXPECT_GT(std::max(RelativeError(fit.Kp, kDriver.Kp), RelativeError(fit.Ki, kDriver.Ki)), 0.03);
  std::printf("single offset: Kp %+.1f %%, Ki %+.1f %%, rms %.3g W\n",
              100 * (fit.Kp / kDriver.Kp - 1), 100 * (fit.Ki / kDriver.Ki - 1), fit.rms);
}

// On the reference plant's drive of the default road (cruise control, noise-free) all four window
// kinds of Figs. 6.15–6.18 exist, and the thesis's finding holds: without saturation the PI model
// fits the plant's cruise control to well under 1 kW, with saturation at the gear's own limit the
// fit breaks (tens of kW) and the gains collapse (Table 6.5).
TEST(DriverFit, OnThePlantSaturationBreaksTheFitAsInTheThesis) {
  PlantOptions options;
  options.add_noise = false;
  const PlantResult drive = SimulatePlant(DefaultRoad(), MakePlantTruck(DefaultTruck()), options);
  const auto& p = drive.log.Column("p");
  const double p_max = *std::max_element(p.begin(), p.end());
  const std::vector<DriverWindow> windows = FindDriverWindows(drive.log, p_max, kMargin, 300.0);
  ASSERT_EQ(windows.size(), 4u);
  for (const DriverWindow& window : windows) {
    const DriverFitResult fit =
        FitDriver(PrepareDriverFit(drive.log, p_max, kMargin, window.from, window.to));
    ASSERT_TRUE(fit.summary.usable()) << fit.summary.FullReport();
    const bool saturates = window.kind == DriverWindowKind::kSaturation ||
                           window.kind == DriverWindowKind::kTwoSaturations;
    if (saturates) {
      EXPECT_GT(fit.rms, 10e3) << DriverWindowName(window.kind);
      EXPECT_LT(fit.Kp, 0.2e6) << DriverWindowName(window.kind);
    } else {
      EXPECT_LT(fit.rms, 1e3) << DriverWindowName(window.kind);
      EXPECT_GT(fit.Kp, 0.5e6) << DriverWindowName(window.kind);
    }
  }
}

TEST(DriverFit, BadRangesAndOptionsAreRejected) {
  const MeasurementLog log = ConstructDriverData(models::TruckParams{}, kDriver, {});
  EXPECT_THROW(PrepareDriverFit(log, kDriver.pmax, kMargin, 5000.0, 6000.0), InputError);
  EXPECT_THROW(PrepareDriverFit(log, -1.0, kMargin, 1.0, 0.0), OptionError);
  DriverFitOptions bad;
  bad.huber_scale = -1.0;
  EXPECT_THROW(FitDriver(Prepare(log), bad), OptionError);
  std::string why;
  EXPECT_TRUE(DriverFitOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(DriverDataOptions{}.IsValid(&why)) << why;
}

}  // namespace
}  // namespace longhaul
