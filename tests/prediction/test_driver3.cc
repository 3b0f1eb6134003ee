// Closed loop #3 (models/closed_loop3.h, prediction/driver3_integrator.h): its reduction to
// closed loop #2, the tractive limit of each gear against an independent computation from the
// powertrain's tables, the traction interruption of a shift, the overspeed on a descent, the
// coasting and braking before a lower limit, and no allocation after the first call.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "formats/powertrain_file.h"
#include "models/launch.h"
#include "prediction/drive_evaluation.h"
#include "prediction/driver3_integrator.h"
#include "prediction/thesis_integrator.h"
#include "tests/prediction/prediction_testing.h"

namespace longhaul::prediction {
namespace {

using testing::MakeRoad;

// The VECTO 40 t truck of data/trucks (its powertrain in SI).
Driver3Loop VectoLoop() {
  const PlantTruck truck =
      ReadPlantTruck(std::string(LONGHAUL_SOURCE_DIR) + "/data/trucks/vecto-40t-reference.json");
  Driver3Loop loop;
  loop.truck = truck.truck.params;
  loop.has_powertrain = true;
  loop.powertrain = truck.powertrain.params;
  loop.shift = ShiftRulesOf(truck.powertrain.shift);
  return loop;
}

// A road of straight pieces (s, vlim, alt) and its plan from s0 over `horizon`.
RoadPlan Plan(const std::vector<std::vector<double>>& points, double s0, double horizon,
              double ds = 1.0) {
  return MakeRoadPlan(MakeRoad(points), {s0, horizon, ds});
}

// With no powertrain (constant limit ±p_max), no preview, no brakes and no acceleration limit,
// closed loop #3 is closed loop #2 (5.6): the same rows. The two evaluate the same expressions in
// a different order (the division by m_eq and by v), a few ulp per step; over 3000 steps of a
// stable loop that stays far below 1e-9 relative.
TEST(Driver3, ReducesToClosedLoop2) {
  // Hills steep enough to saturate the power in both directions, and a change of the limit.
  const RoadPlan plan = Plan(
      {{0, 22, 0}, {800, 22, 40}, {1500, 18, 40}, {2200, 18, -30}, {3200, 22, -30}}, 0.0, 3000.0);
  ClosedLoop two;
  two.model = models::DriverModel::kModel2;
  Driver3Loop three;
  three.truck = two.truck;
  three.driver.Kp = two.driver.Kp;
  three.driver.Ki = two.driver.Ki;
  three.driver.Kb = two.driver.Kb;
  three.driver.pmax = two.driver.pmax;
  three.driver.preview_distance = 0.0;
  three.driver.max_brake_deceleration = 0.0;
  three.driver.acceleration_limit = 0.0;
  const InitialState start{15.0, 1e5, 0.0};
  Prediction a, b;
  ASSERT_TRUE(PredictThesisForm(plan, two, start, &a).ok());
  Driver3Integrator integrator;
  ASSERT_TRUE(integrator.Predict(plan, three, start, &b).ok()) << b.summary.message;
  ASSERT_EQ(a.rows(), b.rows());
  bool saturated_high = false, saturated_low = false;
  for (std::size_t i = 0; i < a.rows(); ++i) {
    const auto near = [](double x, double y) {
      return std::abs(x - y) <= 1e-9 * std::max(1.0, std::abs(y));
    };
    ASSERT_TRUE(near(b.v[i], a.v[i])) << "row " << i << ": " << b.v[i] << " vs " << a.v[i];
    ASSERT_TRUE(near(b.t[i], a.t[i])) << "row " << i;
    ASSERT_TRUE(near(b.I[i], a.I[i])) << "row " << i;
    ASSERT_TRUE(near(b.p[i], a.p[i])) << "row " << i;
    ASSERT_TRUE(near(b.tau[i], a.tau[i])) << "row " << i;
    saturated_high |= a.p[i] == two.driver.pmax;
    saturated_low |= a.p[i] == -two.driver.pmax;
  }
  EXPECT_TRUE(saturated_high && saturated_low) << "the road should saturate both ways";
}

// Full load in each gear: the predicted wheel power is the full-load curve less the
// auxiliaries through that gear's ratio and loss and the axle's, computed here from the
// truck file's tables by hand.
double FullLoadWheelPowerByHand(const models::PowertrainParams& p, double r, int gear, double v) {
  const double ig = p.gears[gear - 1].ratio, ia = p.axle_ratio;
  const double w = v * ig * ia / r;
  const std::vector<double>& x = p.engine.speed;
  const std::vector<double>& y = p.engine.full_torque;
  double full = y.back();
  if (w <= x.front()) full = y.front();
  for (std::size_t k = 0; k + 1 < x.size(); ++k) {
    if (w >= x[k] && w < x[k + 1]) full = y[k] + (w - x[k]) / (x[k + 1] - x[k]) * (y[k + 1] - y[k]);
  }
  const double clutch = full - p.engine.auxiliary_power / std::max(w, p.engine.idle_speed);
  const models::TransmissionLoss& g = p.gears[gear - 1].loss;
  const double gearbox =
      (clutch - g.constant - g.per_speed * w - g.fraction * std::abs(clutch)) * ig;
  const models::TransmissionLoss& a = p.axle_loss;
  const double wheel =
      (gearbox - a.constant - a.per_speed * (w / ig) - a.fraction * std::abs(gearbox)) * ia;
  return wheel * v / r;
}

TEST(Driver3, FullLoadWheelPowerInEachGear) {
  Driver3Loop loop = VectoLoop();
  loop.driver.acceleration_limit = 0.0;
  loop.driver.preview_distance = 0.0;
  const double r = loop.truck.r_wheel;
  for (int gear = 1; gear <= loop.powertrain.gear_count(); ++gear) {
    // 1300 rpm in this gear, on the flat, with the PI far above the full load.
    const double w = 1300.0 * std::acos(-1.0) / 30.0;
    const double v0 = w * r / (loop.powertrain.gears[gear - 1].ratio * loop.powertrain.axle_ratio);
    const RoadPlan plan = Plan({{0, 30, 0}, {1000, 30, 0}}, 0.0, 20.0, 0.5);
    Driver3Integrator integrator({kDefaultSpeedFloor, gear, /*fixed_gear=*/true});
    Driver3Trace trace;
    Prediction out;
    ASSERT_TRUE(integrator.Predict(plan, loop, {v0, 1e7, 0.0}, &out, &trace).ok())
        << out.summary.message;
    for (std::size_t i = 0; i + 1 < out.rows(); ++i) {
      ASSERT_EQ(trace.gear[i], gear);
      // p_{i+1} is the power of step i, at v_i. Relative 1e-12: a handful of roundings.
      const double expected = FullLoadWheelPowerByHand(loop.powertrain, r, gear, out.v[i]);
      EXPECT_NEAR(out.p[i + 1], expected, 1e-12 * expected) << "gear " << gear << " row " << i;
    }
  }
}

// A shift takes the wheel power away for exactly the shift time: Σ φ_i ds/v_i = t_shift per
// shift (to rounding of ~n ulp of the time), i.e. the distance v·t_shift, and the speed falls
// while the traction is interrupted on the flat.
TEST(Driver3, ShiftInterruptsTractionForTheShiftTime) {
  Driver3Loop loop = VectoLoop();
  loop.driver.acceleration_limit = 0.0;
  const RoadPlan plan = Plan({{0, 25, 0}, {5000, 25, 0}}, 0.0, 3000.0, 0.5);
  Driver3Integrator integrator({kDefaultSpeedFloor, 6});
  Driver3Trace trace;
  Prediction out;
  ASSERT_TRUE(integrator.Predict(plan, loop, {6.0, 3e5, 0.0}, &out, &trace).ok())
      << out.summary.message;
  ASSERT_GE(trace.shifts, 2u) << "accelerating from 6 m/s in gear 6 should shift up";
  double interrupted_time = 0.0;
  double interrupted_distance = 0.0, v_low = 1e9, v_high = 0.0;
  for (std::size_t i = 0; i + 1 < out.rows(); ++i) {
    const double phi = trace.interrupted[i];
    if (phi > 0.0) {
      interrupted_time += phi * plan.ds / out.v[i];
      interrupted_distance += phi * plan.ds;
      v_low = std::min(v_low, out.v[i]);
      v_high = std::max(v_high, out.v[i]);
    }
    if (phi == 1.0) {
      EXPECT_EQ(out.p[i + 1], -trace.brake_power[i]) << "row " << i;
      EXPECT_LT(out.v[i + 1], out.v[i]) << "no traction on the flat: the speed falls, row " << i;
    }
  }
  const double t_shift = loop.shift.traction_interruption * static_cast<double>(trace.shifts);
  EXPECT_NEAR(interrupted_time, t_shift, 1e-9 * t_shift);
  EXPECT_GE(interrupted_distance, v_low * t_shift);
  EXPECT_LE(interrupted_distance, v_high * t_shift);
}

// On a long 4 % descent at 80 km/h, the engine's drag cannot hold the speed: the prediction runs
// above the set speed and the brakes hold it at the set speed plus the tolerance. The brake
// controller tracks v_set + δ with the time constant T_b; on the 1 m grid its Euler error is
// O(ds·a/v) ≈ 0.02 m/s at most, the tolerance below.
TEST(Driver3, OverspeedOnADescentStaysBelowTheTolerance) {
  const Driver3Loop loop = VectoLoop();
  const double v_set = 80.0 / 3.6;
  const RoadPlan plan = Plan({{0, v_set, 0}, {500, v_set, 0}, {3500, v_set, -120}}, 0.0, 3500.0);
  Driver3Integrator integrator;
  Driver3Trace trace;
  Prediction out;
  ASSERT_TRUE(integrator.Predict(plan, loop, {v_set, 0.0, 0.0}, &out, &trace).ok())
      << out.summary.message;
  double highest = 0.0;
  for (std::size_t i = 0; i < out.rows(); ++i) highest = std::max(highest, out.v[i]);
  const double tolerance = loop.driver.overspeed;
  EXPECT_GT(highest, v_set + 0.9 * tolerance) << "the truck should use the tolerance";
  EXPECT_LE(highest, v_set + tolerance + 0.02);
  // At the end of the descent the brakes act and the PI is at the drag.
  EXPECT_GT(trace.brake_power[out.rows() - 2], 0.0);
}

// Before a drop of the limit from 80 to 60 km/h, the prediction coasts (the wheel power is the
// engine drag or less) from where the speed crosses the coasting curve, and arrives at the new
// limit at or below it (the braking curve; the same 0.02 m/s Euler margin as above).
TEST(Driver3, CoastsAndArrivesAtALowerLimit) {
  const Driver3Loop loop = VectoLoop();
  const double v_high = 80.0 / 3.6, v_low = 60.0 / 3.6;
  const RoadPlan plan = Plan({{0, v_high, 0}, {2000, v_low, 0}, {4000, v_low, 0}}, 0.0, 3000.0);
  Driver3Integrator integrator;
  Driver3Trace trace;
  Prediction out;
  ASSERT_TRUE(integrator.Predict(plan, loop, {v_high, 0.0, 0.0}, &out, &trace).ok())
      << out.summary.message;
  const std::size_t drop = 2000;  // row of s = 2000 m
  EXPECT_LE(out.v[drop], v_low + 0.02);
  // Where the coasting curve is below the speed, no positive power.
  const double a = loop.driver.coast_deceleration;
  bool coasted = false;
  for (std::size_t i = 0; i < drop; ++i) {
    const double curve = std::sqrt(v_low * v_low + 2 * a * (2000.0 - out.s[i]));
    if (out.v[i] > curve && 2000.0 - out.s[i] <= loop.driver.preview_distance) {
      EXPECT_LE(out.p[i + 1], 0.0) << "row " << i;
      coasted = true;
    }
  }
  EXPECT_TRUE(coasted);
  // Far before the drop it cruises at the set speed.
  EXPECT_NEAR(out.v[500], v_high, 0.05);
}

// A 65 km prediction allocates nothing after the first call.
TEST(Driver3, NoAllocationAfterTheFirstCall) {
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan =
      Plan({{0, 22, 0}, {20000, 22, 100}, {40000, 16, 50}, {70000, 22, 0}}, 0.0, 65000.0);
  Driver3Integrator integrator;
  Driver3Trace trace;
  Prediction out;
  ASSERT_TRUE(integrator.Predict(plan, loop, {20.0, 0.0, 0.0}, &out, &trace).ok());
  const std::size_t before = testing::AllocationCount();
  ASSERT_TRUE(integrator.Predict(plan, loop, {20.0, 0.0, 0.0}, &out, &trace).ok());
  EXPECT_EQ(testing::AllocationCount(), before);
}

TEST(Driver3, RefusesOutOfRangeParameters) {
  Driver3Loop loop = VectoLoop();
  loop.driver.overspeed = std::nan("");
  std::string why;
  EXPECT_FALSE(loop.IsValid(&why));
  EXPECT_NE(why.find("overspeed"), std::string::npos) << why;
  loop = VectoLoop();
  const RoadPlan plan = Plan({{0, 22, 0}, {1000, 22, 0}}, 0.0, 100.0);
  Driver3Integrator integrator({kDefaultSpeedFloor, 13});
  Prediction out;
  EXPECT_EQ(integrator.Predict(plan, loop, {20.0, 0.0, 0.0}, &out).status,
            PredictionStatus::kInvalidInput);
}

}  // namespace
}  // namespace longhaul::prediction

