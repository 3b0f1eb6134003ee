// The thesis-form model integrator (Function 1): the recursion of the interfaces written out by
// hand, the analytic steady states on a constant road (free and saturated), first-order
// convergence against a second method (the fast RK4 integrator), closed loop #2 against #1 where
// unsaturated, the speed floor, and no allocation after the first call.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "formats/road.h"
#include "prediction/fast_integrator.h"
#include "prediction/thesis_integrator.h"
#include "tests/prediction/prediction_testing.h"

namespace longhaul::prediction {
namespace {

using models::DriverModel;
using testing::MakeRoad;

// The resisting force of (2.1) and the equivalent mass, written out here (not the models'
// functions) so the tests below compare the integrator with an independent formula.
double ForceByHand(const models::TruckParams& p, double v, double theta) {
  return p.C_roll * p.m * p.g * std::cos(theta) + 0.5 * p.CdAf * p.rho_a * (v - p.W) * (v - p.W) +
         p.m * p.g * std::sin(theta);
}
double MassByHand(const models::TruckParams& p) {
  return p.m + p.J_wheel / (p.r_wheel * p.r_wheel);
}

ClosedLoop Loop(DriverModel model) {
  ClosedLoop loop;
  loop.model = model;
  return loop;
}

// A plan filled in by hand: constant grid, the given limits and slopes.
RoadPlan HandPlan(const std::vector<double>& vlim, const std::vector<double>& theta, double ds) {
  RoadPlan plan;
  plan.s0 = 100.0;
  plan.ds = ds;
  plan.vlim = vlim;
  plan.theta = theta;
  for (std::size_t i = 0; i < vlim.size(); ++i) {
    plan.s.push_back(100.0 + static_cast<double>(i) * ds);
    plan.alt.push_back(0.0);
  }
  return plan;
}

// Function 1 of the thesis, as the interfaces state it, for both drivers.
Prediction Function1ByHand(const RoadPlan& plan, const ClosedLoop& loop, double v0, double I0) {
  const models::TruckParams& T = loop.truck;
  const models::DriverParams& D = loop.driver;
  Prediction out;
  double v = v0, I = I0, t = 0.0;
  out.s.push_back(plan.s[0]);
  out.v.push_back(v);
  out.I.push_back(I);
  out.t.push_back(t);
  for (std::size_t i = 0; i + 1 < plan.s.size(); ++i) {
    const double e = plan.vlim[i] - v;
    const double p = loop.model == DriverModel::kModel1 ? D.Kp * e + D.Ki * I : D.Kp * e + I;
    const double psat = std::clamp(p, -D.pmax, D.pmax);
    const double dv = (psat / v - ForceByHand(T, v, plan.theta[i])) / (MassByHand(T) * v);
    const double dI = loop.model == DriverModel::kModel1 ? (std::abs(p) < D.pmax ? e / v : 0.0)
                                                         : (D.Ki * e + (psat - p) / D.Kb) / v;
    if (i == 0) {
      out.p.push_back(psat);
      out.tau.push_back(psat * T.r_wheel / v);
    }
    t += plan.ds / v;
    v += plan.ds * dv;
    I += plan.ds * dI;
    out.s.push_back(plan.s[i + 1]);
    out.v.push_back(v);
    out.I.push_back(I);
    out.t.push_back(t);
    out.p.push_back(psat);
    out.tau.push_back(psat * T.r_wheel / v);
  }
  return out;
}

// Relative agreement of two runs of the same recursion: the integrator evaluates the same
// operations through the model functions, in another order; 1e-12 allows a few hundred
// roundings over these short runs and catches any difference of formula or index.
constexpr double kSameRecursion = 1e-12;

void ExpectSameRows(const Prediction& a, const Prediction& b, double tolerance) {
  ASSERT_EQ(a.rows(), b.rows());
  for (std::size_t i = 0; i < a.rows(); ++i) {
    EXPECT_EQ(a.s[i], b.s[i]);
    EXPECT_NEAR(a.v[i], b.v[i], tolerance * std::abs(b.v[i])) << "v row " << i;
    EXPECT_NEAR(a.t[i], b.t[i], tolerance * std::max(1.0, std::abs(b.t[i]))) << "t row " << i;
    EXPECT_NEAR(a.I[i], b.I[i], tolerance * std::max(1.0, std::abs(b.I[i]))) << "I row " << i;
    EXPECT_NEAR(a.p[i], b.p[i], tolerance * std::max(1.0, std::abs(b.p[i]))) << "p row " << i;
    EXPECT_NEAR(a.tau[i], b.tau[i], tolerance * std::max(1.0, std::abs(b.tau[i])))
        << "tau row " << i;
  }
}

TEST(ThesisIntegrator, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(ThesisIntegratorOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(ClosedLoop{}.IsValid(&why)) << why;
}

// Six steps through a change of limit that saturates the power (both limits) and back.
TEST(ThesisIntegrator, IsFunction1OfTheThesis) {
  const RoadPlan plan = HandPlan({22.0, 22.0, 26.0, 26.0, 15.0, 15.0, 15.0},
                                 {0.01, 0.02, -0.01, 0.0, 0.03, -0.04}, 2.0);
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    const double I0 = model == DriverModel::kModel1 ? 0.3 : 6e4;
    const Prediction by_hand = Function1ByHand(plan, loop, 21.0, I0);
    Prediction out;
    const PredictionSummary& summary = PredictThesisForm(plan, loop, {21.0, I0, 0.0}, &out);
    ASSERT_TRUE(summary.ok()) << summary.message;
    EXPECT_EQ(summary.steps, 6u);
    ExpectSameRows(out, by_hand, kSameRecursion);
    // The run saturates both ways, so both branches of the recursion were exercised.
    EXPECT_EQ(*std::max_element(out.p.begin(), out.p.end()), loop.driver.pmax);
    EXPECT_EQ(*std::min_element(out.p.begin(), out.p.end()), -loop.driver.pmax);
  }
}

TEST(ThesisIntegrator, InitialIntegratorFromPowerIs59) {
  ClosedLoop loop = Loop(DriverModel::kModel1);
  // (5.9): I = (p − K_p e)/K_i reproduces p; driver #2: I = p − K_p e.
  const double I1 = IntegratorFromPower(loop, 1.2e5, 0.4);
  EXPECT_NEAR(loop.driver.Kp * 0.4 + loop.driver.Ki * I1, 1.2e5, 1e-9);
  loop.model = DriverModel::kModel2;
  const double I2 = IntegratorFromPower(loop, 1.2e5, 0.4);
  EXPECT_NEAR(loop.driver.Kp * 0.4 + I2, 1.2e5, 1e-9);
}

// On a constant slope and limit the steady state is v = vlim, p = vlim·F(vlim) and
// τ = r_wheel F(vlim): started there (I from (5.9)), the recursion stays.
TEST(ThesisIntegrator, StaysAtTheAnalyticSteadyState) {
  const double theta = 0.01, vlim = 22.0;
  const Road road = MakeRoad({{0.0, vlim, 0.0}, {10000.0, vlim, 10000.0 * std::tan(theta)}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 5000.0, 1.0});
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    const double force = ForceByHand(loop.truck, vlim, theta);
    const double power = vlim * force;
    const double torque = loop.truck.r_wheel * force;
    Prediction out;
    ASSERT_TRUE(
        PredictThesisForm(plan, loop, {vlim, IntegratorFromPower(loop, power, 0.0), 0.0}, &out)
            .ok());
    // Rounding only: the fixed point holds to a few ulps per step over 5000 steps.
    for (std::size_t i = 0; i < out.rows(); i += 500) {
      EXPECT_NEAR(out.v[i], vlim, 1e-10) << i;
      EXPECT_NEAR(out.tau[i], torque, 1e-8 * torque) << i;
      EXPECT_NEAR(out.t[i], static_cast<double>(i) / vlim, 1e-9) << i;
    }
  }
}

// From a perturbed state (below the limit, integrator empty) the loop converges to the same
// analytic steady state: its slowest rate is ~0.02 1/m, so 30 km leave nothing but rounding.
TEST(ThesisIntegrator, ConvergesToTheAnalyticSteadyState) {
  const double theta = -0.005, vlim = 24.0;
  const Road road = MakeRoad({{0.0, vlim, 0.0}, {40000.0, vlim, 40000.0 * std::tan(theta)}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 30000.0, 1.0});
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    Prediction out;
    ASSERT_TRUE(PredictThesisForm(plan, loop, {vlim - 3.0, 0.0, 0.0}, &out).ok());
    const double torque = loop.truck.r_wheel * ForceByHand(loop.truck, vlim, theta);
    EXPECT_NEAR(out.v.back(), vlim, 1e-9);
    EXPECT_NEAR(out.tau.back(), torque, 1e-6 * std::abs(torque));
  }
}

