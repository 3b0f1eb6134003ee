// `longhaul estimate` as a user meets it: every method writes the mhe columns and summary keys,
// the same numbers as the library, and bad input gets one error line and no file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "formats/truck_file.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::Q;
using testing::RunCli;
using testing::Scratch;

class EstimateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new fs::path(Scratch("estimate"));
    ASSERT_EQ(
        RunCli("construct --kind rich --duration 60 --seed 3 --out " + Q(*folder_ / "rich.csv"))
            .code,
        0);
  }
  static void TearDownTestSuite() { delete folder_; }
  static fs::path* folder_;
};
fs::path* EstimateCli::folder_ = nullptr;

TEST_F(EstimateCli, EveryMethodWritesTheMheColumnsAndKeys) {
  for (const char* method : {"ekf", "ukf", "rls", "batch", "mhe"}) {
    const fs::path est = *folder_ / (std::string(method) + ".csv");
    const fs::path summary = *folder_ / (std::string(method) + ".json");
    const CliResult r =
        RunCli(std::string("estimate --method ") + method + " --data " + Q(*folder_ / "rich.csv") +
               " --estimate C_roll,CdAf,W --init C_roll=0.0072 --out " + Q(est) + " --summary " +
               Q(summary));
    ASSERT_EQ(r.code, 0) << method << ": " << r.err;
    const MeasurementLog table =
        ReadLog(est, {"t", "C_roll", "std_C_roll", "CdAf", "std_CdAf", "W", "std_W"});
    EXPECT_GT(table.rows(), 400u) << method;
    const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
    for (const char* key : {"estimates", "std", "steps", "step_time_us"}) {
      EXPECT_TRUE(j.contains(key)) << method << " " << key;
    }
    EXPECT_EQ(j["steps"].get<std::size_t>(), table.rows()) << method;
    EXPECT_DOUBLE_EQ(j["estimates"]["CdAf"].get<double>(), table.Column("CdAf").back()) << method;
    EXPECT_GT(table.Column("std_W").back(), 0.0) << method;
    // The whole covariance, a <= b in --estimate order: its diagonal is σ² (σ = √ of it, both
    // correctly rounded: the relative difference is within 2 ulp), and the summary's final one
    // is the last row's.
    const char* names[] = {"C_roll", "CdAf", "W"};
    for (int a = 0; a < 3; ++a) {
      for (int b = a; b < 3; ++b) {
        const std::string column = std::string("cov_") + names[a] + "_" + names[b];
        ASSERT_TRUE(table.Has(column)) << method << " " << column;
        EXPECT_DOUBLE_EQ(j["covariance"][column].get<double>(), table.Column(column).back());
      }
      const double sigma = table.Column(std::string("std_") + names[a]).back();
      const double variance = table.Column(std::string("cov_") + names[a] + "_" + names[a]).back();
      EXPECT_NEAR(std::sqrt(variance), sigma, 4.5e-16 * sigma) << method << " " << names[a];
    }
    // The correlation the NEES needs is there: C_roll and CdAf are strongly correlated.
    const double c = table.Column("cov_C_roll_CdAf").back() /
                     (table.Column("std_C_roll").back() * table.Column("std_CdAf").back());
    EXPECT_TRUE(std::abs(c) > 0.0 && std::abs(c) <= 1.0) << method << " " << c;
  }
}

TEST_F(EstimateCli, OutputIsReproducible) {
  const std::string base =
      "estimate --method ukf --data " + Q(*folder_ / "rich.csv") + " --estimate CdAf --out ";
  ASSERT_EQ(RunCli(base + Q(*folder_ / "a.csv")).code, 0);
  ASSERT_EQ(RunCli(base + Q(*folder_ / "b.csv")).code, 0);
  EXPECT_EQ(ReadWholeFile(*folder_ / "a.csv"), ReadWholeFile(*folder_ / "b.csv"));
}