namespace longhaul::prediction {
namespace {

// The evaluation against a drive that is the predictor's own prediction (written as a log on
// the same grid): the prediction from its first row reproduces it, so every error is zero but
// for rounding, and the vlim yardstick is the RMS of vlim − v computed here by hand.
TEST(DriveEvaluation, APredictionEvaluatedOnItselfHasNoError) {
  const Road road = MakeRoad({{0, 22, 0}, {1500, 22, 30}, {2500, 18, 30}, {5000, 18, -10}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 4000.0, 1.0});
  Predictor predictor;
  predictor.driver = 2;
  predictor.loop.model = models::DriverModel::kModel2;
  // Unsaturated at the start, so that (5.9)'s inverse gives back the same integrator state.
  const InitialState start{20.0, IntegratorFromPower(predictor.loop, 80000.0, 2.0), 0.0};
  Prediction out;
  ASSERT_TRUE(PredictThesisForm(plan, predictor.loop, start, &out).ok());
  ASSERT_LT(std::abs(out.p[0]), predictor.loop.driver.pmax);
  MeasurementLog log;
  log.AddColumn("t", out.t);
  log.AddColumn("s", out.s);
  log.AddColumn("v", out.v);
  log.AddColumn("p", out.p);
  const MeasuredDrive drive = MeasuredDrive::FromLog(log);
  const Evaluation e = EvaluatePredictor(road, predictor, drive, {0.0}, 3000.0);
  ASSERT_EQ(e.overall.starts, 1);
  // Rounding only: the start state is rebuilt from p_0 (a few ulp of 1e5 W).
  EXPECT_LT(e.overall.v_rmse, 1e-9);
  EXPECT_LT(e.overall.tau100_rmse, 1e-6);
  // The log's work is the rectangle rule with p and v of the same row, the prediction's the Euler
  // step's (p_{i+1} over [s_i, s_{i+1}] at v_i): they differ by at most Σ |Δ max(p, 0)|/v_i ds.
  double work = 0.0, bound = 0.0;
  for (std::size_t i = 0; i < 3000; ++i) {
    work += std::max(out.p[i + 1], 0.0) / out.v[i];
    bound += std::abs(std::max(out.p[i + 1], 0.0) - std::max(out.p[i], 0.0)) / out.v[i];
  }
  EXPECT_LE(e.overall.work_error_rms, bound / work * (1 + 1e-9));
  // and that difference is small against the 2.5 % the work figure is judged by.
  EXPECT_LT(bound / work, 0.01);
  double sum = 0.0;
  for (std::size_t i = 0; i <= 3000; ++i)
    sum += (plan.vlim[i] - out.v[i]) * (plan.vlim[i] - out.v[i]);
  EXPECT_NEAR(e.overall.vlim_rmse, std::sqrt(sum / 3001.0), 1e-12);
  ASSERT_EQ(e.at.size(), 2u);  // 1 and 3 km
  EXPECT_EQ(e.at[0].horizon, 1000.0);
}

// PredictFromDrive (the demo's stretch figure) starts where EvaluatePredictor does: from the log's
// speed, power and gear at s0. A log written from a closed-loop #3 prediction that starts in the
// log's gear is predicted again row for row (rounding only: the integrator state is rebuilt from
// p_0, a few ulp of 1e5 W), with the same shifts.
TEST(DriveEvaluation, PredictFromDriveStartsFromTheLogsStateAndGear) {
  const Road road = MakeRoad({{0, 22, 0}, {1000, 22, 0}, {2500, 22, 60}, {5000, 22, 40}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 4000.0, 1.0});
  Predictor predictor;
  predictor.driver = 3;
  predictor.loop3 = VectoLoop();
  const double v0 = 21.0, p0 = 100000.0;
  const InitialState start{
      v0, Driver3IntegratorFromPower(predictor.loop3.driver, p0, plan.vlim[0] - v0), 0.0};
  Driver3Integrator integrator;  // starts in the shift strategy's gear
  Prediction out;
  Driver3Trace trace;
  ASSERT_TRUE(integrator.Predict(plan, predictor.loop3, start, &out, &trace).ok());
  const int gear = static_cast<int>(trace.gear[0]);
  ASSERT_GT(gear, 6);
  ASSERT_NEAR(out.p[0], p0, 1e-6 * p0) << "p_0 must be the commanded power (no limit active)";
  ASSERT_GT(trace.shifts, 0u) << "the climb must make the loop shift";
  MeasurementLog log;
  log.AddColumn("t", out.t);
  log.AddColumn("s", out.s);
  log.AddColumn("v", out.v);
  log.AddColumn("p", out.p);
  log.AddColumn("gear", std::vector<double>(out.rows(), gear));
  const MeasuredDrive drive = MeasuredDrive::FromLog(log);
  Driver3Integrator other({kDefaultSpeedFloor, 6});  // the log's gear overrides this one
  Prediction again;
  Driver3Trace again_trace;
  ASSERT_TRUE(PredictFromDrive(plan, predictor, drive, &other, &again, &again_trace).ok());
  ASSERT_EQ(again.rows(), out.rows());
  for (std::size_t i = 0; i < out.rows(); ++i) {
    ASSERT_NEAR(again.v[i], out.v[i], 1e-9 * out.v[i]) << "row " << i;
  }
  EXPECT_EQ(again_trace.shifts, trace.shifts);
}

// Stops (issue 22): a flat road at 60 km/h with stops of 20 s at 1500 m and 25 s at 2600 m, one
// 4 km horizon through both (StopRule::kThrough).
struct StopScenario {
  Road road = testing::MakeRoad({{0, 60 / 3.6, 0},
                                 {1500, 0, 0},
                                 {1510, 60 / 3.6, 0},
                                 {2600, 0, 0},
                                 {2610, 60 / 3.6, 0},
                                 {6000, 60 / 3.6, 0}},
                                {0, 20, 0, 25, 0, 0});
  RoadPlan Through(double s0, double horizon) const {
    RoadPlanOptions options{s0, horizon, 1.0};
    options.stops = StopRule::kThrough;
    return MakeRoadPlan(road, options);
  }
};

// The plan goes on past both stops, lists them with their times, and drives the stop's stretch
// at the next limit; the thesis's rule still cuts at the first.
TEST(Stops, ThePlanOfClosedLoop3GoesPastStops) {
  const StopScenario x;
  const RoadPlan through = x.Through(0.0, 4000.0);
  EXPECT_EQ(through.cut, HorizonCut::kNone);
  ASSERT_EQ(through.stops.size(), 2u);
  EXPECT_EQ(through.stops[0].s, 1500.0);
  EXPECT_EQ(through.stops[0].time, 20.0);
  EXPECT_EQ(through.stops[1].time, 25.0);
  EXPECT_EQ(through.vlim[1505], 60 / 3.6);
  const RoadPlan cut = MakeRoadPlan(x.road, {0.0, 4000.0, 1.0});
  EXPECT_EQ(cut.cut, HorizonCut::kStop);
  EXPECT_TRUE(cut.stops.empty());
  // Refused: a stop inside the first metre, a stop without a time (a road built in memory).
  RoadPlan plan;
  RoadPlanOptions close{1499.5, 1000.0, 1.0};
  close.stops = StopRule::kThrough;
  EXPECT_EQ(BuildRoadPlan(x.road, close, &plan), RoadPlanStatus::kStopTooClose);
  Road untimed = x.road;
  untimed.stop[1] = 0.0;
  RoadPlanOptions options{0.0, 4000.0, 1.0};
  options.stops = StopRule::kThrough;
  std::string why;
  EXPECT_EQ(BuildRoadPlan(untimed, options, &plan, &why), RoadPlanStatus::kStopWithoutTime);
  EXPECT_NE(why.find("has no stop time"), std::string::npos) << why;
}

// Through two stops: at rest exactly at each stop's position, standing exactly the stop's time,
// launching in the starting gear (L1) with the clutch slipping, and on to the horizon's end.
TEST(Stops, BrakesToRestAtTheStopWaitsAndLaunches) {
  const StopScenario x;
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = x.Through(0.0, 4000.0);
  Driver3Integrator integrator;
  Driver3Trace trace;
  Prediction out;
  const double v0 = 60 / 3.6;
  ASSERT_TRUE(integrator.Predict(plan, loop, {v0, 0.0, 0.0}, &out, &trace).ok())
      << out.summary.message;
  ASSERT_EQ(out.rows(), 4001u);
  ASSERT_EQ(integrator.stops().size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const Driver3Stop& stop = integrator.stops()[k];
    const std::size_t row = static_cast<std::size_t>(stop.position);
    EXPECT_EQ(stop.position, plan.stops[k].s);
    EXPECT_EQ(out.v[row], 0.0);
    EXPECT_EQ(out.t[row], stop.arrival);
    EXPECT_TRUE(stop.launched);
    // The stand is an event: exactly the stop's time (one addition of doubles of order 100 s).
    EXPECT_NEAR(stop.departure - stop.arrival, plan.stops[k].time, 1e-12 * stop.departure);
    EXPECT_GT(out.t[row + 1], stop.departure);
    // The approach: no row before the stop at rest, speeds falling over its last 100 m.
    for (std::size_t i = row - 100; i < row; ++i) {
      EXPECT_GT(out.v[i], 0.0) << i;
      EXPECT_LE(out.v[i + 1], out.v[i] + 1e-12) << i;
    }
    // The launch: the starting gear of (L1) on the flat.
    const int start = models::StartingGear(loop.truck, loop.powertrain, loop.shift, 0.0);
    EXPECT_EQ(trace.gear[row + 1], start) << "row " << row + 1;
  }
  // Times increase along the rows, and by at least the stops' times in all.
  for (std::size_t i = 0; i + 1 < out.rows(); ++i) ASSERT_GT(out.t[i + 1], out.t[i]) << i;
  // Back to the limit before the end.
  EXPECT_NEAR(out.v.back(), v0, 0.5);
  EXPECT_GT(integrator.time_steps(), 0u);
}

// The time-domain segments converge as the time step h → 0: the arrival and departure times and
// the speeds after the launch with h = 0.1 s (the default) against h = 0.001 s (the reference).
// Forward Euler is first order: the arrival time's error is O(h) per second of the segment
// (~15 s of braking and launching), so a few tenths of a second at most for h = 0.1 s; and a
// different bound would mean the segment is not converging.
TEST(Stops, TheTimeSegmentsConvergeWithTheTimeStep) {
  const StopScenario x;
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = x.Through(0.0, 2400.0);
  const auto run = [&](double h, Prediction* out) {
    Driver3Options options;
    options.time_step = h;
    Driver3Integrator integrator(options);
    EXPECT_TRUE(integrator.Predict(plan, loop, {60 / 3.6, 0.0, 0.0}, out).ok());
    return integrator.stops().front();
  };
  Prediction coarse, fine;
  const Driver3Stop a = run(0.1, &coarse), b = run(0.001, &fine);
  EXPECT_NEAR(a.arrival, b.arrival, 0.5);
  EXPECT_NEAR(a.departure, b.departure, 0.5);
  double worst = 0.0;
  for (std::size_t i = 1500; i < 1700; ++i)
    worst = std::max(worst, std::abs(coarse.v[i] - fine.v[i]));
  EXPECT_LT(worst, 0.3);  // m/s, the launch's 200 m
}

// A start at a stop stands its whole time first; the MC of #3 refused below the floor elsewhere.
TEST(Stops, AStartAtAStopStandsThereFirst) {
  const StopScenario x;
  const Driver3Loop loop = VectoLoop();
  const RoadPlan plan = x.Through(1500.0, 1000.0);
  Driver3Integrator integrator;
  Prediction out;
  ASSERT_TRUE(integrator.Predict(plan, loop, {0.0, 0.0, 0.0}, &out).ok()) << out.summary.message;
  ASSERT_EQ(integrator.stops().size(), 1u);
  EXPECT_EQ(integrator.stops()[0].arrival, 0.0);
  EXPECT_EQ(integrator.stops()[0].departure, 20.0);
  EXPECT_EQ(out.v[0], 0.0);
  EXPECT_GT(out.t[1], 20.0);
}

// Closed loop #3 scores a horizon with a stop (skipped 0) and reports the stop's times against
// the log's stand.
TEST(DriveEvaluation, ClosedLoop3ScoresAHorizonWithAStop) {
  const StopScenario x;
  Predictor predictor;
  predictor.driver = 3;
  predictor.loop3 = VectoLoop();
  // The log: the prediction itself, sampled at 0.5 s, its stand included.
  const RoadPlan plan = x.Through(0.0, 2400.0);
  Driver3Integrator integrator;
  Prediction out;
  ASSERT_TRUE(integrator.Predict(plan, predictor.loop3, {60 / 3.6, 0.0, 0.0}, &out).ok());
  MeasurementLog log;
  std::vector<double> t, s, v, p;
  for (std::size_t i = 0; i < out.rows(); ++i) {
    t.push_back(out.t[i]);
    s.push_back(out.s[i]);
    v.push_back(out.v[i]);
    p.push_back(out.p[i]);
    if (i == 1500) {  // the stand: rows at the stop until the departure
      for (double tk = out.t[i] + 0.5; tk < integrator.stops()[0].departure; tk += 0.5) {
        t.push_back(tk), s.push_back(out.s[i]), v.push_back(0.0), p.push_back(0.0);
      }
    }
  }
  log.AddColumn("t", t);
  log.AddColumn("s", s);
  log.AddColumn("v", v);
  log.AddColumn("p", p);
  const Evaluation e =
      EvaluatePredictor(x.road, predictor, MeasuredDrive::FromLog(log), {0.0}, 2400.0);
  EXPECT_EQ(e.skipped_stop, 0);
  EXPECT_EQ(e.overall.starts, 1);
  EXPECT_EQ(e.at_stops.stops, 1);
  // On itself: the speeds agree (to the log's linear reading between rows, exact at them) and
  // the stop's times to the refinement between the log's samples (≤ one 0.5 s sample).
  EXPECT_LT(e.overall.v_rmse, 1e-9);
  EXPECT_LT(e.at_stops.stop_time_rmse, 0.5);
  EXPECT_LT(e.at_stops.launch_time_rmse, 0.5);
}

// A stop inside the horizon skips the start and counts it.
TEST(DriveEvaluation, AHorizonWithAStopIsSkippedAndCounted) {
  Road road = MakeRoad({{0, 22, 0}, {2000, 22, 0}, {2001, 22, 0}, {6000, 22, 0}});
  road.stop[1] = 30.0;
  MeasurementLog log;
  std::vector<double> t, s, v, p;
  for (int k = 0; k <= 300; ++k) {
    t.push_back(k);
    s.push_back(20.0 * k);
    v.push_back(20.0);
    p.push_back(60000.0);
  }
  log.AddColumn("t", t);
  log.AddColumn("s", s);
  log.AddColumn("v", v);
  log.AddColumn("p", p);
  Predictor predictor;
  const Evaluation e =
      EvaluatePredictor(road, predictor, MeasuredDrive::FromLog(log), {0.0, 2500.0}, 3000.0);
  EXPECT_EQ(e.skipped_stop, 1);
  EXPECT_EQ(e.overall.starts, 1);
}

}  // namespace
}  // namespace longhaul::prediction
