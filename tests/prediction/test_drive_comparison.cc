// Predictions against the reference plant (problems/plant.h), an independent simulator of higher
// fidelity (engine, 12-speed gearbox, cruise controller with overspeed and brakes): started from
// the plant's state with the plant's true truck parameters, the closed loop #1 predicts the
// plant's speed better than the two naive predictions at every horizon, with a driver fitted on
// one half of the road and checked on the other; and the sensitivity findings of Section 6.5.1.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "formats/powertrain_file.h"
#include "formats/truck_file.h"
#include "prediction/drive_comparison.h"
#include "prediction/drive_evaluation.h"
#include "problems/default_road.h"
#include "problems/plant.h"
#include "problems/random.h"

namespace longhaul::prediction {
namespace {

// The default road in cruise mode: the plant starts at the limit and drives all 64 km.
struct PlantDrive {
  Road road = DefaultRoad();
  PlantTruck truck = MakePlantTruck(DefaultTruck());
  ReferenceDrive drive;
  PlantDrive() {
    PlantOptions options;
    options.add_noise = false;
    options.initial_speed = road.vlim.front();
    drive = ReferenceDrive::FromLog(SimulatePlant(road, truck, options).log);
  }
};
const PlantDrive& Plant() {
  static const PlantDrive plant;
  return plant;
}

// Starts every km with the whole horizon on the road, the first half for training.
std::vector<double> Starts(double horizon, double from, double to) {
  std::vector<double> starts;
  for (double s = from; s < to && s + horizon <= kDefaultRoadLength; s += 1000.0) {
    starts.push_back(s);
  }
  if (starts.empty()) starts.push_back(from);  // 65 km: the one start, cut at the road's end
  return starts;
}

TEST(DriveComparison, ReferenceDriveReadsThePlantByPosition) {
  const PlantDrive& plant = Plant();
  EXPECT_NEAR(plant.drive.start(), 0.0, 1e-9);
  EXPECT_NEAR(plant.drive.end(), kDefaultRoadLength, 30.0);  // the last log step
  // Cruise on the flat first kilometre: the plant holds its set speed, 80 km/h.
  EXPECT_NEAR(plant.drive.SpeedAt(500.0), 80.0 / 3.6, 0.05);
}

TEST(DriveComparison, FittedDriverPredictsThePlantBetterThanNaivePredictions) {
  const PlantDrive& plant = Plant();
  ClosedLoop start;
  start.truck = plant.truck.truck.params;  // the plant's true truck parameters
  const DriveFit fit =
      FitDriverToDrive(plant.road, start, plant.drive, Starts(3000.0, 0.0, 32000.0), 3000.0);
  ClosedLoop fitted = start;
  fitted.driver = fit.driver;
  std::printf(
      "fitted driver #1: Kp %.5g W s/m, Ki %.5g W/m, pmax %.5g W (training rmse %.3f "
      "m/s, %d evaluations)\n",
      fit.driver.Kp, fit.driver.Ki, fit.driver.pmax, fit.v_rmse, fit.evaluations);
  for (double horizon : {1000.0, 3000.0, 10000.0, 65000.0}) {
    const TrackingErrors all =
        CompareWithDrive(plant.road, fitted, plant.drive, Starts(horizon, 0.0, 64000.0), horizon,
                         1.0, IntegratorKind::kThesis);
    // Held out: the starts on the half of the road the fit did not see (none for 65 km, whose
    // one prediction from 0 covers the whole road).
    const bool whole_road = horizon > kDefaultRoadLength;
    const TrackingErrors held_out =
        whole_road
            ? all
            : CompareWithDrive(plant.road, fitted, plant.drive, Starts(horizon, 32000.0, 64000.0),
                               horizon, 1.0, IntegratorKind::kThesis);
    const TrackingErrors fast =
        CompareWithDrive(plant.road, fitted, plant.drive, Starts(horizon, 0.0, 64000.0), horizon,
                         1.0, IntegratorKind::kFast);
    std::printf(
        "horizon %5.0f m, %2d starts: rmse v %.3f m/s, tau %.0f Nm, final v %.3f m/s; "
        "held out (%d starts) v %.3f, tau %.0f; fast form v %.3f, tau %.0f; yardsticks "
        "v = v0 %.3f, v = vlim %.3f m/s\n",
        horizon, all.starts, all.v_rmse, all.tau_rmse, all.v_final_rmse, held_out.starts,
        held_out.v_rmse, held_out.tau_rmse, fast.v_rmse, fast.tau_rmse, all.constant_v_rmse,
        all.limit_v_rmse);
    EXPECT_EQ(all.failed, 0);
    // The model adds information over both naive predictions (the plant is independent truth).
    EXPECT_LT(all.v_rmse, 0.75 * all.limit_v_rmse) << horizon;
    EXPECT_LT(all.v_rmse, 0.75 * all.constant_v_rmse) << horizon;
    EXPECT_LT(held_out.v_rmse, 0.75 * held_out.limit_v_rmse) << horizon;
    // The two integrators differ by their integration error (~1e-3 m/s, test_fast_integrator),
    // three orders of magnitude below the model's mismatch with the plant.
    EXPECT_NEAR(fast.v_rmse, all.v_rmse, 0.01 * all.v_rmse) << horizon;
    EXPECT_NEAR(fast.tau_rmse, all.tau_rmse, 0.01 * all.tau_rmse) << horizon;
  }
}

// Section 6.5.1 on the plant's drive: predictions of the whole road (64 km) from its start with
// the Fig. 6.20 gains perturbed. Fluctuation is measured as the total variation per km of the
// predicted speed and torque on a 10 m grid (which does not count the Euler recursion's chatter
// along the saturation, 1e-4 m/s at 1 m).
struct Variation {
  double speed = 0.0;   // Σ|Δv| per km [m/s/km]
  double torque = 0.0;  // Σ|Δτ| per km [Nm/km]
  double v_rmse = 0.0;  // against the plant [m/s]
};

Variation Sensitivity(double kp_factor, double ki_factor) {
  const PlantDrive& plant = Plant();
  ClosedLoop loop;
  loop.truck = plant.truck.truck.params;
  loop.driver.Kp *= kp_factor;
  loop.driver.Ki *= ki_factor;
  const DrivePrediction d =
      PredictAlongDrive(plant.road, loop, plant.drive, 0.0, 65000.0, 1.0, IntegratorKind::kThesis);
  EXPECT_TRUE(d.predicted.summary.ok()) << d.predicted.summary.message;
  Variation variation;
  const Prediction& p = d.predicted;
  for (std::size_t i = 10; i < p.rows(); i += 10) {
    variation.speed += std::abs(p.v[i] - p.v[i - 10]);
    variation.torque += std::abs(p.tau[i] - p.tau[i - 10]);
  }
  for (std::size_t i = 0; i < p.rows(); ++i) {
    variation.v_rmse += (p.v[i] - d.drive_v[i]) * (p.v[i] - d.drive_v[i]);
  }
  const double km = (p.s.back() - p.s.front()) / 1000.0;
  variation.speed /= km;
  variation.torque /= km;
  variation.v_rmse = std::sqrt(variation.v_rmse / static_cast<double>(p.rows()));
  std::printf(
      "Kp x%g, Ki x%g: speed variation %.3f m/s/km, torque variation %.0f Nm/km, "
      "rmse v %.3f m/s\n",
      kp_factor, ki_factor, variation.speed, variation.torque, variation.v_rmse);
  return variation;
}

TEST(DriveComparison, SensitivityOfSection651) {
  const Variation nominal = Sensitivity(1.0, 1.0);
  const Variation kp_low = Sensitivity(0.1, 1.0);
  const Variation kp_high = Sensitivity(10.0, 1.0);
  const Variation ki_low = Sensitivity(1.0, 1e-4);
  const Variation ki_high = Sensitivity(1.0, 10.0);
  // "decreasing K_p one order of magnitude ... the predictions start to oscillate" (Fig. 6.21).
  EXPECT_GT(kp_low.speed, 1.3 * nominal.speed);
  EXPECT_GT(kp_low.torque, 1.3 * nominal.torque);
  // "K_p increased one order of magnitude ... the speed is fluctuating less" (Fig. 6.22).
  EXPECT_LT(kp_high.speed, nominal.speed);
  // "reducing K_i massively ... overall it has not a significant impact" (Fig. 6.23).
  EXPECT_NEAR(ki_low.v_rmse, nominal.v_rmse, 0.1 * nominal.v_rmse);
  // "increasing K_i one order of magnitude ... the torque is fluctuating more" (Fig. 6.24).
  EXPECT_GT(ki_high.torque, 1.2 * nominal.torque);
}

TEST(WhiteNoiseDeviation, FindsWhiteNoiseAndIgnoresASmoothSignal) {
  // White noise of deviation 0.3: the estimate's square is a mean of n squared second
  // differences, each of variance (E d⁴ − (E d²)²) = 2·(6σ²)² for Gaussian d, neighbours correlated
  // (lags 1 and 2: −4/6 and 1/6 for d, so 16/36 and 1/36 for d²), so its relative deviation is
  // √((2/n)(1 + 2(16 + 1)/36)) ≈ 2/√n, and the estimate's half that: 5 of them at n = 10⁵.
  NormalGenerator normal(11);
  constexpr int kSamples = 100000;
  std::vector<double> noise(kSamples);
  for (double& x : noise) x = 0.3 * normal();
  EXPECT_NEAR(WhiteNoiseDeviation(noise), 0.3, 0.3 * 5.0 * 1.0 / std::sqrt(kSamples));
  // A smooth signal, x = sin ωt at step Δt: Δ²x = −4 sin²(ωΔt/2)·x, so the estimate is
  // 4 sin²(ωΔt/2)·RMS(x)/√6 exactly up to the ends (whole periods: RMS(x) = 1/√2).
  const double omega = 0.5, dt = 0.1;
  std::vector<double> smooth;
  const int steps = static_cast<int>(std::round(200.0 * 2.0 * std::numbers::pi / omega / dt));
  for (int k = 0; k <= steps; ++k) smooth.push_back(std::sin(omega * dt * k));
  const double half = std::sin(omega * dt / 2.0);
  const double expected = 4.0 * half * half / std::sqrt(2.0) / std::sqrt(6.0);
  EXPECT_NEAR(WhiteNoiseDeviation(smooth), expected, 1e-3 * expected);
  EXPECT_EQ(WhiteNoiseDeviation({1.0, 2.0}), 0.0);
}

}  // namespace
}  // namespace longhaul::prediction