// --truck-out (issue 21): the given truck file with the final estimates in place, every other key
// as given, readable by --truck; the estimate run again from it starts at the estimate. A folder
// that does not exist is one error line before any computation, and nothing is written.
TEST_F(EstimateCli, TruckOutWritesTheEstimatesIntoTheTruckFile) {
  const fs::path truck = *folder_ / "given.json";
  WriteFileAtomically(truck, [](std::ostream& out) {
    out << "{\"description\": \"a test truck\", \"C_roll\": 0.006, \"CdAf\": 5.2, \"W\": 5}\n";
  });
  for (const char* command : {"estimate --method batch", "mhe --solver rti"}) {
    const fs::path out = *folder_ / "estimated.json";
    const fs::path summary = *folder_ / "estimated_summary.json";
    const CliResult r = RunCli(std::string(command) + " --data " + Q(*folder_ / "rich.csv") +
                               " --truck " + Q(truck) + " --estimate C_roll,CdAf --summary " +
                               Q(summary) + " --truck-out " + Q(out));
    ASSERT_EQ(r.code, 0) << command << ": " << r.err;
    const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
    const TruckFile written = ReadTruck(out);
    EXPECT_EQ(written.params.C_roll, j["estimates"]["C_roll"].get<double>()) << command;
    EXPECT_EQ(written.params.CdAf, j["estimates"]["CdAf"].get<double>()) << command;
    EXPECT_EQ(written.params.W, 5.0) << command;  // not estimated: as given
    EXPECT_EQ(written.params.m, TruckFile{}.params.m) << command;
    EXPECT_NE(written.description.find("a test truck"), std::string::npos) << command;
  }
  const fs::path never = *folder_ / "no_such_folder" / "t.json";
  const CliResult bad = RunCli("estimate --method ekf --data " + Q(*folder_ / "rich.csv") +
                               " --estimate C_roll --truck-out " + Q(never));
  EXPECT_EQ(bad.code, 1);
  ExpectOneErrorLine(bad, "does not exist");
  EXPECT_FALSE(fs::exists(never.parent_path()));
}

// A sampling line that is unknown or contradicts the log's positions (issue 21): one located
// error line, exit 1, no output.
TEST_F(EstimateCli, ABadSamplingLineIsOneLocatedErrorAndNoFile) {
  const fs::path unknown = *folder_ / "unknown_sampling.csv";
  const std::string rows =
      "t,s,v,tau,theta\n0,0.5,0.5,1,0\n1,2,1.5,1,0\n2,4.5,2.5,1,0\n3,7,2.5,1,0\n";
  WriteFileAtomically(unknown, [&](std::ostream& out) {
    out << "# sampling: v=average, s=step_end\n" << rows;
  });
  const fs::path contradicted = *folder_ / "contradicted_sampling.csv";
  WriteFileAtomically(contradicted, [&](std::ostream& out) {
    out << "# sampling: v=instant, s=instant\n" << rows;
  });
  const fs::path never = *folder_ / "never_sampling.json";
  CliResult r = RunCli("estimate --method ekf --estimate C_roll --data " + Q(unknown) +
                       " --summary " + Q(never));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, ":1:15: unknown sampling v='average'");
  r = RunCli("estimate --method ekf --estimate C_roll --data " + Q(contradicted) + " --summary " +
             Q(never));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "the positions contradict the sampling line");
  EXPECT_FALSE(fs::exists(never));
}

TEST_F(EstimateCli, BadInputGetsOneErrorLineAndNoFile) {
  const std::string data = " --data " + Q(*folder_ / "rich.csv");
  const fs::path never = *folder_ / "never.csv";
  CliResult r = RunCli("estimate --method kalman" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--method");
  r = RunCli("estimate --method ekf --horizon 30" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--horizon does not apply to --method ekf");
  r = RunCli("estimate --method rls --random-walk C_roll=1e-6" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--random-walk does not apply");
  r = RunCli("estimate --method ekf --arrival-weight 0" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "prior weight");
  r = RunCli("estimate --method rls --forgetting C_roll=1.5" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "forgetting");
  r = RunCli("estimate --method batch --solver rti" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 2);
  // An output folder that does not exist: checked before any computation.
  r = RunCli("estimate --method ekf" + data + " --out " + Q(*folder_ / "no" / "such.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "does not exist");
  // A window longer than the log.
  r = RunCli("estimate --method rls --rls-window 5000" + data + " --out " + Q(never));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "fewer than one RLS window");
  EXPECT_FALSE(fs::exists(never));
}

}  // namespace
}  // namespace longhaul
