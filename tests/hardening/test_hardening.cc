// Regression tests for the inputs issue 15 found to crash or misbehave (each is also in the fuzz
// corpus under fuzz/corpus/), and the round trips of every writer: what the project writes, it
// reads back to the same values (bit for bit: numbers are written with 17 significant digits, the
// shortest form that always reads back to the same double).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/driver_file.h"
#include "formats/measurement_log.h"
#include "formats/powertrain_file.h"
#include "formats/road.h"
#include "formats/truck_file.h"
#include "formats/vecto_trace.h"
#include "prediction/road_plan.h"
#include "tests/support/input_error_testing.h"

namespace longhaul {
namespace {

using testing::ThrowsInputError;

// Bitwise equality, so -0.0 against 0.0 and the last bit count.
void ExpectSameBits(const std::vector<double>& a, const std::vector<double>& b,
                    const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a[i]), std::bit_cast<std::uint64_t>(b[i]))
        << what << "[" << i << "]: " << a[i] << " against " << b[i];
  }
}

// --- Roads whose positions or altitudes leave the range of a double. -------------------------

TEST(HardenedRoad, PositionsSpanningTheDoubleRangeAreALocatedError) {
  // s from -1e308 to 1e308: the length 2e308 overflows to infinity.
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim,alt\n-1e308,20,0\n1e308,20,0\n", "r.csv"); },
                               "r.csv", 3, 1, "the road's length overflows a double"));
}

TEST(HardenedRoad, GradeIntegratingToAnInfiniteAltitudeIsALocatedError) {
  // alt(s1) = 0 + 1e300 m * 1e10 % / 100 = inf.
  const std::string vdri = "<s>,<v>,<grad>,<stop>\n0,80,1e10,0\n1e300,80,0,0\n";
  EXPECT_TRUE(ThrowsInputError([&] { ParseRoad(vdri, "c.vdri"); }, "c.vdri", 3, 1,
                               "is not finite (the grade over the distance"));
}

TEST(HardenedRoad, AltitudeStepBeyondADoubleIsALocatedError) {
  // Both altitudes finite, their difference (used by every slope) is not.
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim,alt\n0,20,-1e308\n1,20,1e308\n", "r.csv"); },
                               "r.csv", 3, 1, "differs from the previous point's"));
}

// A road from 0 to 1e300 m: its length over ds is no integer a std::size_t holds. Before the fix
// the plan converted (1e300 - s0)/ds to std::size_t (undefined behaviour); now the horizon plans
// in full, exactly as on a short road.
TEST(HardenedRoad, PlanOnARoadLongerThanAnyStepCount) {
  const Road road = ParseRoad("s,vlim,alt\n0,20,0\n1e300,20,0\n", "long.csv");
  prediction::RoadPlanOptions options;
  options.s0 = 0.0;
  options.horizon = 1000.0;
  options.ds = 1.0;
  prediction::RoadPlan plan;
  std::string why;
  ASSERT_EQ(prediction::BuildRoadPlan(road, options, &plan, &why), prediction::RoadPlanStatus::kOk)
      << why;
  EXPECT_EQ(plan.steps(), 1000u);
  EXPECT_EQ(plan.cut, prediction::HorizonCut::kNone);
  EXPECT_EQ(plan.s.back(), 1000.0);
  ASSERT_EQ(plan.segments.size(), 1u);
  EXPECT_EQ(plan.segments.front().end, 1000.0);
}

// Far out on that road a 1 m step is below the spacing of doubles (about 6e283 m at 5e299 m):
// the grid positions would coincide; refused with the reason.
TEST(HardenedRoad, StepTooSmallToResolveThePositionsIsRefused) {
  const Road road = ParseRoad("s,vlim,alt\n0,20,0\n1e300,20,0\n", "long.csv");
  prediction::RoadPlanOptions options;
  options.s0 = 5e299;
  options.horizon = 1000.0;
  options.ds = 1.0;
  prediction::RoadPlan plan;
  std::string why;
  EXPECT_EQ(prediction::BuildRoadPlan(road, options, &plan, &why),
            prediction::RoadPlanStatus::kInvalidOptions);
  EXPECT_NE(why.find("too small to resolve positions"), std::string::npos) << why;
  EXPECT_TRUE(plan.s.empty());
}

// --- Deeply nested truck JSON: bounded before the recursive parser sees it. -------------------

std::string Nested(std::size_t depth) {
  return "{\"m\": " + std::string(depth, '[') + std::string(depth, ']') + "}";
}

