// `longhaul solve-window --solver ...`, `longhaul compare` and `longhaul mhe --solver ...` with
// the Ceres and Ipopt back ends, as a user meets them.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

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

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

// The window solvers agree to 1e-6 relative on the estimates (tests/estimation/
// test_window_solvers.cc); multiple shooting with its default process noise to 1e-5.
constexpr double kExactAgreement = 1e-6;
constexpr double kMultipleShootingAgreement = 1e-5;

class CompareCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new fs::path(Scratch("compare"));
    ASSERT_EQ(
        RunCli("construct --kind rich --duration 20 --seed 5 --out " + Q(*folder_ / "rich.csv"))
            .code,
        0);
  }
  static void TearDownTestSuite() { delete folder_; }
  static std::string Data() { return " --data " + Q(*folder_ / "rich.csv"); }
  static nlohmann::json Read(const fs::path& path) {
    return nlohmann::json::parse(ReadWholeFile(path));
  }
  static fs::path* folder_;
};
fs::path* CompareCli::folder_ = nullptr;

TEST_F(CompareCli, SolveWindowWithEverySolverGivesTheSameEstimates) {
  nlohmann::json reference;
  for (const char* solver : {"sqp", "ceres", "ceres-ms", "ipopt"}) {
    const fs::path summary = *folder_ / (std::string("window_") + solver + ".json");
    const CliResult r =
        RunCli("solve-window" + Data() + " --start 40 --horizon 70 --estimate C_roll,W --solver " +
               solver + " --summary " + Q(summary));
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = Read(summary);
    for (const char* key : {"estimates", "objective", "iterations", "time_us", "converged"}) {
      EXPECT_TRUE(j.contains(key)) << solver << ": " << key;
    }
    EXPECT_TRUE(j["converged"].get<bool>()) << solver;
    EXPECT_EQ(j["solver"], solver);
    EXPECT_GT(j["time_us"].get<double>(), 0.0);
    EXPECT_FALSE(j["backend"]["name"].get<std::string>().empty()) << solver;
    if (reference.is_null()) {
      reference = j;
      continue;
    }
    // Ceres and Ipopt name their termination in their own words.
    EXPECT_FALSE(j["backend"]["status_text"].get<std::string>().empty()) << solver;
    const double tolerance =
        std::string(solver) == "ceres-ms" ? kMultipleShootingAgreement : kExactAgreement;
    for (const char* name : {"C_roll", "W"}) {
      const double a = j["estimates"][name].get<double>();
      const double b = reference["estimates"][name].get<double>();
      EXPECT_NEAR(a, b, tolerance * std::abs(b)) << solver << " " << name;
    }
  }
}

TEST_F(CompareCli, CompareWritesEverySolverAndTheRtiStep) {
  const fs::path summary = *folder_ / "compare.json";
  const CliResult r =
      RunCli("compare" + Data() + " --start 40 --horizon 70 --repeat 2 --summary " + Q(summary));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = Read(summary);
  ASSERT_TRUE(j.contains("solvers"));
  ASSERT_TRUE(j.contains("rti_step_time_us"));
  EXPECT_GT(j["rti_step_time_us"].get<double>(), 0.0);
  for (const char* solver : {"sqp", "ceres", "ceres-ms", "ipopt"}) {
    ASSERT_TRUE(j["solvers"].contains(solver)) << solver;
    const nlohmann::json& s = j["solvers"][solver];
    for (const char* key : {"estimates", "objective", "iterations", "time_us", "converged"}) {
      EXPECT_TRUE(s.contains(key)) << solver << ": " << key;
    }
    EXPECT_TRUE(s["converged"].get<bool>()) << solver;
    EXPECT_EQ(s["repetitions"], 2);
    // Every solve to convergence takes longer than one RTI step (which solves one QP).
    EXPECT_GT(j["time_in_rti_steps"][solver].get<double>(), 1.0) << solver;
  }
  for (const char* solver : {"ceres", "ipopt"}) {
    EXPECT_LT(j["agreement_with_sqp"][solver]["estimates_max_relative_difference"].get<double>(),
              kExactAgreement)
        << solver;
    EXPECT_LT(j["agreement_with_sqp"][solver]["objective_relative_difference"].get<double>(), 1e-8)
        << solver;
  }
  EXPECT_LT(j["agreement_with_sqp"]["ceres-ms"]["estimates_max_relative_difference"].get<double>(),
            kMultipleShootingAgreement);
  // A subset, in the order given.
  const fs::path two = *folder_ / "two.json";
  ASSERT_EQ(RunCli("compare" + Data() + " --estimate CdAf --solvers ipopt,ceres --rti-repeat 3 " +
                   "--summary " + Q(two))
                .code,
            0);
  const nlohmann::json k = Read(two);
  EXPECT_EQ(k["solvers"].size(), 2u);
  EXPECT_FALSE(k.contains("agreement_with_sqp"));  // no reference without sqp
}

TEST_F(CompareCli, MheRunsWithEveryBackend) {
  nlohmann::json reference;
  for (const char* solver : {"sqp", "ceres", "ceres-ms", "ipopt"}) {
    const fs::path summary = *folder_ / (std::string("mhe_") + solver + ".json");
    const fs::path out = *folder_ / (std::string("mhe_") + solver + ".csv");
    const CliResult r = RunCli("mhe" + Data() + " --estimate C_roll --init C_roll=0.006 --solver " +
                               solver + " --out " + Q(out) + " --summary " + Q(summary));
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = Read(summary);
    EXPECT_EQ(j["solver"], solver);
    EXPECT_EQ(j["steps"], 201 - 70);
    EXPECT_EQ(j["failed_steps"], 0) << solver;
    EXPECT_EQ(ReadLog(out, {"t", "C_roll", "std_C_roll"}).rows(), 131u);
    if (reference.is_null()) {
      reference = j;
      continue;
    }
    // The updated arrival carries each window's few 1e-7 σ on; C_roll's σ is ≈ 20 % of it here.
    const double b = reference["estimates"]["C_roll"].get<double>();
    EXPECT_NEAR(j["estimates"]["C_roll"].get<double>(), b, 1e-5 * b) << solver;
  }
}

TEST_F(CompareCli, BadOptionsGetOneErrorLine) {
  CliResult r = RunCli("compare" + Data() + " --solvers sqp,acados");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "unknown window solver 'acados' (allowed: sqp, ceres, ceres-ms, ipopt)");
  r = RunCli("compare" + Data() + " --solvers ceres,ceres");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "twice");
  r = RunCli("solve-window" + Data() + " --solver bfgs");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "bfgs");
  r = RunCli("mhe" + Data() + " --solver ceres-ms --process-noise v=0");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--process-noise: v must be positive");
  r = RunCli("solve-window" + Data() + " --solver ipopt --ipopt-hessian bfgs");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "bfgs");
  const fs::path never = *folder_ / "never.json";
  r = RunCli("compare" + Data() + " --start 150 --horizon 70 --summary " + Q(never));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "runs past the log's last sample");
  EXPECT_FALSE(fs::exists(never));
}

}  // namespace
}  // namespace longhaul