// On a climb the truck cannot take at the limit, p saturates and v falls to the crawl speed v*
// with p_max = v* F(v*), found here by bisection; τ → p_max r_wheel / v*.
TEST(ThesisIntegrator, SaturatedClimbReachesTheCrawlSpeed) {
  const double theta = 0.06, vlim = 22.0;
  const Road road = MakeRoad({{0.0, vlim, 0.0}, {40000.0, vlim, 40000.0 * std::tan(theta)}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 20000.0, 1.0});
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    double low = 1.0, high = vlim;  // v F(v) − p_max changes sign in between
    for (int k = 0; k < 200; ++k) {
      const double mid = 0.5 * (low + high);
      (mid * ForceByHand(loop.truck, mid, theta) > loop.driver.pmax ? high : low) = mid;
    }
    const double crawl = 0.5 * (low + high);
    ASSERT_LT(crawl, vlim - 3.0);
    Prediction out;
    ASSERT_TRUE(PredictThesisForm(plan, loop, {vlim, 0.0, 0.0}, &out).ok());
    EXPECT_NEAR(out.v.back(), crawl, 1e-9);
    EXPECT_EQ(out.p.back(), loop.driver.pmax);
    EXPECT_NEAR(out.tau.back(), loop.driver.pmax * loop.truck.r_wheel / crawl, 1e-6);
  }
}

