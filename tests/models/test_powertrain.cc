// The plant's powertrain (models/powertrain.h): table interpolation, the linear transmission
// loss (P1) and its inverse (P2), the driveline (P3)–(P4) against hand calculations, the
// equivalent mass (P5) in closed form, the shift polygons (P6), and the templated code under
// ceres::Jet against the closed-form derivatives.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "models/powertrain.h"
#include "models/truck.h"

namespace longhaul {
namespace {

using models::InterpolateTable;
using models::PowertrainParams;
using models::TransmissionInputTorque;
using models::TransmissionLoss;
using models::TransmissionOutputTorque;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kRpm = std::numbers::pi / 30.0;

// A small powertrain with round numbers, so every expected value is a hand calculation.
PowertrainParams TwoGearPowertrain() {
  PowertrainParams p;
  p.engine.speed = {100.0, 200.0};
  p.engine.full_torque = {1000.0, 2000.0};
  p.engine.drag_torque = {-100.0, -300.0};
  p.engine.idle_speed = 100.0;
  p.engine.max_speed = 200.0;
  p.engine.inertia = 4.0;
  p.engine.auxiliary_power = 5000.0;
  models::Gear low;
  low.ratio = 4.0;
  low.loss = {10.0, 0.1, 0.02};
  models::Gear high;
  high.ratio = 1.0;
  p.gears = {low, high};
  p.axle_ratio = 2.5;
  p.axle_loss = {40.0, 0.0, 0.015};
  return p;
}

TEST(InterpolateTable, KnotsLinearBetweenAndHeldBeyond) {
  const std::vector<double> x = {1.0, 2.0, 4.0};
  const std::vector<double> y = {10.0, 30.0, 20.0};
  EXPECT_EQ(InterpolateTable(x, y, 1.0), 10.0);
  EXPECT_EQ(InterpolateTable(x, y, 2.0), 30.0);
  EXPECT_EQ(InterpolateTable(x, y, 4.0), 20.0);
  EXPECT_DOUBLE_EQ(InterpolateTable(x, y, 1.5), 20.0);
  EXPECT_DOUBLE_EQ(InterpolateTable(x, y, 3.0), 25.0);
  EXPECT_EQ(InterpolateTable(x, y, 0.0), 10.0);
  EXPECT_EQ(InterpolateTable(x, y, 9.0), 20.0);
  EXPECT_EQ(InterpolateTable(std::vector<double>{5.0}, std::vector<double>{7.0}, 1.0), 7.0);
}

// (P1) by hand: c_0 = 10, c_1 = 0.1 per rad/s, c_2 = 0.02, i = 4, ω = 50 rad/s.
TEST(TransmissionLoss, OutputTorqueByHand) {
  const TransmissionLoss loss{10.0, 0.1, 0.02};
  // Driving, T_in = 1000: L = 10 + 5 + 20 = 35, T_out = 965 · 4.
  EXPECT_DOUBLE_EQ(TransmissionOutputTorque(loss, 4.0, 50.0, 1000.0), 3860.0);
  // Motoring, T_in = −500: L = 10 + 5 + 10 = 25, T_out = −525 · 4 (the loss adds to the drag).
  EXPECT_DOUBLE_EQ(TransmissionOutputTorque(loss, 4.0, 50.0, -500.0), -2100.0);
  // No torque in: the loss alone, −15 · 4.
  EXPECT_DOUBLE_EQ(TransmissionOutputTorque(loss, 4.0, 50.0, 0.0), -60.0);
}

// (P2) inverts (P1) on both sides of the kink at T_in = 0 and at the kink itself. The round
// trip of a few operations on numbers up to 1e4 is exact to a few ulps of 1e4.
TEST(TransmissionLoss, InputTorqueInvertsOutputTorque) {
  const TransmissionLoss loss{5.06, 0.00506 / kRpm, 0.02};
  for (double omega : {0.0, 60.0, 220.0}) {
    for (double torque : {-3000.0, -150.0, -1e-3, 0.0, 1e-3, 40.0, 2300.0}) {
      const double out = TransmissionOutputTorque(loss, 11.64, omega, torque);
      EXPECT_NEAR(TransmissionInputTorque(loss, 11.64, omega, out), torque, 64 * kEps * 1e4)
          << omega << " " << torque;
    }
  }
}

TEST(TransmissionLoss, OutputIsContinuousAndIncreasing) {
  const TransmissionLoss loss{40.0, 0.0, 0.015};
  double previous = -std::numeric_limits<double>::infinity();
  for (double torque = -5000.0; torque <= 5000.0; torque += 0.5) {
    const double out = TransmissionOutputTorque(loss, 2.59, 100.0, torque);
    EXPECT_GT(out, previous);
    if (std::isfinite(previous)) {
      // The slope is i (1 ± c_2) ≤ 2.59 · 1.015, so a 0.5 Nm step moves the output by at most
      // 1.32 Nm: no jump anywhere, the kink at 0 included. 1e-9 Nm covers the rounding of
      // outputs up to 1.3e4 Nm (a few ulps, 1e-11).
      EXPECT_LE(out - previous, 0.5 * 2.59 * 1.015 + 1e-9);
    }
    previous = out;
  }
}

// (P3)–(P4): engine speed and wheel torque in gear 1 by hand.
TEST(Driveline, EngineSpeedAndWheelTorqueByHand) {
  const PowertrainParams p = TwoGearPowertrain();
  // ω = v i_g i_a / r = 10 · 4 · 2.5 / 0.5 = 200 rad/s.
  EXPECT_DOUBLE_EQ(models::EngineSpeed(p, 1, 10.0, 0.5), 200.0);
  EXPECT_DOUBLE_EQ(models::TotalRatio(p, 2), 2.5);
  // Gear 1 at ω = 100 with T_c = 1000: gearbox L = 10 + 10 + 20 = 40 → 960 · 4 = 3840 Nm;
  // axle L = 40 + 0.015 · 3840 = 97.6 → (3840 − 97.6) · 2.5 = 9356 Nm.
  EXPECT_DOUBLE_EQ(models::WheelTorqueFromClutch(p, 1, 100.0, 1000.0), 9356.0);
  EXPECT_NEAR(models::ClutchTorqueForWheel(p, 1, 100.0, 9356.0), 1000.0, 1e-9);
  // Gear 2 (no gearbox loss): axle only, (1000 − 40 − 15) · 2.5.
  EXPECT_DOUBLE_EQ(models::WheelTorqueFromClutch(p, 2, 100.0, 1000.0), 2362.5);
}

// A lossless driveline multiplies the torque by i_g i_a exactly and conserves power.
TEST(Driveline, LosslessConservesPower) {
  PowertrainParams p = TwoGearPowertrain();
  p.gears[0].loss = {};
  p.axle_loss = {};
  const double v = 12.0;
  const double r = 0.49;
  const double omega = models::EngineSpeed(p, 1, v, r);
  const double tau = models::WheelTorqueFromClutch(p, 1, omega, 1500.0);
  EXPECT_DOUBLE_EQ(tau, 1500.0 * 10.0);
  EXPECT_NEAR(tau * v / r, 1500.0 * omega, 1e-9 * 1500.0 * omega);
}

TEST(Engine, LimitsAndAuxiliaries) {
  const models::EngineParams e = TwoGearPowertrain().engine;
  EXPECT_DOUBLE_EQ(models::FullLoadTorque(e, 150.0), 1500.0);
  EXPECT_DOUBLE_EQ(models::DragTorque(e, 150.0), -200.0);
  // P_aux / ω, with ω at least idle.
  EXPECT_DOUBLE_EQ(models::AuxiliaryTorque(e, 200.0), 25.0);
  EXPECT_DOUBLE_EQ(models::AuxiliaryTorque(e, 50.0), 50.0);
  EXPECT_DOUBLE_EQ(models::MaxClutchTorque(e, 200.0), 1975.0);
  EXPECT_DOUBLE_EQ(models::MinClutchTorque(e, 200.0), -325.0);
}

// (P5): m + J_wheel/r² + J_e (i_g i_a / r)², and no engine term with the clutch open.
TEST(EquivalentMass, LumpsTheEngineWhileCoupled) {
  const PowertrainParams p = TwoGearPowertrain();
  models::TruckParams truck;
  truck.m = 30000.0;
  truck.J_wheel = 200.0;
  truck.r_wheel = 0.5;
  EXPECT_DOUBLE_EQ(models::CoupledEquivalentMass(truck, p, 0), 30000.0 + 800.0);
  EXPECT_DOUBLE_EQ(models::CoupledEquivalentMass(truck, p, 1), 30000.0 + 800.0 + 4.0 * 400.0);
  EXPECT_DOUBLE_EQ(models::CoupledEquivalentMass(truck, p, 2), 30000.0 + 800.0 + 4.0 * 25.0);
}

TEST(ShiftPolygon, InterpolatesAgainstTorque) {
  models::ShiftPolygon polygon;
  polygon.torque = {0.0, 1000.0, 2000.0};
  polygon.down_speed = {60.0, 60.0, 120.0};
  polygon.up_speed = {130.0, 130.0, 200.0};
  EXPECT_DOUBLE_EQ(models::DownshiftSpeed(polygon, 1500.0), 90.0);
  EXPECT_DOUBLE_EQ(models::UpshiftSpeed(polygon, 1500.0), 165.0);
  EXPECT_DOUBLE_EQ(models::DownshiftSpeed(polygon, -500.0), 60.0);
  EXPECT_DOUBLE_EQ(models::UpshiftSpeed(polygon, 9000.0), 200.0);
}

// The code is templated: under ceres::Jet the derivative of (P1) with respect to T_in is
// i (1 − c_2) for T_in > 0 and i (1 + c_2) for T_in < 0, and with respect to ω it is −c_1 i.
TEST(TransmissionLoss, JetDerivativesMatchClosedForm) {
  using Jet = ceres::Jet<double, 2>;
  const models::BasicTransmissionLoss<Jet> loss{Jet(10.0), Jet(0.1), Jet(0.02)};
  for (double torque : {800.0, -800.0}) {
    const Jet out = TransmissionOutputTorque(loss, Jet(4.0), Jet(50.0, 0), Jet(torque, 1));
    const double c2 = torque > 0 ? -0.02 : 0.02;
    EXPECT_DOUBLE_EQ(out.v[1], 4.0 * (1.0 + c2));
    EXPECT_DOUBLE_EQ(out.v[0], -0.1 * 4.0);
  }
}

}  // namespace
}  // namespace longhaul