TEST(HardenedTruckFile, DeepNestingIsALocatedErrorNotAStackOverflow) {
  // 300 000 levels killed `longhaul predict --truck` with SIGSEGV. The '{' is level 1 and the
  // first '[' (column 7) level 2, so level 65 is the '[' at column 70.
  const std::string deep = Nested(300000);
  EXPECT_TRUE(ThrowsInputError([&] { ParseTruck(deep, "deep.json"); }, "deep.json", 1, 70,
                               "more than 64 levels deep"));
  EXPECT_TRUE(ThrowsInputError([&] { ParsePlantTruck(deep, "deep.json"); }, "deep.json", 1, 70,
                               "more than 64 levels deep"));
}

TEST(HardenedTruckFile, NestingAtTheBoundIsParsedAndJudgedOnItsValue) {
  // 63 '[' inside the '{': 64 levels, the most allowed; the value is then wrong for its own reason.
  EXPECT_TRUE(ThrowsInputError([] { ParseTruck(Nested(63), "ok.json"); }, "ok.json", 1, 2,
                               "must be a number"));
  EXPECT_TRUE(
      ThrowsInputError([] { ParseTruck(Nested(64), "ok.json"); }, "ok.json", 1, 70, "levels deep"));
}

TEST(HardenedTruckFile, BracketsInsideStringsDoNotCount) {
  const std::string text = "{\"description\": \"" + std::string(1000, '[') + "\\\"" +
                           std::string(1000, '{') + "\", \"m\": 30000}";
  const TruckFile truck = ParseTruck(text, "strings.json");
  EXPECT_EQ(truck.params.m, 30000.0);
  EXPECT_EQ(truck.description.size(), 2001u);
}

// --- The JSON readers' shared start (json_text::ParseJsonObject). -----------------------------

// The truck and driver readers refuse an empty file, malformed JSON, a number beyond a double and
// a value that is not an object alike, each located (the driver file's overflow was not).
TEST(HardenedJsonReaders, TruckAndDriverFilesRefuseTheSameWay) {
  const auto truck = [](const std::string& text) { return [text] { ParseTruck(text, "t.json"); }; };
  const auto driver = [](const std::string& text) {
    return [text] { prediction::ParseDriverFile(text, "d.json"); };
  };
  EXPECT_TRUE(ThrowsInputError(truck(" \n"), "t.json", 0, 0, "the file is empty"));
  EXPECT_TRUE(ThrowsInputError(driver(" \n"), "d.json", 0, 0, "the file is empty"));
  EXPECT_TRUE(ThrowsInputError(truck("{\"m\": }"), "t.json", 1, 7, "malformed JSON"));
  EXPECT_TRUE(ThrowsInputError(driver("{\"Kp\": }"), "d.json", 1, 8, "malformed JSON"));
  EXPECT_TRUE(ThrowsInputError(truck("{\"m\": 1e999}"), "t.json", 1, 7,
                               "value is not finite (1e999 overflows a double)"));
  EXPECT_TRUE(ThrowsInputError(driver("{\n \"Kp\": 1e999}"), "d.json", 2, 8,
                               "value is not finite (1e999 overflows a double)"));
  EXPECT_TRUE(ThrowsInputError(truck("\n [1]"), "t.json", 2, 2,
                               "the truck file must be a JSON object ({...}), not array"));
  EXPECT_TRUE(ThrowsInputError(driver("\n [1]"), "d.json", 2, 2,
                               "the driver file must be a JSON object ({...}), not array"));
}

// --- Every writer's output reads back to the same values. -------------------------------------

TEST(RoundTrip, RoadCsvOfEveryFormatReadsBackBitForBit) {
  const std::vector<std::string> roads = {
      // CSV with a stop, awkward numbers (a subnormal altitude, -0, 17 digits).
      "s,vlim,alt,stop\n-0,22.222222222222221,4.9406564584124654e-324,0\n"
      "1000.0000000000001,0,-0,30\n2000,25,1.7976931348623157e+300,0\n",
      // Road_Matrix.
      "Road_Matrix = [\n1, 0, 23.6111, 128.2\n2, 1000, 23.6111, 130.1\n3, 2598.78, 20, 132.37];\n",
      // VDRI: km/h and the integrated altitude are computed values, not decimal literals.
      "<s>,<v>,<grad>,<stop>\n0,80,0.3,0\n1000,0,-1.7,12\n1000.5,85,0.1,0\n5000,85,0,0\n",
  };
  for (const std::string& text : roads) {
    const Road road = ParseRoad(text, "in");
    const Road back = ParseRoad(FormatRoadCsv(road), "out");
    ExpectSameBits(road.s, back.s, "s");
    ExpectSameBits(road.vlim, back.vlim, "vlim");
    ExpectSameBits(road.alt, back.alt, "alt");
    ExpectSameBits(road.stop, back.stop, "stop");
  }
}