// Euler's error at the end of 2.6 km of the Appendix A road, against the fast integrator's
// RK4 solution (a second method, converged: its step is 0.5 m), halves with the step.
TEST(ThesisIntegrator, ConvergesAtFirstOrder) {
  const Road road = ParseRoad(testing::kAppendixA, "appendix-a");
  FastIntegratorOptions fine;
  fine.max_step = 0.5;
  fine.output = FastOutput::kGrid;
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    const double vlim = road.vlim.front();
    const double I0 = IntegratorFromPower(loop, 8e4, 0.8);
    const InitialState start{vlim - 0.8, I0, 0.0};
    std::vector<double> errors_v, errors_tau;
    for (double ds : {2.0, 1.0, 0.5, 0.25}) {
      const RoadPlan plan = MakeRoadPlan(road, {0.0, 2598.0, ds});
      Prediction euler, reference;
      ASSERT_TRUE(PredictThesisForm(plan, loop, start, &euler).ok());
      FastIntegrator rk4(fine);
      ASSERT_TRUE(rk4.Predict(plan, loop, start, &reference).ok());
      // The loop stays unsaturated, where both drivers are smooth.
      for (double p : euler.p) ASSERT_LT(std::abs(p), loop.driver.pmax);
      // Compare at 2000 m, inside a piece (a grid point on every ds).
      const std::size_t k = static_cast<std::size_t>(std::lround(2000.0 / ds));
      errors_v.push_back(std::abs(euler.v[k] - reference.v[k]));
      errors_tau.push_back(std::abs(euler.tau[k] - reference.tau[k]));
    }
    for (std::size_t j = 0; j + 1 < errors_v.size(); ++j) {
      std::printf("driver #%d, halving %zu: log2 of the error ratio, v %.3f, tau %.3f\n",
                  model == DriverModel::kModel1 ? 1 : 2, j,
                  std::log2(errors_v[j] / errors_v[j + 1]),
                  std::log2(errors_tau[j] / errors_tau[j + 1]));
      // First order: the ratio of errors at ds and ds/2 is 2 up to O(ds) terms; 0.85-1.15 in
      // log2 (ratios 1.8-2.2) leaves room for them at ds = 2 m and rejects order 0.5 or 2.
      EXPECT_NEAR(std::log2(errors_v[j] / errors_v[j + 1]), 1.0, 0.15) << "v, step " << j;
      EXPECT_NEAR(std::log2(errors_tau[j] / errors_tau[j + 1]), 1.0, 0.15) << "tau, step " << j;
    }
  }
}

