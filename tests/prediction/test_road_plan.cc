// The road plan (5.2.1), checked against the definitions in the interfaces written out here: the
// grid s_i = s0 + i·ds with n = round(H/ds), alt by linear interpolation, vlim of the last point
// at or before s_i, θ_i = atan(Δalt/ds); the cuts at the road's end and at stops; the refusal to
// start inside a stop's zero stretch; and the pieces the fast integrator steps over. Every road
// format goes through the same plan.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/errors.h"
#include "formats/road.h"
#include "prediction/road_plan.h"
#include "problems/default_road.h"
#include "tests/prediction/prediction_testing.h"

namespace longhaul::prediction {
namespace {

using testing::MakeRoad;

// Positions, altitudes and slopes below are sums and quotients of a few doubles; 1e-12 m (or
// rad) is a thousand times their rounding error and far below any wrong index or formula.
constexpr double kExact = 1e-12;

// A hand-made road: a rise, a dip, a change of limit at 250 m (not on a 1 m grid point at 0.5).
Road HandRoad() {
  return MakeRoad({{0.0, 20.0, 100.0},
                   {100.0, 20.0, 102.0},
                   {250.5, 25.0, 101.0},
                   {400.0, 25.0, 101.0},
                   {1000.0, 22.0, 107.0}});
}

// alt(s) by the definition: linear between the neighbouring points.
double AltitudeByHand(const Road& road, double s) {
  for (std::size_t j = 0; j + 1 < road.size(); ++j) {
    if (s >= road.s[j] && s <= road.s[j + 1]) {
      return road.alt[j] +
             (road.alt[j + 1] - road.alt[j]) * (s - road.s[j]) / (road.s[j + 1] - road.s[j]);
    }
  }
  return road.alt.back();
}

// vlim(s) by the definition: the last point at or before s.
double LimitByHand(const Road& road, double s) {
  double vlim = road.vlim.front();
  for (std::size_t j = 0; j < road.size(); ++j) {
    if (road.s[j] <= s) vlim = road.vlim[j];
  }
  return vlim;
}

TEST(RoadPlan, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(RoadPlanOptions{}.IsValid(&why)) << why;
}

TEST(RoadPlan, GridInterpolationAndSlopeFollowTheDefinition) {
  const Road road = HandRoad();
  const RoadPlan plan = MakeRoadPlan(road, {10.0, 600.4, 1.0});  // n = round(600.4) = 600
  ASSERT_EQ(plan.steps(), 600u);
  ASSERT_EQ(plan.s.size(), 601u);
  EXPECT_EQ(plan.cut, HorizonCut::kNone);
  for (std::size_t i = 0; i <= plan.steps(); ++i) {
    const double s = 10.0 + static_cast<double>(i) * 1.0;
    EXPECT_EQ(plan.s[i], s);
    EXPECT_NEAR(plan.alt[i], AltitudeByHand(road, s), kExact) << "at s = " << s;
    EXPECT_EQ(plan.vlim[i], LimitByHand(road, s)) << "at s = " << s;
  }
  for (std::size_t i = 0; i < plan.steps(); ++i) {
    const double by_hand =
        std::atan((AltitudeByHand(road, plan.s[i + 1]) - AltitudeByHand(road, plan.s[i])) / 1.0);
    EXPECT_NEAR(plan.theta[i], by_hand, kExact) << "θ_" << i;
  }
  // Inside a piece the slope is the piece's: atan(2/100) on the first, atan(−1/150.5) on the next.
  EXPECT_NEAR(plan.theta[0], std::atan(0.02), kExact);
  EXPECT_NEAR(plan.theta[150], std::atan(-1.0 / 150.5), kExact);
  // The limit changes at the first grid point at or after 250.5 m: 251 m.
  EXPECT_EQ(plan.vlim[240], 20.0);  // s = 250
  EXPECT_EQ(plan.vlim[241], 25.0);  // s = 251
}

TEST(RoadPlan, StepCountRoundsTheHorizon) {
  const Road road = HandRoad();
  EXPECT_EQ(MakeRoadPlan(road, {0.0, 10.4, 1.0}).steps(), 10u);
  EXPECT_EQ(MakeRoadPlan(road, {0.0, 10.6, 1.0}).steps(), 11u);
  EXPECT_EQ(MakeRoadPlan(road, {0.0, 3.0, 0.25}).steps(), 12u);
}

TEST(RoadPlan, CutAtTheRoadsEnd) {
  const Road road = HandRoad();
  const RoadPlan plan = MakeRoadPlan(road, {500.0, 3000.0, 1.0});
  EXPECT_EQ(plan.cut, HorizonCut::kRoadEnd);
  EXPECT_EQ(plan.cut_position, 1000.0);
  EXPECT_EQ(plan.requested_steps, 3000u);
  EXPECT_EQ(plan.steps(), 500u);
  EXPECT_EQ(plan.end(), 1000.0);
  EXPECT_NE(plan.Describe().find("cut at the road's end at 1000 m"), std::string::npos)
      << plan.Describe();
  // A step that does not divide the distance ends at the last grid point before the end.
  const RoadPlan coarse = MakeRoadPlan(road, {500.0, 3000.0, 3.0});
  EXPECT_EQ(coarse.steps(), 166u);  // 500 + 166·3 = 998 ≤ 1000 < 1001
  EXPECT_EQ(coarse.end(), 998.0);
}

TEST(RoadPlan, WholeHorizonSaysSo) {
  const RoadPlan plan = MakeRoadPlan(HandRoad(), {0.0, 300.0, 1.0});
  EXPECT_EQ(plan.cut, HorizonCut::kNone);
  EXPECT_NE(plan.Describe().find("planned in full"), std::string::npos) << plan.Describe();
}

// A stop (VECTO style: limit 0 from the stop to the next point, here 200 m later).
Road RoadWithStop() {
  return MakeRoad({{0.0, 20.0, 0.0},
                   {400.0, 20.0, 4.0},
                   {500.5, 0.0, 5.0},
                   {700.0, 20.0, 5.0},
                   {2000.0, 20.0, 5.0}},
                  {0.0, 0.0, 30.0, 0.0, 0.0});
}

TEST(RoadPlan, CutAtAStop) {
  const RoadPlan plan = MakeRoadPlan(RoadWithStop(), {100.0, 3000.0, 1.0});
  EXPECT_EQ(plan.cut, HorizonCut::kStop);
  EXPECT_EQ(plan.cut_position, 500.5);
  EXPECT_EQ(plan.end(), 500.0);                        // the last grid point before the stop
  for (double vlim : plan.vlim) EXPECT_GT(vlim, 0.0);  // never a zero limit inside the plan
  EXPECT_NE(plan.Describe().find("cut at the stop at 500.5 m"), std::string::npos)
      << plan.Describe();
  // A horizon that ends before the stop is not cut.
  EXPECT_EQ(MakeRoadPlan(RoadWithStop(), {100.0, 300.0, 1.0}).cut, HorizonCut::kNone);
}

TEST(RoadPlan, StartInsideAStopIsRefused) {
  const Road road = RoadWithStop();
  RoadPlan plan;
  std::string why;
  for (double s0 : {500.5, 600.0, 699.9}) {
    EXPECT_EQ(BuildRoadPlan(road, {s0, 1000.0, 1.0}, &plan, &why), RoadPlanStatus::kStartInsideStop)
        << s0;
    EXPECT_NE(why.find("inside the stop at 500.5 m"), std::string::npos) << why;
    EXPECT_NE(why.find("start at or after 700 m"), std::string::npos) << why;
    EXPECT_TRUE(plan.s.empty());
  }
  EXPECT_THROW(MakeRoadPlan(road, {600.0, 1000.0, 1.0}), OptionError);
  // Where the road resumes, the plan starts.
  EXPECT_EQ(BuildRoadPlan(road, {700.0, 1000.0, 1.0}, &plan, &why), RoadPlanStatus::kOk);
  EXPECT_EQ(plan.vlim.front(), 20.0);
}

TEST(RoadPlan, StartOutsideTheRoadIsRefused) {
  const Road road = HandRoad();
  RoadPlan plan;
  std::string why;
  EXPECT_EQ(BuildRoadPlan(road, {-1.0, 100.0, 1.0}, &plan, &why),
            RoadPlanStatus::kStartOutsideRoad);
  EXPECT_NE(why.find("runs from 0 to 1000 m"), std::string::npos) << why;
  EXPECT_EQ(BuildRoadPlan(road, {1000.0, 100.0, 1.0}, &plan, &why),
            RoadPlanStatus::kStartOutsideRoad);
}

TEST(RoadPlan, BadOptionsAreRefusedWithTheReason) {
  const Road road = HandRoad();
  RoadPlan plan;
  std::string why;
  EXPECT_EQ(BuildRoadPlan(road, {0.0, 100.0, 0.0}, &plan, &why), RoadPlanStatus::kInvalidOptions);
  EXPECT_NE(why.find("ds = 0 m must be positive"), std::string::npos) << why;
  EXPECT_EQ(BuildRoadPlan(road, {0.0, 0.4, 1.0}, &plan, &why), RoadPlanStatus::kInvalidOptions);
  EXPECT_NE(why.find("shorter than half a step"), std::string::npos) << why;
  EXPECT_EQ(BuildRoadPlan(road, {NAN, 100.0, 1.0}, &plan, &why), RoadPlanStatus::kInvalidOptions);
  EXPECT_EQ(BuildRoadPlan(road, {0.0, -5.0, 1.0}, &plan, &why), RoadPlanStatus::kInvalidOptions);
}

// The pieces cover [s_0, s_n] without gaps, each with the slope and limit of its part of the road.
TEST(RoadPlan, PiecesFollowTheRoad) {
  const Road road = HandRoad();
  const RoadPlan plan = MakeRoadPlan(road, {10.0, 950.0, 1.0});  // ends at 960 m
  ASSERT_EQ(plan.segments.size(), 4u);
  EXPECT_EQ(plan.segments.front().start, 10.0);
  EXPECT_EQ(plan.segments.back().end, plan.end());
  const double expected_ends[] = {100.0, 250.5, 400.0, 960.0};
  const double expected_slopes[] = {0.02, -1.0 / 150.5, 0.0, 6.0 / 600.0};
  const double expected_limits[] = {20.0, 20.0, 25.0, 25.0};
  double altitude = plan.alt.front();
  for (std::size_t j = 0; j < plan.segments.size(); ++j) {
    const RoadSegment& piece = plan.segments[j];
    if (j > 0) {
      EXPECT_EQ(piece.start, plan.segments[j - 1].end);
    }
    EXPECT_EQ(piece.end, expected_ends[j]);
    EXPECT_NEAR(piece.slope, expected_slopes[j], kExact);
    EXPECT_EQ(piece.vlim, expected_limits[j]);
    EXPECT_NEAR(piece.cos_theta, std::cos(std::atan(expected_slopes[j])), kExact);
    EXPECT_NEAR(piece.sin_theta, std::sin(std::atan(expected_slopes[j])), kExact);
    EXPECT_NEAR(piece.alt_start, altitude, 1e-9);
    altitude += piece.slope * (piece.end - piece.start);
  }
  EXPECT_NEAR(altitude, plan.alt.back(), 1e-9);
}

// Rows repeating one gradient (VECTO's 1 m cycles) make one piece; the altitude stays exact.
TEST(RoadPlan, PiecesOfEqualSlopeMerge) {
  std::string vdri = "<s>,<v>,<grad>,<stop>\n";
  for (int s = 0; s <= 500; ++s) {
    vdri += std::to_string(s) + ",80," + (s < 300 ? "1.5" : "-2") + ",0\n";
  }
  const Road road = ParseRoad(vdri, "one-metre.vdri");
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 500.0, 1.0});
  ASSERT_EQ(plan.segments.size(), 2u);
  EXPECT_EQ(plan.segments[0].end, 300.0);
  EXPECT_NEAR(plan.segments[0].slope, 0.015, 1e-12);
  EXPECT_NEAR(plan.segments[1].slope, -0.02, 1e-12);
  // θ = atan(grad/100), as the formats promise for VECTO cycles.
  EXPECT_NEAR(plan.theta[10], std::atan(0.015), 1e-12);
  EXPECT_NEAR(plan.theta[400], std::atan(-0.02), 1e-12);
}