TEST(RoundTrip, MeasurementLogReadsBackBitForBit) {
  MeasurementLog log;
  log.AddColumn("t", {0.0, 0.1, 0.2});  // 0.1 + 0.1 is not 0.2 in binary: uniform within 1e-6
  log.AddColumn("v", {-0.0, 69.999999999999986, 1.0 / 3.0});
  log.AddColumn("x", {std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
                      -std::numeric_limits<double>::min()});
  const MeasurementLog back = ParseLog(FormatLog(log, {"comment", "# two\nlines"}), "out", {});
  ASSERT_EQ(back.names(), log.names());
  for (const std::string& name : log.names()) {
    ExpectSameBits(log.Column(name), back.Column(name), name);
  }
}

TEST(RoundTrip, TruckAndPowertrainReadBackToTheSameValues) {
  const PlantTruck plant =
      ReadPlantTruck(std::string(LONGHAUL_SOURCE_DIR) + "/data/trucks/vecto-40t-reference.json");
  TruckFile written = plant.truck;
  written.powertrain = nlohmann::json::parse(FormatPowertrain(plant.powertrain).dump());
  const PlantTruck back = ParsePlantTruck(FormatTruck(written), "written.json");
  const auto& a = plant.truck.params;
  const auto& b = back.truck.params;
  ExpectSameBits({a.m, a.J_wheel, a.r_wheel, a.CdAf, a.C_roll, a.rho_a, a.g, a.W},
                 {b.m, b.J_wheel, b.r_wheel, b.CdAf, b.C_roll, b.rho_a, b.g, b.W}, "truck");
  EXPECT_EQ(back.truck.description, plant.truck.description);
  EXPECT_EQ(FormatPowertrain(back.powertrain).dump(), FormatPowertrain(plant.powertrain).dump());
  // And the default truck, written and read again.
  const TruckFile table61 = ParseTruck(FormatTruck(DefaultTruck()), "default.json");
  EXPECT_EQ(FormatTruck(table61), FormatTruck(DefaultTruck()));
}

// Found by fuzz_measurement_log (fuzz/corpus/measurement_log/crash_control_character_in_name):
// the reader took a column name with control characters that FormatLog then refused to write.
TEST(HardenedLog, ColumnNamesTheWriterCannotWriteAreRefusedByTheReader) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseLog(std::string("\"t\",\"v\"\r\x02\0x\n0,1\n1,2\n", 20), "l.csv", {}); }, "l.csv",
      1, 2, "character 0x22"));
  EXPECT_TRUE(ThrowsInputError([] { ParseLog("t,v\x01\n0,1\n1,2\n", "l.csv", {}); }, "l.csv", 1, 2,
                               "character 0x01"));
  EXPECT_TRUE(ThrowsInputError([] { ParseLog("t,\"\"v\"\"\n0,1\n1,2\n", "l.csv", {}); }, "l.csv", 1,
                               2, "character 0x22"));
  EXPECT_TRUE(ThrowsInputError([] { ParseLog("t,v#2\n0,1\n1,2\n", "l.csv", {}); }, "l.csv", 1, 2,
                               "character 0x23"));
  MeasurementLog log;
  log.AddColumn("t", {0.0, 1.0});
  log.AddColumn("a\"b", {0.0, 1.0});
  EXPECT_THROW(FormatLog(log), std::invalid_argument);
}

// --- The VECTO trace reader: fields checked where they are. -----------------------------------

TEST(HardenedVectoTrace, BadFieldIsALocatedError) {
  const std::string header = "time [s],dist [m],v_act [km/h],Gear [-],Pwheel [kW]\n";
  const VectoTrace trace = ParseVectoTrace(header + "0.5,0,0,0,-\n1.5,1,3.6,1,20\n", "t.vmod");
  EXPECT_EQ(trace.speed.back(), 1.0);
  EXPECT_EQ(trace.wheel_power.front(), 0.0);  // VECTO's "-"
  EXPECT_EQ(trace.wheel_power.back(), 20000.0);
  EXPECT_TRUE(ThrowsInputError(
      [&] { ParseVectoTrace(header + "0.5,0,0,0,0\n1.5,1,fast,1,20\n", "t.vmod"); }, "t.vmod", 3, 3,
      "is not a number"));
  EXPECT_TRUE(ThrowsInputError(
      [&] { ParseVectoTrace(header + "0.5,0,0,0,0\n1.5,1e999,1,1,20\n", "t.vmod"); }, "t.vmod", 3,
      2, "not finite"));
}

}  // namespace
}  // namespace longhaul