// Where neither saturates, #2 with I₂ = K_i I₁ is #1 exactly: p = K_p e + I₂ = K_p e + K_i I₁
// and dI₂/ds = K_i e/v = K_i dI₁/ds, whatever K_b (its term (p_sat − p)/K_b is zero). From the
// first saturated step on they differ: #1 stops integrating, #2 back-calculates.
TEST(ThesisIntegrator, Driver2IsDriver1WhereUnsaturated) {
  const Road road = ParseRoad(testing::kAppendixA, "appendix-a");
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 2598.0, 1.0});
  const ClosedLoop loop1 = Loop(DriverModel::kModel1);
  const double I1 = IntegratorFromPower(loop1, 8e4, 0.8);
  Prediction one, two;
  ASSERT_TRUE(PredictThesisForm(plan, loop1, {road.vlim.front() - 0.8, I1, 0.0}, &one).ok());
  for (double p : one.p) ASSERT_LT(std::abs(p), loop1.driver.pmax);
  for (double Kb : {1e-2, 1.0, 1e2}) {
    ClosedLoop loop2 = Loop(DriverModel::kModel2);
    loop2.driver.Kb = Kb;
    ASSERT_TRUE(
        PredictThesisForm(plan, loop2, {road.vlim.front() - 0.8, loop1.driver.Ki * I1, 0.0}, &two)
            .ok());
    // The two differ in rounding only (K_i I₁ against I₂): 1e-10 relative over 2598 steps.
    for (std::size_t i = 0; i < one.rows(); ++i) {
      ASSERT_NEAR(two.v[i], one.v[i], 1e-10 * one.v[i]) << "Kb " << Kb << " row " << i;
      ASSERT_NEAR(two.tau[i], one.tau[i], 1e-10 * std::abs(one.tau[i]) + 1e-9) << i;
      ASSERT_NEAR(two.I[i], loop1.driver.Ki * one.I[i], 1e-10 * std::abs(two.I[i]) + 1e-6) << i;
    }
  }
}

TEST(ThesisIntegrator, Driver2LeavesDriver1AtTheFirstSaturation) {
  // A rise of the limit by 4 m/s saturates the power at once.
  const Road road = MakeRoad({{0.0, 20.0, 0.0}, {300.0, 24.0, 0.0}, {3000.0, 24.0, 0.0}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 2000.0, 1.0});
  const ClosedLoop loop1 = Loop(DriverModel::kModel1);
  ClosedLoop loop2 = Loop(DriverModel::kModel2);
  const double p0 = 20.0 * ForceByHand(loop1.truck, 20.0, 0.0);
  Prediction one, two;
  ASSERT_TRUE(
      PredictThesisForm(plan, loop1, {20.0, IntegratorFromPower(loop1, p0, 0.0), 0.0}, &one).ok());
  ASSERT_TRUE(
      PredictThesisForm(plan, loop2, {20.0, IntegratorFromPower(loop2, p0, 0.0), 0.0}, &two).ok());
  const std::size_t first_saturated = static_cast<std::size_t>(
      std::find(one.p.begin(), one.p.end(), loop1.driver.pmax) - one.p.begin());
  ASSERT_EQ(first_saturated, 301u);  // p_{i+1} = psat_i: the step from 300 m
  for (std::size_t i = 0; i <= first_saturated; ++i) {
    ASSERT_NEAR(two.v[i], one.v[i], 1e-10 * one.v[i]) << i;
  }
  double largest = 0.0;
  for (std::size_t i = 0; i < one.rows(); ++i)
    largest = std::max(largest, std::abs(two.v[i] - one.v[i]));
  EXPECT_GT(largest, 1e-3);  // the anti-windup schemes differ once saturated
}

