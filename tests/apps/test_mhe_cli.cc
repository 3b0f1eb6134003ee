// `longhaul mhe` and `longhaul solve-window` as a user meets them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::RunCli;
using testing::Scratch;

using testing::Q;

class MheCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new fs::path(Scratch("mhe"));
    ASSERT_EQ(
        RunCli("construct --kind rich --duration 60 --seed 3 --out " + Q(*folder_ / "rich.csv"))
            .code,
        0);
  }
  static void TearDownTestSuite() { delete folder_; }
  static fs::path* folder_;
};
fs::path* MheCli::folder_ = nullptr;

TEST_F(MheCli, WritesEstimatesAndSummary) {
  const fs::path est = *folder_ / "est.csv", summary = *folder_ / "est.json";
  const CliResult r = RunCli("mhe --data " + Q(*folder_ / "rich.csv") +
                             " --estimate C_roll,W --init C_roll=0.006 --out " + Q(est) +
                             " --summary " + Q(summary));
  ASSERT_EQ(r.code, 0) << r.err;
  const MeasurementLog table = ReadLog(est, {"t", "C_roll", "std_C_roll", "W", "std_W"});
  EXPECT_EQ(table.rows(), 601u - 70u);
  EXPECT_NEAR(table.Column("t").front(), 7.0, 1e-9);
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
  for (const char* key :
       {"estimates", "std", "solver", "kkt", "horizon", "steps", "step_time_us"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["steps"], 531);
  EXPECT_EQ(j["solver"], "rti");
  EXPECT_EQ(j["kkt"], "riccati");
  EXPECT_DOUBLE_EQ(j["estimates"]["C_roll"].get<double>(), table.Column("C_roll").back());
  const auto& times = j["step_time_us"];
  EXPECT_GT(times["median"].get<double>(), 0.0);
  EXPECT_LE(times["median"].get<double>(), times["p90"].get<double>());
  EXPECT_LE(times["p90"].get<double>(), times["max"].get<double>());
}

TEST_F(MheCli, OutputIsReproducible) {
  const std::string base = "mhe --data " + Q(*folder_ / "rich.csv") + " --estimate CdAf --out ";
  ASSERT_EQ(RunCli(base + Q(*folder_ / "a.csv")).code, 0);
  ASSERT_EQ(RunCli(base + Q(*folder_ / "b.csv")).code, 0);
  EXPECT_EQ(ReadWholeFile(*folder_ / "a.csv"), ReadWholeFile(*folder_ / "b.csv"));
}

// --random-walk removes information from the updated arrival (Q = Δt σ_rw² per sample): with
// σ_rw = 0.3 m/s/√s the 53 s of arrival updates add a variance of about 4.8 (m/s)² to W, more than
// twice the prior's 2, so the reported σ_W must grow by well over 20 %; the summary records it.
TEST_F(MheCli, RandomWalkWidensTheReportedDeviation) {
  const std::string base = "mhe --data " + Q(*folder_ / "rich.csv") +
                           " --estimate C_roll,W --init C_roll=0.006 --summary ";
  ASSERT_EQ(RunCli(base + Q(*folder_ / "constant.json")).code, 0);
  const CliResult r = RunCli(base + Q(*folder_ / "walk.json") + " --random-walk W=0.3");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json constant = nlohmann::json::parse(ReadWholeFile(*folder_ / "constant.json"));
  const nlohmann::json walk = nlohmann::json::parse(ReadWholeFile(*folder_ / "walk.json"));
  EXPECT_FALSE(constant.contains("random_walk"));
  EXPECT_EQ(walk["random_walk"]["W"].get<double>(), 0.3);
  EXPECT_EQ(walk["random_walk"]["C_roll"].get<double>(), 0.0);
  EXPECT_GT(walk["std"]["W"].get<double>(), 1.2 * constant["std"]["W"].get<double>());
}

TEST_F(MheCli, SolveWindowWritesTheFixedKeys) {
  const fs::path summary = *folder_ / "window.json";
  const CliResult r = RunCli("solve-window --data " + Q(*folder_ / "rich.csv") +
                             " --start 50 --horizon 70 --estimate C_roll --summary " + Q(summary));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
  for (const char* key : {"estimates", "objective", "iterations", "time_us", "converged"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_TRUE(j["converged"].get<bool>());
  EXPECT_GT(j["objective"].get<double>(), 0.0);
}

TEST_F(MheCli, BadInputGetsOneErrorLine) {
  const std::string data = " --data " + Q(*folder_ / "rich.csv");
  CliResult r = RunCli("mhe" + data + " --estimate C_roll,Cd");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "unknown parameter 'Cd'");
  r = RunCli("mhe" + data + " --estimate ''");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "empty");
  r = RunCli("mhe" + data + " --horizon 5000 --out " + Q(*folder_ / "never.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "fewer than one window");
  EXPECT_FALSE(fs::exists(*folder_ / "never.csv"));
  r = RunCli("solve-window" + data + " --start 580 --horizon 70");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "runs past the log's last sample");
  r = RunCli("mhe" + data + " --kkt cholesky");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "cholesky");
  r = RunCli("mhe" + data + " --arrival-weight C_roll=-1 --estimate C_roll");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "non-negative");
  r = RunCli("mhe" + data + " --random-walk W=0.1 --arrival fixed");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "needs the updated arrival");
  r = RunCli("mhe" + data + " --random-walk W=-0.1");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "non-negative");
  r = RunCli("mhe" + data + " --sigma v=0");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "positive");
  // A log without the torque column.
  std::ofstream(*folder_ / "notau.csv") << "t,s,v,theta\n0,0,20,0\n0.1,2,20,0\n";
  r = RunCli("mhe --data " + Q(*folder_ / "notau.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "tau");
}

}  // namespace
}  // namespace longhaul
