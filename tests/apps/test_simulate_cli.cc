// `longhaul simulate` as a user meets it: the log with the interface's columns, the summary,
// reproducibility by seed, and bad input as one error line with exit 1 (data) or 2 (usage),
// never a partial output file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "tests/support/cli_testing.h"
#include "tests/support/plant_truck_text.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::RunCli;
using testing::Scratch;

using testing::Q;

void Write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

const fs::path kData = fs::path(LONGHAUL_SOURCE_DIR) / "data";

// A short road: 3 km, 80 km/h, a gentle rise.
const std::string kShortRoad = "s,vlim,alt\n0,22.2222,100\n1500,22.2222,110\n3000,22.2222,115\n";

// A valid plant truck whose parts the error tests change.
const std::string& kTruck = testing::kSmallPlantTruck;

using testing::ReplaceOnce;

TEST(SimulateCli, HelpNamesTheFixedOptions) {
  const CliResult r = RunCli("simulate --help");
  EXPECT_EQ(r.code, 0);
  for (const char* option : {"--road", "--truck", "--seed", "--dt", "--noise", "--out"}) {
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
  }
  EXPECT_NE(RunCli("--help").out.find("simulate"), std::string::npos);
}

TEST(SimulateCli, WritesTheLogAndTheSummary) {
  const fs::path folder = Scratch("simulate_log");
  Write(folder / "road.csv", kShortRoad);
  const CliResult r = RunCli("simulate --road " + Q(folder / "road.csv") + " --truck " +
                             Q(kData / "trucks/vecto-40t-reference.json") + " --seed 3 --out " +
                             Q(folder / "log.csv") + " --summary " + Q(folder / "summary.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;                              // results go to files
  EXPECT_NE(r.err.find("longhaul simulate: "), std::string::npos);  // progress on stderr
  const MeasurementLog log =
      ReadLog(folder / "log.csv", {"t", "s", "v", "tau", "theta", "p", "vref", "s_true", "v_true",
                                   "tau_true", "theta_true", "p_true", "gear", "engine_speed"});
  EXPECT_DOUBLE_EQ(log.dt(), 0.1);
  EXPECT_GE(log.Column("s_true").back(), 3000.0);
  const nlohmann::json summary = nlohmann::json::parse(ReadWholeFile(folder / "summary.json"));
  EXPECT_EQ(summary["rows"].get<std::size_t>(), log.rows());
  EXPECT_GT(summary["energy_kWh"]["wheel_positive"].get<double>(), 0.0);
  EXPECT_TRUE(summary["wall_time_s"].is_number());
}

TEST(SimulateCli, SameSeedSameBytesAndNoNoiseMeansTheTruth) {
  const fs::path folder = Scratch("simulate_seed");
  Write(folder / "road.csv", kShortRoad);
  const std::string base = "simulate --road " + Q(folder / "road.csv") + " --dt 0.2 ";
  ASSERT_EQ(RunCli(base + "--seed 9 --out " + Q(folder / "a.csv")).code, 0);
  ASSERT_EQ(RunCli(base + "--seed 9 --out " + Q(folder / "b.csv")).code, 0);
  ASSERT_EQ(RunCli(base + "--seed 10 --out " + Q(folder / "c.csv")).code, 0);
  EXPECT_EQ(ReadWholeFile(folder / "a.csv"), ReadWholeFile(folder / "b.csv"));
  EXPECT_NE(ReadWholeFile(folder / "a.csv"), ReadWholeFile(folder / "c.csv"));
  ASSERT_EQ(RunCli(base + "--noise none --out " + Q(folder / "n.csv")).code, 0);
  const MeasurementLog log = ReadLog(folder / "n.csv");
  EXPECT_DOUBLE_EQ(log.dt(), 0.2);
  EXPECT_EQ(log.Column("v"), log.Column("v_true"));
  EXPECT_EQ(log.Column("tau"), log.Column("tau_true"));
}

TEST(SimulateCli, RunsTheDefaultRoadWithoutOptions) {
  const fs::path folder = Scratch("simulate_default");
  const CliResult r = RunCli("simulate --noise none --out " + Q(folder / "log.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const MeasurementLog log = ReadLog(folder / "log.csv");
  EXPECT_GE(log.Column("s_true").back(), 64000.0);
}

TEST(SimulateCli, GradientTooSteepExitsOneWithThePosition) {
  const fs::path folder = Scratch("simulate_steep");
  Write(folder / "road.csv",
        "s,vlim,alt\n0,22.2,100\n1000,22.2,100\n1100,22.2,160\n1500,22.2,160\n");
  const CliResult r =
      RunCli("simulate --road " + Q(folder / "road.csv") + " --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "cannot climb the 60 % gradient at s = 1000 to 1100 m");
  EXPECT_FALSE(fs::exists(folder / "log.csv"));
}

TEST(SimulateCli, NonMonotonicFullLoadCurveExitsOneWithLineAndColumn) {
  const fs::path folder = Scratch("simulate_curve");
  Write(folder / "truck.json",
        ReplaceOnce(kTruck, "[600, 1000, 1500, 2000]", "[600, 1000, 900, 2000]"));
  const CliResult r =
      RunCli("simulate --truck " + Q(folder / "truck.json") + " --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r,
                     "truck.json:7:34: powertrain.engine.full_load.speed_rpm[2] = 900 is not "
                     "above the previous value 1000");
  EXPECT_FALSE(fs::exists(folder / "log.csv"));
}

TEST(SimulateCli, MissingGearRatiosExitOne) {
  const fs::path folder = Scratch("simulate_ratios");
  Write(folder / "truck.json", ReplaceOnce(kTruck, R"({"ratios": [12.0, 6.0, 3.0, 1.0]})", "{}"));
  const CliResult r =
      RunCli("simulate --truck " + Q(folder / "truck.json") + " --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "truck.json:12:5: powertrain.gearbox has no 'ratios'");
}

TEST(SimulateCli, ZeroMassExitsOne) {
  const fs::path folder = Scratch("simulate_mass");
  Write(folder / "truck.json", ReplaceOnce(kTruck, "\"m\": 30000", "\"m\": 0"));
  const CliResult r =
      RunCli("simulate --truck " + Q(folder / "truck.json") + " --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "truck.json:2:3: 'm' = 0 must be positive (the mass in kg)");
}

TEST(SimulateCli, BadUsageExitsTwo) {
  const fs::path folder = Scratch("simulate_usage");
  CliResult r = RunCli("simulate --dt 5 --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "dt = 5");
  r = RunCli("simulate --noise loud --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--noise");
  r = RunCli("simulate --road " + Q(folder / "missing.csv") + " --out " + Q(folder / "log.csv"));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "missing.csv");
  r = RunCli("simulate");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--out");
  EXPECT_FALSE(fs::exists(folder / "log.csv"));
}

TEST(SimulateCli, UnwritableOutputExitsOneAndLeavesNothing) {
  const fs::path folder = Scratch("simulate_unwritable");
  Write(folder / "road.csv", kShortRoad);
  const CliResult r = RunCli("simulate --road " + Q(folder / "road.csv") + " --out " +
                             Q(folder / "no/such/folder/log.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "does not exist");
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator{}), 1);
}

}  // namespace
}  // namespace longhaul
