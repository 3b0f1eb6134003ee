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

#include "problems/atomic_file.h"
#include "problems/measurement_log.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `longhaul ARGS` through the shell, capturing stdout and stderr.
Result RunCli(const std::string& arguments) {
  const fs::path err_file = fs::path(::testing::TempDir()) /
                            ("cli_err_" + std::to_string(::getpid()) + ".txt");
  const std::string command =
      std::string("'") + LONGHAUL_CLI + "' " + arguments + " 2> '" + err_file.string() + "'";
  Result result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.out.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  result.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.err = ReadWholeFile(err_file);
  fs::remove(err_file);
  return result;
}

// A fresh folder per test.
fs::path Scratch(const std::string& name) {
  const fs::path folder = fs::path(::testing::TempDir()) / ("longhaul_cli_" + name);
  fs::remove_all(folder);
  fs::create_directories(folder);
  return folder;
}

// Exactly one stderr line of the form "longhaul: error: ...".
void ExpectOneErrorLine(const Result& r, const std::string& fragment) {
  EXPECT_EQ(r.err.rfind("longhaul: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in " << r.err;
}

TEST(Cli, HelpListsTheCommands) {
  const Result r = RunCli("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("construct"), std::string::npos);
  EXPECT_NE(r.out.find("demo"), std::string::npos);
  const Result c = RunCli("construct --help");
  EXPECT_EQ(c.code, 0);
  EXPECT_NE(c.out.find("--kind"), std::string::npos);
  EXPECT_NE(c.out.find("--seed"), std::string::npos);
}

TEST(Cli, BadUsageExitsTwoWithOneLine) {
  Result r = RunCli("");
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
  const Result r = RunCli("construct --duration 0.05 --out '" + (folder / "x.csv").string() + "'");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "duration");
  EXPECT_FALSE(fs::exists(folder / "x.csv"));
}

TEST(Cli, BadTruckFileExitsOneNamingFileAndLine) {
  const fs::path folder = Scratch("truck");
  const fs::path truck = folder / "truck.json";
  std::ofstream(truck) << "{\n  \"m\": 40000,\n  \"mass\": 3\n}\n";
  const Result r = RunCli("construct --truck '" + truck.string() + "' --out '" +
                       (folder / "x.csv").string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, truck.string() + ":3");
  EXPECT_NE(r.err.find("mass"), std::string::npos);
  EXPECT_FALSE(fs::exists(folder / "x.csv"));
}

TEST(Cli, UnwritableOutputExitsOneAndLeavesNothing) {
  const fs::path folder = Scratch("unwritable");
  const fs::path out = folder / "missing" / "x.csv";
  const Result r = RunCli("construct --out '" + out.string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "missing");
  EXPECT_TRUE(fs::is_empty(folder));
}

TEST(Cli, ConstructWritesAValidLogAndIsReproducible) {
  const fs::path folder = Scratch("construct");
  const fs::path a = folder / "a.csv", b = folder / "b.csv", c = folder / "c.csv";
  ASSERT_EQ(RunCli("construct --kind poor --duration 60 --seed 5 --out '" + a.string() + "'").code, 0);
  ASSERT_EQ(RunCli("construct --kind poor --duration 60 --seed 5 --out '" + b.string() + "'").code, 0);
  ASSERT_EQ(RunCli("construct --kind poor --duration 60 --seed 6 --out '" + c.string() + "'").code, 0);
  EXPECT_EQ(ReadWholeFile(a), ReadWholeFile(b));
  EXPECT_NE(ReadWholeFile(a), ReadWholeFile(c));
  const MeasurementLog log = ReadLog(a, {"t", "s", "v", "tau", "theta", "s_true", "v_true"});
  EXPECT_EQ(log.rows(), 601u);
  EXPECT_NEAR(log.dt(), 0.1, 1e-12);
}

TEST(Cli, DemoWritesTheReportAndItsFigures) {
  const fs::path folder = Scratch("demo") / "out";
  const Result r = RunCli("demo --out '" + folder.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("[1/"), std::string::npos) << "progress lines on stderr";
  const std::string report = ReadWholeFile(folder / "report.md");
  for (const char* name : {"fig_rich_data.png", "fig_poor_data.png", "rich.csv", "poor.csv"}) {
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
