// Issue 25: the library's side of the README's promises under abuse. Each test failed before its
// fix: outputs as one transaction (all or none, devices written in place, links written
// through), a horizon cut at the road's end before its steps are counted, a bounded powertrain
// curve, and the data's information against the prior's.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "estimation/information_check.h"
#include "formats/atomic_file.h"
#include "formats/powertrain_file.h"
#include "formats/road.h"
#include "prediction/road_plan.h"
#include "tests/support/input_error_testing.h"
#include "tests/support/plant_truck_text.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path folder = fs::path(::testing::TempDir()) /
                          ("longhaul_issue25_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(folder);
  fs::create_directories(folder);
  return folder;
}

void WriteText(const fs::path& path, const std::string& text) {
  WriteFileAtomically(path, [&](std::ostream& out) { out << text; });
}

// --- Outputs as one transaction. --------------------------------------------------------------

TEST(OutputTransaction, WithoutCommitNothingIsLeft) {
  const fs::path folder = Scratch("rollback");
  WriteText(folder / "kept.txt", "before");
  {
    OutputTransaction transaction;
    transaction.Add(folder / "a.txt");
    transaction.Add(folder / "kept.txt");
    WriteText(folder / "a.txt", "a");
    WriteText(folder / "kept.txt", "after");
    // Not yet in place: the old content stays until Commit().
    EXPECT_FALSE(fs::exists(folder / "a.txt"));
    EXPECT_EQ(ReadWholeFile(folder / "kept.txt"), "before");
  }  // the command failed
  EXPECT_FALSE(fs::exists(folder / "a.txt"));
  EXPECT_EQ(ReadWholeFile(folder / "kept.txt"), "before");
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(folder)) files += entry.exists() ? 1 : 0;
  EXPECT_EQ(files, 1u) << "a temporary was left behind";
}

TEST(OutputTransaction, CommitPutsEveryOutputInPlace) {
  const fs::path folder = Scratch("commit");
  OutputTransaction transaction;
  transaction.Add(folder / "a.txt");
  transaction.Add(folder / "b.txt");
  WriteText(folder / "a.txt", "a");
  WriteText(folder / "b.txt", "b");
  WriteText(folder / "unlisted.txt", "c");  // not an output of the transaction: written at once
  EXPECT_TRUE(fs::exists(folder / "unlisted.txt"));
  transaction.Commit();
  EXPECT_EQ(ReadWholeFile(folder / "a.txt"), "a");
  EXPECT_EQ(ReadWholeFile(folder / "b.txt"), "b");
}