TEST(RoadPlan, AppendixARoadMatrix) {
  const Road road = ParseRoad(testing::kAppendixA, "appendix-a.txt");
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 3000.0, 1.0});
  EXPECT_EQ(plan.cut, HorizonCut::kRoadEnd);
  EXPECT_EQ(plan.steps(), 2598u);
  // 1000 → 1028.05 m: −0.29 m over 28.05 m.
  EXPECT_NEAR(plan.theta[1010], std::atan(-0.29 / 28.05), kExact);
  EXPECT_NEAR(plan.theta[500], std::atan(0.01 / 1000.0), kExact);
  EXPECT_EQ(plan.segments.size(), 30u);
}

// The compressed VECTO Long Haul cycle: stops at 0 and 899 m hold vlim = 0 until the next row.
TEST(RoadPlan, VectoLongHaulStops) {
  const std::filesystem::path cycle =
      std::filesystem::path(LONGHAUL_VECTO_DIR) / "v3.0.1/MissionCycles/LongHaul.vdri";
  if (!std::filesystem::exists(cycle)) GTEST_SKIP() << cycle << " does not exist";
  const Road road = ReadRoad(cycle);
  RoadPlan plan;
  std::string why;
  EXPECT_EQ(BuildRoadPlan(road, {0.0, 3000.0, 1.0}, &plan, &why), RoadPlanStatus::kStartInsideStop);
  ASSERT_EQ(BuildRoadPlan(road, {9.0, 3000.0, 1.0}, &plan, &why), RoadPlanStatus::kOk) << why;
  EXPECT_EQ(plan.cut, HorizonCut::kStop);
  EXPECT_EQ(plan.cut_position, 899.0);
  EXPECT_EQ(plan.end(), 899.0);
  EXPECT_EQ(BuildRoadPlan(road, {950.0, 3000.0, 1.0}, &plan, &why),
            RoadPlanStatus::kStartInsideStop);
  EXPECT_NE(why.find("start at or after 1029 m"), std::string::npos) << why;
}

TEST(RoadPlan, DefaultRoad) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {0.0, 65000.0, 1.0});
  EXPECT_EQ(plan.cut, HorizonCut::kRoadEnd);
  EXPECT_EQ(plan.steps(), 64000u);
  double altitude = plan.alt.front();
  for (const RoadSegment& piece : plan.segments)
    altitude += piece.slope * (piece.end - piece.start);
  EXPECT_NEAR(altitude, plan.alt.back(), 1e-6);  // 64 km of merged pieces, rounding only
}

TEST(RoadPlan, RebuildingReusesMemory) {
  const Road road = DefaultRoad();
  RoadPlan plan;
  ASSERT_EQ(BuildRoadPlan(road, {0.0, 3000.0, 1.0}, &plan), RoadPlanStatus::kOk);
  const double* data = plan.theta.data();
  ASSERT_EQ(BuildRoadPlan(road, {1000.0, 2000.0, 1.0}, &plan), RoadPlanStatus::kOk);
  EXPECT_EQ(plan.theta.data(), data);
  EXPECT_EQ(plan.s.front(), 1000.0);
}

}  // namespace
}  // namespace longhaul::prediction
