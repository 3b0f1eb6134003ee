// `longhaul construct --kind driver2` and `longhaul driver-mhe` as a user meets them.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::Q;
using testing::RunCli;
using testing::Scratch;

constexpr double kKp = 7.5832e5, kKi = 2.6019e5;  // the constructed driver (Fig. 6.20 gains)
// The data's own deviations: speed noise 0.05 m/s, θ and v_ref exact (tight weights).
const char* const kSigma = " --sigma v=0.05,theta=1e-5,vref=1e-4";
// The Fig. 6.19 data are made with the thesis's smooth saturation (construct --kind driver2):
// their reproduction names its a, which is not the command's default.
const char* const kThesisSmoothness = " --smoothness 5e-6";

TEST(DriverMheCli, AugmentedIdentifiesTheGainsAndWritesTheFixedKeys) {
  const fs::path folder = Scratch("driver_mhe");
  ASSERT_EQ(RunCli("construct --kind driver2 --duration 900 --out " + Q(folder / "d.csv")).code, 0);
  const CliResult r = RunCli(
      "driver-mhe --data " + Q(folder / "d.csv") + " --init Kp=6.82488e5,Ki=2.34171e5" + kSigma +
      kThesisSmoothness + " --out " + Q(folder / "est.csv") + " --summary " + Q(folder / "s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("windows"), std::string::npos) << "progress on stderr";
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(folder / "s.json"));
  ASSERT_TRUE(j.contains("estimates"));
  ASSERT_TRUE(j.contains("converged"));
  EXPECT_TRUE(j["converged"].get<bool>());
  // Within the library test's 2 % (tests/estimation/test_driver_mhe.cc).
  EXPECT_NEAR(j["estimates"]["Kp"].get<double>(), kKp, 0.02 * kKp);
  EXPECT_NEAR(j["estimates"]["Ki"].get<double>(), kKi, 0.02 * kKi);
  const MeasurementLog est =
      ReadLog(folder / "est.csv", {"t", "Kp", "std_Kp", "Ki", "std_Ki", "I"});
  EXPECT_EQ(est.rows(), 9001u - 50u);
  EXPECT_EQ(j["steps"].get<std::size_t>(), est.rows());
}

TEST(DriverMheCli, ThesisMethodRunsAndIsNotSettled) {
  const fs::path folder = Scratch("driver_mhe_thesis");
  ASSERT_EQ(RunCli("construct --kind driver2 --duration 300 --out " + Q(folder / "d.csv")).code, 0);
  const CliResult r = RunCli("driver-mhe --data " + Q(folder / "d.csv") +
                             " --method thesis --init Kp=6.82488e5,Ki=2.34171e5" + kSigma +
                             kThesisSmoothness + " --summary " + Q(folder / "s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(folder / "s.json"));
  EXPECT_FALSE(j["converged"].get<bool>());
  EXPECT_EQ(j["method"], "thesis");
}

// Data from a real, hard power limit (the trap): the default smoothness identifies the
// gains; the thesis's a = 5e-6 (a 6 % lower loop gain even far from the limit) does not.
TEST(DriverMheCli, DefaultSmoothnessFitsAHardLimit) {
  const fs::path folder = Scratch("driver_mhe_hard");
  ASSERT_EQ(RunCli("construct --kind driver2 --saturation hard --duration 900 --out " +
                   Q(folder / "d.csv"))
                .code,
            0);
  const std::string common =
      "driver-mhe --data " + Q(folder / "d.csv") + " --init Kp=6.82488e5,Ki=2.34171e5" + kSigma;
  CliResult r = RunCli(common + " --summary " + Q(folder / "default.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(ReadWholeFile(folder / "default.json"));
  EXPECT_TRUE(j["converged"].get<bool>());
  // The library test's 2 % (tests/estimation/test_driver_mhe.cc), here with a near-hard limit.
  EXPECT_NEAR(j["estimates"]["Kp"].get<double>(), kKp, 0.02 * kKp);
  EXPECT_NEAR(j["estimates"]["Ki"].get<double>(), kKi, 0.02 * kKi);
  r = RunCli(common + kThesisSmoothness + " --summary " + Q(folder / "thesis.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(ReadWholeFile(folder / "thesis.json"));
  const double kp_error = std::abs(j["estimates"]["Kp"].get<double>() / kKp - 1.0);
  const double ki_error = std::abs(j["estimates"]["Ki"].get<double>() / kKi - 1.0);
  EXPECT_GT(std::max(kp_error, ki_error), 0.1) << "the model error of a = 5e-6 should show";
  EXPECT_NE(r.err.find("warning: the fit's p residuals"), std::string::npos) << r.err;
}

// Stated deviations far from the data's: Table 6.3's σ_v = 0.5 m/s on a speed with 0.05 m/s of
// noise, and σ_θ = 1.7e-3 rad on an exact slope, are both reported as too large.
TEST(DriverMheCli, WarnsWhenTheStatedSigmaDoesNotFitTheResiduals) {
  const fs::path folder = Scratch("driver_mhe_sigma");
  ASSERT_EQ(RunCli("construct --kind driver2 --duration 300 --out " + Q(folder / "d.csv")).code, 0);
  const std::string common = "driver-mhe --data " + Q(folder / "d.csv") +
                             " --init Kp=6.82488e5,Ki=2.34171e5" + kThesisSmoothness;
  CliResult r = RunCli(common + " --summary " + Q(folder / "s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::size_t low = r.err.find("warning: the fit's residuals of ");
  ASSERT_NE(low, std::string::npos) << r.err;
  const std::string line = r.err.substr(low, r.err.find('\n', low) - low);
  EXPECT_NE(line.find(" v"), std::string::npos) << line;
  EXPECT_NE(line.find("theta"), std::string::npos) << line;
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(folder / "s.json"));
  EXPECT_LT(j["residual_rms_over_sigma"]["v"].get<double>(), 1.0 / 3.0);
  // With the data's own deviations the speed and power channels fit; on data from a hard limit
  // with the thesis's a (DefaultSmoothnessFitsAHardLimit's case) the power residuals do not.
  r = RunCli(common + kSigma + " --summary " + Q(folder / "s2.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json fitted = nlohmann::json::parse(ReadWholeFile(folder / "s2.json"));
  for (const char* channel : {"v", "p"}) {
    EXPECT_GT(fitted["residual_rms_over_sigma"][channel].get<double>(), 1.0 / 3.0) << channel;
    EXPECT_LT(fitted["residual_rms_over_sigma"][channel].get<double>(), 3.0) << channel;
  }
  EXPECT_EQ(r.err.find("warning: the fit's v residuals"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("warning: the fit's p residuals"), std::string::npos) << r.err;
}

TEST(DriverMheCli, BadInputGetsOneErrorLine) {
  const fs::path folder = Scratch("driver_mhe_bad");
  ASSERT_EQ(RunCli("construct --kind rich --duration 20 --out " + Q(folder / "rich.csv")).code, 0);
  CliResult r = RunCli("driver-mhe --data " + Q(folder / "rich.csv") + " --init Kp=7e5");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "column 'p' is missing");
  ASSERT_EQ(RunCli("construct --kind driver2 --duration 20 --out " + Q(folder / "d.csv")).code, 0);
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") + " --init Kd=3");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "Kd");
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") + " --init Kp=7e5,Kb=2 --Kb 1");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "drop --Kb");
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") + " --init Kp=7e5 --Kp 7e5");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "drop --Kp");
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") +
             " --init Kp=7e5 --solver sqp --iterations 3");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--iterations");
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") +
             " --init Kp=7e5 --method thesis --drift 0.01");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--drift");
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") + " --init Kp=7e5 --sigma p=-2");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--sigma");
  r = RunCli("driver-mhe --data " + Q(folder / "d.csv") +
             " --init Kp=7e5 --horizon 500 --summary " + Q(folder / "never.json"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "--horizon");
  EXPECT_FALSE(fs::exists(folder / "never.json"));
}

}  // namespace
}  // namespace longhaul