TEST(AtomicFile, ADeviceIsWrittenInPlace) {
  ASSERT_TRUE(fs::is_character_file("/dev/null"));
  WriteText("/dev/null", "nothing");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  OutputTransaction transaction;
  transaction.Add("/dev/null");
  WriteText("/dev/null", "nothing");
  transaction.Commit();
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST(AtomicFile, ASymbolicLinkIsWrittenThrough) {
  const fs::path folder = Scratch("link");
  fs::create_directories(folder / "real");
  fs::create_symlink("real/target.txt", folder / "link.txt");  // relative, dangling for now
  EXPECT_EQ(WriteDestination(folder / "link.txt"), folder / "real/target.txt");
  WriteText(folder / "link.txt", "through");
  EXPECT_TRUE(fs::is_symlink(folder / "link.txt"));
  EXPECT_EQ(ReadWholeFile(folder / "real" / "target.txt"), "through");
}

// --- A horizon past the road's end: cut first, then counted (docs/cli.md). ------------------

TEST(HorizonCut, AHorizonOfATrillionMetresIsCutAtTheRoadsEnd) {
  const Road road = ParseRoad("s,vlim,alt\n0,20,0\n65000,20,10\n", "r.csv");
  prediction::RoadPlan plan;
  std::string why;
  ASSERT_EQ(prediction::BuildRoadPlan(road, {0.0, 1e12, 1.0}, &plan, &why),
            prediction::RoadPlanStatus::kOk)
      << why;
  EXPECT_EQ(plan.cut, prediction::HorizonCut::kRoadEnd);
  EXPECT_EQ(plan.steps(), 65000u);
  EXPECT_EQ(plan.s.back(), 65000.0);
  EXPECT_NE(plan.Describe().find("of 1e+12 m planned"), std::string::npos) << plan.Describe();
}

TEST(HorizonCut, TheStepsPlannedAfterTheCutAreStillBounded) {
  // 2e9 m of road at 1 m: 2e9 steps even after the cut.
  const Road road = ParseRoad("s,vlim,alt\n0,20,0\n2e9,20,0\n", "long.csv");
  prediction::RoadPlan plan;
  std::string why;
  EXPECT_EQ(prediction::BuildRoadPlan(road, {0.0, 1e12, 1.0}, &plan, &why),
            prediction::RoadPlanStatus::kInvalidOptions);
  EXPECT_NE(why.find("needs 2000000000 steps"), std::string::npos) << why;
  EXPECT_TRUE(plan.s.empty());
}

// --- A powertrain curve is bounded in length, with a located error. -------------------------

TEST(PowertrainFile, AHugeFullLoadCurveIsALocatedError) {
  std::string speeds, torques, drags;
  const int points = 100000;
  for (int i = 0; i < points; ++i) {
    const std::string sep = i == 0 ? "" : ",";
    speeds += sep + std::to_string(600 + i * 0.014);
    torques += sep + "1500";
    drags += sep + "-100";
  }
  const std::string text = testing::ReplaceOnce(
      testing::ReplaceOnce(testing::ReplaceOnce(testing::kSmallPlantTruck,
                                                "[600, 1000, 1500, 2000]", "[" + speeds + "]"),
                           "[1000, 2000, 2000, 1500]", "[" + torques + "]"),
      "[-100, -150, -200, -250]", "[" + drags + "]");
  // Located at the 1001st speed (after the 1000th comma), on line 7 of the file.
  const std::size_t open = text.find('[', text.find("\"speed_rpm\""));
  std::size_t at = open + 1;
  for (int i = 0; i < 1000; ++i) at = text.find(',', at) + 1;
  const std::size_t column = at - (text.rfind('\n', open) + 1) + 1;
  EXPECT_TRUE(testing::ThrowsInputError([&] { ParsePlantTruck(text, "big.json"); }, "big.json", 7,
                                        column, "at most 1000 are read"));
}

// --- docs/formats.md and the reader agree on the shift keys. -----------------------------------

// Every `shift.KEY` of the powertrain table in docs/formats.md, read from the document itself, is
// accepted by the reader and reaches the shift rules the plant and closed loop #3 share (three
// documented keys were refused before issue 25). A key added to the document without a value here
// fails the test, so the two stay in step.
TEST(PowertrainFile, EveryShiftKeyTheDocumentListsIsRead) {
  const std::string doc = ReadWholeFile(std::string(LONGHAUL_SOURCE_DIR) + "/docs/formats.md");
  std::vector<std::string> keys;
  for (std::size_t at = doc.find("`shift."); at != std::string::npos;
       at = doc.find("`shift.", at + 1)) {
    const std::size_t end = doc.find('`', at + 1);
    const std::string key = doc.substr(at + 7, end - at - 7);
    if (key != "polygon" && std::find(keys.begin(), keys.end(), key) == keys.end()) {
      keys.push_back(key);
    }
  }
  ASSERT_GE(keys.size(), 11u) << "the table of docs/formats.md was not found";
  // A valid value, not the default, for each key.
  const std::map<std::string, std::string> values = {{"min_time_between_shifts", "3"},
                                                     {"downshift_after_upshift_delay", "7"},
                                                     {"upshift_after_downshift_delay", "8"},
                                                     {"upshift_min_acceleration", "0.25"},
                                                     {"traction_interruption", "0.5"},
                                                     {"torque_reserve", "0.3"},
                                                     {"skip_gears", "false"},
                                                     {"early_upshift", "false"},
                                                     {"start_acceleration", "0.7"},
                                                     {"start_torque_reserve", "0.1"},
                                                     {"launch_speed_rpm", "800"}};
  for (const std::string& key : keys) {
    ASSERT_TRUE(values.count(key))
        << "docs/formats.md lists shift." << key << ": give it a value in this test";
    const std::string text =
        testing::ReplaceOnce(testing::kSmallPlantTruck, "\"shift\": {",
                             "\"shift\": {\"" + key + "\": " + values.at(key) + ", ");
    PlantTruck truck;
    ASSERT_NO_THROW(truck = ParsePlantTruck(text, "shift.json")) << key;
    const ShiftStrategy& s = truck.powertrain.shift;
    const models::ShiftRules rules = ShiftRulesOf(s);
    if (key == "downshift_after_upshift_delay") {
      EXPECT_EQ(rules.downshift_after_upshift_delay, 7.0);
    } else if (key == "upshift_after_downshift_delay") {
      EXPECT_EQ(rules.upshift_after_downshift_delay, 8.0);
    } else if (key == "upshift_min_acceleration") {
      EXPECT_EQ(rules.upshift_min_acceleration, 0.25);
    } else if (key == "min_time_between_shifts") {
      EXPECT_EQ(rules.min_time_between_shifts, 3.0);
    } else if (key == "traction_interruption") {
      EXPECT_EQ(rules.traction_interruption, 0.5);
    } else if (key == "torque_reserve") {
      EXPECT_EQ(rules.torque_reserve, 0.3);
    } else if (key == "skip_gears") {
      EXPECT_FALSE(rules.skip_gears);
    } else if (key == "early_upshift") {
      EXPECT_FALSE(rules.early_upshift);
    } else if (key == "start_acceleration") {
      EXPECT_EQ(s.start_acceleration, 0.7);
    } else if (key == "start_torque_reserve") {
      EXPECT_EQ(s.start_torque_reserve, 0.1);
    } else if (key == "launch_speed_rpm") {
      EXPECT_NEAR(rules.launch_speed, 800.0 * std::numbers::pi / 30.0, 1e-12);
    }
  }
}

// --- The data's information against the prior's. --------------------------------------------

// P = diag(1/(q + d)) (prior q, data d per parameter, uncorrelated): λ = min (q + d)/q, in the
// direction of that parameter. Closed form; the tolerance is round-off of a 3×3 eigensolver.
TEST(InformationCheck, IsTheSmallestRatioOfPosteriorToPriorInformation) {
  ParameterVector q(3);
  q << 0.5, 2.0, 4.0;
  ParameterVector d(3);
  d << 1e6, 6.0, 1e3;  // the second parameter: (2 + 6)/2 = 4, the least informed
  ParameterMatrix covariance = ParameterMatrix::Zero(3, 3);
  for (int j = 0; j < 3; ++j) covariance(j, j) = 1.0 / (q(j) + d(j));
  const InformationCheck check = CheckInformation(covariance, q);
  ASSERT_TRUE(check.computed);
  EXPECT_NEAR(check.over_prior, 4.0, 1e-12);
  EXPECT_NEAR(std::abs(check.direction(1)), 1.0, 1e-12);
  const std::vector<std::string> names = {"C_roll", "CdAf", "W"};
  ASSERT_EQ(InformationWarnings(check, names, 10.0).size(), 1u);  // 4 < 10
  EXPECT_NE(InformationWarnings(check, names, 10.0)[0].find("CdAf 1.00"), std::string::npos);
  EXPECT_TRUE(InformationWarnings(check, names).empty());  // 4 > 2, the default
}

// One informed combination of two parameters (a constant force): rank-one data information
// g gᵀ plus the prior q I. In the direction orthogonal to g the posterior is the prior: λ = 1.
TEST(InformationCheck, ARankOneLogLeavesTheOtherDirectionAtThePrior) {
  ParameterVector q(2);
  q << 0.5, 0.5;
  const Eigen::Vector2d g(3000.0, 300.0);
  const Eigen::Matrix2d information = g * g.transpose() + 0.5 * Eigen::Matrix2d::Identity();
  const Eigen::Matrix2d p = information.inverse();
  ParameterMatrix covariance(2, 2);
  covariance << p(0, 0), p(0, 1), p(1, 0), p(1, 1);
  const InformationCheck check = CheckInformation(covariance, q);
  ASSERT_TRUE(check.computed);
  // The inverse of a matrix of condition 2e7 loses about 7 of 16 digits.
  EXPECT_NEAR(check.over_prior, 1.0, 1e-6);
  // The unit direction orthogonal to g = (3000, 300): (-0.0995, 0.995), up to sign.
  EXPECT_NEAR(std::abs(check.direction(1)), 3000.0 / std::hypot(3000.0, 300.0), 1e-6);
}

TEST(InformationCheck, NotComputedWithoutAPrior) {
  ParameterVector q(2);
  q << 0.5, 0.0;
  EXPECT_FALSE(CheckInformation(ParameterMatrix::Identity(2, 2), q).computed);
}

}  // namespace
}  // namespace longhaul
