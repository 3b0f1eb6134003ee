// The mass m as an estimated parameter from the command line (issue 21, item 4): `construct
// --mass` writes a payload other than the truck file's and records it; `mhe` (each solver),
// `estimate` (each method), `solve-window` and `compare` estimate m with the others, in kg, and a
// bad initial mass gets one error line, exit 2 and no file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "formats/atomic_file.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::Q;
using testing::ReadTable;
using testing::RunCli;
using testing::Scratch;
using testing::Table;

// The payload of the data: 42 t on the Table 6.1 truck (whose file says 35 737 kg).
constexpr double kPayloadMass = 42000.0;

class MassCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new fs::path(Scratch("mass"));
    ASSERT_EQ(RunCli("construct --kind rich --duration 240 --seed 4 --mass 42000 --out " +
                     Q(*folder_ / "payload.csv"))
                  .code,
              0);
  }
  static void TearDownTestSuite() { delete folder_; }
  static std::string Data() { return " --data " + Q(*folder_ / "payload.csv"); }
  static fs::path* folder_;
};
fs::path* MassCli::folder_ = nullptr;

TEST_F(MassCli, ConstructRecordsThePayloadInTheTruth) {
  const std::string text = ReadWholeFile(*folder_ / "payload.csv");
  EXPECT_NE(text.find("m=42000 "), std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find("--mass 42000"), std::string::npos);
  EXPECT_NE(text.find("payload: m=42000 kg, not the truck file's m=35737 kg"), std::string::npos);
  // The same seed without --mass is another drive (the torque that holds the set speed is heavier).
  ASSERT_EQ(
      RunCli("construct --kind rich --duration 240 --seed 4 --out " + Q(*folder_ / "empty.csv"))
          .code,
      0);
  EXPECT_NE(ReadWholeFile(*folder_ / "empty.csv"), text);
}

// Every method from the truck file's 35 737 kg (15 % light): the estimate of m moves towards the
// payload and ends within 4 of its own σ of it (a plumbing check: units, columns, keys; the
// accuracy targets are tests/estimation/test_mass_estimation.cc's).
TEST_F(MassCli, EveryMethodEstimatesTheMassInKilograms) {
  for (const char* method : {"mhe", "ekf", "ukf", "rls", "batch"}) {
    const fs::path est = *folder_ / (std::string(method) + ".csv");
    const fs::path summary = *folder_ / (std::string(method) + ".json");
    const CliResult r =
        RunCli(std::string("estimate --method ") + method + Data() +
               " --estimate m,C_roll,CdAf --out " + Q(est) + " --summary " + Q(summary));
    ASSERT_EQ(r.code, 0) << method << ": " << r.err;
    const Table table = ReadTable(est);
    ASSERT_GT(table.rows(), 100u) << method;
    const double m = table.Column("m").back();
    const double std_m = table.Column("std_m").back();
    EXPECT_GT(std_m, 0.0) << method;
    EXPECT_LT(std::abs(m - kPayloadMass), 4.0 * std_m) << method << ": m = " << m;
    EXPECT_LT(std::abs(m - kPayloadMass), std::abs(35737.0 - kPayloadMass)) << method;
    const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
    EXPECT_DOUBLE_EQ(j["estimates"]["m"].get<double>(), m) << method;
  }
}

