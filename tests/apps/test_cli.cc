// The `longhaul` binary as a user meets it: exit codes, the one-line error format, outputs that
// are complete or absent, byte-for-byte reproducibility.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::ExpectOneErrorLine;
using testing::RunCli;
using testing::Scratch;
using CliResult = testing::CliResult;

TEST(Cli, HelpListsTheCommands) {
  const CliResult r = RunCli("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("construct"), std::string::npos);
  EXPECT_NE(r.out.find("demo"), std::string::npos);
  const CliResult c = RunCli("construct --help");
  EXPECT_EQ(c.code, 0);
  EXPECT_NE(c.out.find("--kind"), std::string::npos);
  EXPECT_NE(c.out.find("--seed"), std::string::npos);
}

TEST(Cli, BadUsageExitsTwoWithOneLine) {
  CliResult r = RunCli("");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "subcommand");
  r = RunCli("frobnicate");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "frobnicate");
  r = RunCli("construct --kind medium --out x.csv");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "medium");
  r = RunCli("construct --kind rich");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--out");
  r = RunCli("construct --duration abc --out x.csv");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "abc");
}

TEST(Cli, DurationShorterThanTwoStepsIsAnOptionError) {
  const fs::path folder = Scratch("short");
  const CliResult r =
      RunCli("construct --duration 0.05 --out '" + (folder / "x.csv").string() + "'");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "duration");
  EXPECT_FALSE(fs::exists(folder / "x.csv"));
}

TEST(Cli, BadTruckFileExitsOneNamingFileAndLine) {
  const fs::path folder = Scratch("truck");
  const fs::path truck = folder / "truck.json";
  std::ofstream(truck) << "{\n  \"m\": 40000,\n  \"mass\": 3\n}\n";
  const CliResult r = RunCli("construct --truck '" + truck.string() + "' --out '" +
                             (folder / "x.csv").string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, truck.string() + ":3");
  EXPECT_NE(r.err.find("mass"), std::string::npos);
  EXPECT_FALSE(fs::exists(folder / "x.csv"));
}

TEST(Cli, UnwritableOutputExitsOneAndLeavesNothing) {
  const fs::path folder = Scratch("unwritable");
  const fs::path out = folder / "missing" / "x.csv";
  const CliResult r = RunCli("construct --out '" + out.string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "missing");
  EXPECT_TRUE(fs::is_empty(folder));
}

TEST(Cli, ConstructWritesAValidLogAndIsReproducible) {
  const fs::path folder = Scratch("construct");
  const fs::path a = folder / "a.csv", b = folder / "b.csv", c = folder / "c.csv";
  ASSERT_EQ(RunCli("construct --kind poor --duration 60 --seed 5 --out '" + a.string() + "'").code,
            0);
  ASSERT_EQ(RunCli("construct --kind poor --duration 60 --seed 5 --out '" + b.string() + "'").code,
            0);
  ASSERT_EQ(RunCli("construct --kind poor --duration 60 --seed 6 --out '" + c.string() + "'").code,
            0);
  EXPECT_EQ(ReadWholeFile(a), ReadWholeFile(b));
  EXPECT_NE(ReadWholeFile(a), ReadWholeFile(c));
  const MeasurementLog log = ReadLog(a, {"t", "s", "v", "tau", "theta", "s_true", "v_true"});
  EXPECT_EQ(log.rows(), 601u);
  EXPECT_NEAR(log.dt(), 0.1, 1e-12);
}

TEST(Cli, DemoWritesTheReportAndItsFigures) {
  const fs::path folder = Scratch("demo") / "out";
  const CliResult r = RunCli("demo --out '" + folder.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("[1/"), std::string::npos) << "progress lines on stderr";
  const std::string report = ReadWholeFile(folder / "report.md");
  for (const char* name : {"fig_rich_data.png", "fig_poor_data.png", "rich.csv", "poor.csv",
                           "fig_uncertainty_final_v.png", "fig_uncertainty_final_tau.png",
                           "fig_uncertainty_bands.png", "fig_uncertainty_mean_bands.png",
                           "uncertainty_bands.csv", "fig_drivers_plant.png", "drivers_plant.csv"}) {
    EXPECT_TRUE(fs::exists(folder / name)) << name;
    EXPECT_NE(report.find(name), std::string::npos) << name;
  }
  // A PNG starts with its 8-byte signature.
  const std::string png = ReadWholeFile(folder / "fig_rich_data.png");
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  for (const auto& entry : fs::directory_iterator(folder)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos)
        << "left behind: " << entry.path();
  }
}

}  // namespace
}  // namespace longhaul
