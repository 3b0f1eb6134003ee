// `longhaul construct --kind driver1` and `longhaul fit-driver` as a user meets them.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "formats/atomic_file.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::RunCli;
using testing::Scratch;

using testing::Q;

TEST(FitDriverCli, FitsConstructedDataAndWritesTheFixedKeys) {
  const fs::path folder = Scratch("fit_driver");
  ASSERT_EQ(RunCli("construct --kind driver1 --duration 900 --out " + Q(folder / "d.csv")).code, 0);
  const CliResult r =
      RunCli("fit-driver --data " + Q(folder / "d.csv") + " --summary " + Q(folder / "fit.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(folder / "fit.json"));
  for (const char* key : {"Kp", "Ki", "I0", "cost"}) EXPECT_TRUE(j.contains(key)) << key;
  // The constructed driver's gains (Fig. 6.20), within the library test's 3 %.
  EXPECT_NEAR(j["Kp"].get<double>(), 7.5832e5, 0.03 * 7.5832e5);
  EXPECT_NEAR(j["Ki"].get<double>(), 2.6019e5, 0.03 * 2.6019e5);
}

TEST(FitDriverCli, WarnsWhenPmaxMissesTheLogsLimit) {
  // The constructed driver saturates at 350 kW (Fig. 6.20's p_max), with 2 kW noise on p.
  const fs::path folder = Scratch("fit_driver_pmax");
  ASSERT_EQ(RunCli("construct --kind driver1 --duration 900 --out " + Q(folder / "d.csv")).code, 0);
  const std::string fit = "fit-driver --data " + Q(folder / "d.csv");
  // The right limit: no warning.
  CliResult r = RunCli(fit);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  // Stated too high: the saturated samples are not masked; the plateau's median names the limit
  // to within the noise on p, σ_p = 2 kW (the plateau also holds the last samples of the rises
  // into the limit, which pull the median down by a fraction of σ_p).
  r = RunCli(fit + " --pmax 400000");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string hint = "a power limit the fit does not mask? (--pmax ";
  const std::size_t at = r.err.find(hint);
  ASSERT_NE(at, std::string::npos) << r.err;
  EXPECT_NEAR(std::stod(r.err.substr(at + hint.size())), 3.5e5, 2000.0) << r.err;
  // Stated too low: samples above it by more than the margin.
  r = RunCli(fit + " --pmax 300000");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("the truck's limit is higher than stated"), std::string::npos) << r.err;
}

TEST(FitDriverCli, BadInputGetsOneErrorLine) {
  const fs::path folder = Scratch("fit_driver_bad");
  ASSERT_EQ(RunCli("construct --kind rich --duration 20 --out " + Q(folder / "rich.csv")).code, 0);
  CliResult r = RunCli("fit-driver --data " + Q(folder / "rich.csv"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "column 'p' is missing");
  ASSERT_EQ(RunCli("construct --kind driver1 --duration 60 --out " + Q(folder / "d.csv")).code, 0);
  r = RunCli("fit-driver --data " + Q(folder / "d.csv") + " --huber -3");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--huber");
  r = RunCli("fit-driver --data " + Q(folder / "d.csv") + " --from 500 --to 600 --summary " +
             Q(folder / "never.json"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "fit range");
  EXPECT_FALSE(fs::exists(folder / "never.json"));
  r = RunCli("fit-driver --data " + Q(folder / "d.csv") + " --speed-noise 0.05");
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r, "--huber none");
}

}  // namespace
}  // namespace longhaul