TEST_F(MassCli, MheWithEverySolverEstimatesTheMass) {
  // Whole-log runs of the converging back ends are slow: 15 s of data (80 windows) for them.
  ASSERT_EQ(RunCli("construct --kind rich --duration 15 --seed 4 --mass 42000 --out " +
                   Q(*folder_ / "short.csv"))
                .code,
            0);
  for (const char* solver : {"rti", "sqp", "ceres", "ceres-ms", "ipopt"}) {
    const fs::path summary = *folder_ / (std::string("mhe_") + solver + ".json");
    const std::string data =
        std::string(solver) == std::string("rti") ? Data() : " --data " + Q(*folder_ / "short.csv");
    const CliResult r = RunCli(std::string("mhe --solver ") + solver + data +
                               " --estimate C_roll,m,CdAf --init m=38000 --summary " + Q(summary));
    ASSERT_EQ(r.code, 0) << solver << ": " << r.err;
    const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
    const double m = j["estimates"]["m"].get<double>();
    const double std_m = j["std"]["m"].get<double>();
    EXPECT_EQ(j["failed_steps"].get<int>(), 0) << solver;
    EXPECT_GT(std_m, 0.0) << solver;
    EXPECT_LT(std::abs(m - kPayloadMass), 4.0 * std_m) << solver << ": m = " << m;
  }
  for (const char* kkt : {"dense", "sparse"}) {
    const CliResult r =
        RunCli(std::string("mhe --kkt ") + kkt + " --data " + Q(*folder_ / "short.csv") +
               " --estimate m,C_roll,CdAf,W --summary " +
               Q(*folder_ / (std::string("kkt_") + kkt + ".json")));
    ASSERT_EQ(r.code, 0) << kkt << ": " << r.err;
  }
}

// One window by every back end: the same optimum (the SQP is the reference), in kg.
TEST_F(MassCli, CompareAgreesOnTheMass) {
  const fs::path summary = *folder_ / "compare.json";
  const CliResult r = RunCli("compare" + Data() +
                             " --start 600 --horizon 300 --estimate m,C_roll,CdAf,W --init "
                             "m=38000 --summary " +
                             Q(summary));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(summary));
  const double m = j["solvers"]["sqp"]["estimates"]["m"].get<double>();
  EXPECT_GT(m, 20000.0);
  EXPECT_LT(m, 80000.0);
  // ceres and ipopt solve (3.17) exactly, to their tolerances of 1e-10 and below: 1e-6 relative;
  // ceres-ms is a penalty form whose optimum differs by O(σ_w²) (estimation/window_solver.h).
  for (const char* solver : {"ceres", "ipopt"}) {
    EXPECT_LT(j["agreement_with_sqp"][solver]["estimates_max_relative_difference"].get<double>(),
              1e-6)
        << solver;
  }
  const fs::path window = *folder_ / "window.json";
  ASSERT_EQ(RunCli("solve-window" + Data() +
                   " --start 600 --horizon 300 --estimate m,C_roll,CdAf,W --init m=38000 "
                   "--summary " +
                   Q(window))
                .code,
            0);
  const nlohmann::json w = nlohmann::json::parse(ReadWholeFile(window));
  EXPECT_DOUBLE_EQ(w["estimates"]["m"].get<double>(), m);
}

TEST_F(MassCli, BadInitialMassGetsOneErrorLineAndNoFile) {
  const fs::path never = *folder_ / "never.csv";
  const fs::path never_json = *folder_ / "never.json";
  for (const char* command : {"mhe", "estimate --method ekf", "estimate --method rls",
                              "estimate --method batch", "solve-window", "compare"}) {
    for (const char* value : {"0", "-35000", "nan", "inf"}) {
      const std::string out = std::string(command).rfind("mhe", 0) == 0 ||
                                      std::string(command).rfind("estimate", 0) == 0
                                  ? " --out " + Q(never)
                                  : "";
      const CliResult r =
          RunCli(std::string(command) + Data() + " --estimate m,C_roll --init m=" + value + out +
                 " --summary " + Q(never_json));
      EXPECT_EQ(r.code, 2) << command << " m=" << value << ": " << r.err;
      ExpectOneErrorLine(r, "m");
      EXPECT_FALSE(fs::exists(never)) << command << " m=" << value;
      EXPECT_FALSE(fs::exists(never_json)) << command << " m=" << value;
    }
  }
  CliResult r = RunCli("mhe" + Data() + " --estimate C_roll --init m=-1");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "not estimated");
  for (const char* value : {"0", "-1", "nan"}) {
    r = RunCli(std::string("construct --kind rich --duration 10 --mass ") + value + " --out " +
               Q(never));
    EXPECT_EQ(r.code, 2) << value << ": " << r.err;
    ExpectOneErrorLine(r, "--mass");
    EXPECT_FALSE(fs::exists(never));
  }
}

}  // namespace
}  // namespace longhaul