// A climb of 20 % at 50 kW: the crawl speed (0.7 m/s) is below the floor of 1 m/s.
TEST(ThesisIntegrator, StopsAtTheSpeedFloor) {
  const Road road = MakeRoad({{0.0, 22.0, 0.0}, {200.0, 22.0, 0.0}, {2000.0, 22.0, 360.0}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 1900.0, 1.0});
  ClosedLoop loop = Loop(DriverModel::kModel1);
  loop.driver.pmax = 5e4;
  Prediction out;
  const PredictionSummary& summary = PredictThesisForm(plan, loop, {22.0, 0.0, 0.0}, &out);
  EXPECT_EQ(summary.status, PredictionStatus::kSpeedBelowFloor);
  EXPECT_NE(summary.message.find("below the floor 1 m/s"), std::string::npos) << summary.message;
  ASSERT_GT(out.rows(), 200u);
  ASSERT_LT(out.rows(), plan.s.size());
  EXPECT_EQ(summary.stop_position, plan.s[out.rows()]);
  for (std::size_t i = 0; i < out.rows(); ++i) {
    ASSERT_GE(out.v[i], 1.0);
    ASSERT_TRUE(std::isfinite(out.tau[i]) && std::isfinite(out.t[i]));
  }
}

TEST(ThesisIntegrator, RefusesBadStarts) {
  const RoadPlan plan =
      MakeRoadPlan(MakeRoad({{0.0, 22.0, 0.0}, {100.0, 22.0, 0.0}}), {0.0, 50.0, 1.0});
  Prediction out;
  EXPECT_EQ(PredictThesisForm(plan, ClosedLoop{}, {0.5, 0.0, 0.0}, &out).status,
            PredictionStatus::kSpeedBelowFloor);
  EXPECT_EQ(out.rows(), 0u);
  EXPECT_EQ(PredictThesisForm(plan, ClosedLoop{}, {NAN, 0.0, 0.0}, &out).status,
            PredictionStatus::kNonFinite);
  ClosedLoop loop = Loop(DriverModel::kModel2);
  loop.driver.Kb = 0.0;
  const PredictionSummary& summary = PredictThesisForm(plan, loop, {20.0, 0.0, 0.0}, &out);
  EXPECT_EQ(summary.status, PredictionStatus::kInvalidInput);
  EXPECT_NE(summary.message.find("Kb"), std::string::npos) << summary.message;
}

// A plan of zero steps (a stop right ahead) gives the one row of the initial state.
TEST(ThesisIntegrator, ZeroLengthPlanGivesTheInitialRow) {
  const Road road =
      MakeRoad({{0.0, 22.0, 0.0}, {100.5, 0.0, 0.0}, {200.0, 22.0, 0.0}}, {0.0, 20.0, 0.0});
  const RoadPlan plan = MakeRoadPlan(road, {100.0, 50.0, 1.0});
  ASSERT_EQ(plan.steps(), 0u);
  Prediction out;
  ASSERT_TRUE(PredictThesisForm(plan, ClosedLoop{}, {20.0, 0.1, 0.0}, &out).ok());
  ASSERT_EQ(out.rows(), 1u);
  const ClosedLoop loop;
  const double p =
      std::clamp(loop.driver.Kp * 2.0 + loop.driver.Ki * 0.1, -loop.driver.pmax, loop.driver.pmax);
  EXPECT_NEAR(out.p[0], p, 1e-9);
  EXPECT_NEAR(out.tau[0], p * loop.truck.r_wheel / 20.0, 1e-9);
}

TEST(ThesisIntegrator, AllocatesNothingAfterTheFirstCall) {
  const Road road = ParseRoad(testing::kAppendixA, "appendix-a");
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 2598.0, 1.0});
  const ClosedLoop loop;
  Prediction out;
  ASSERT_TRUE(PredictThesisForm(plan, loop, {20.0, 0.1, 0.0}, &out).ok());
  const std::size_t before = testing::AllocationCount();
  ASSERT_TRUE(PredictThesisForm(plan, loop, {21.0, 0.2, 0.0}, &out).ok());
  EXPECT_EQ(testing::AllocationCount(), before);
}

}  // namespace
}  // namespace longhaul::prediction
