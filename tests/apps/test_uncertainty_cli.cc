// `longhaul uncertainty` as a user meets it: the fixed options and summary keys, the numbers the
// library computes (the command adds no numerics), the same bytes whatever the thread count, one
// error line with exit 2 (usage) or 1 (failed computation), and no output after a failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "prediction/road_plan.h"
#include "prediction/uncertainty.h"
#include "problems/default_road.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

using testing::Q;
using testing::RunCli;

const std::string kRoad = std::string(LONGHAUL_SOURCE_DIR) + "/data/roads/default.csv";
// 2 km from km 20, 200 samples: a fraction of a second.
const std::string kCase = " --road '" + kRoad + "' --s0 20000 --v0 23 --p0 80000 --horizon 2000";

nlohmann::json ReadJson(const fs::path& path) { return nlohmann::json::parse(ReadWholeFile(path)); }

prediction::RoadPlan CasePlan() {
  return prediction::MakeRoadPlan(DefaultRoad(), {20000, 2000, 1});
}

TEST(UncertaintyCli, HelpNamesTheFixedOptions) {
  const testing::CliResult r = RunCli("uncertainty --help");
  EXPECT_EQ(r.code, 0);
  for (const char* option : {"--road", "--truck", "--s0", "--v0", "--I0", "--p0", "--horizon",
                             "--ds", "--driver", "--Kp", "--Ki", "--Kb", "--pmax", "--method",
                             "--samples", "--seed", "--summary", "--out", "--threads"}) {
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
  }
  EXPECT_NE(RunCli("--help").out.find("uncertainty"), std::string::npos);
}

TEST(UncertaintyCli, MonteCarloSummaryIsTheLibrarysAndIndependentOfThreads) {
  const fs::path folder = testing::Scratch("uncertainty_mc");
  const std::string run = "uncertainty" + kCase + " --samples 200 --seed 5 --summary ";
  testing::CliResult r = RunCli(run + Q(folder / "one.json") + " --threads 1 --out " +
                                Q(folder / "one.csv") + " --finals " + Q(folder / "finals.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  r = RunCli(run + Q(folder / "two.json") + " --threads 2 --out " + Q(folder / "two.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadWholeFile(folder / "one.csv"), ReadWholeFile(folder / "two.csv"));
  const nlohmann::json one = ReadJson(folder / "one.json");
  const nlohmann::json two = ReadJson(folder / "two.json");
  EXPECT_EQ(one["final_v"], two["final_v"]);
  EXPECT_EQ(one["final_tau"], two["final_tau"]);
  EXPECT_GT(one["time_s"].get<double>(), 0.0);
  EXPECT_EQ(one["samples"], 200);
  EXPECT_EQ(one["method"], "mc");

  const prediction::RoadPlan plan = CasePlan();
  prediction::ClosedLoop loop;
  const double I0 = prediction::IntegratorFromPower(loop, 80000.0, plan.vlim[0] - 23.0);
  prediction::MonteCarloOptions options;
  options.samples = 200;
  options.seed = 5;
  const prediction::MonteCarloResult mc =
      prediction::RunMonteCarlo(plan, loop, {23.0, I0, 0.0}, {}, options);
  ASSERT_TRUE(mc.ok()) << mc.message;
  const prediction::DistributionSummary v = prediction::Summarize(mc.final_v);
  const prediction::DistributionSummary tau = prediction::Summarize(mc.final_tau);
  // JSON numbers are written with 17 digits: they read back to the same doubles.
  EXPECT_EQ(one["final_v"]["mean"].get<double>(), v.mean);
  EXPECT_EQ(one["final_v"]["std"].get<double>(), v.std);
  EXPECT_EQ(one["final_tau"]["mean"].get<double>(), tau.mean);
  EXPECT_EQ(one["final_tau"]["std"].get<double>(), tau.std);
  EXPECT_EQ(one["final_v"]["jarque_bera"].get<double>(), v.jarque_bera);

  const testing::Table finals = testing::ReadTable(folder / "finals.csv");
  ASSERT_EQ(finals.names, (std::vector<std::string>{"sample", "v", "tau"}));
  ASSERT_EQ(finals.rows(), 200u);
  EXPECT_EQ(finals.Column("v"), mc.final_v);
  EXPECT_EQ(finals.Column("tau"), mc.final_tau);

  const testing::Table bands = testing::ReadTable(folder / "one.csv");
  ASSERT_EQ(bands.names, (std::vector<std::string>{"s", "v_mean", "v_std", "tau_mean", "tau_std",
                                                   "saturated_fraction"}));
  ASSERT_EQ(bands.rows(), plan.s.size());
  for (std::size_t i = 0; i < bands.rows(); i += 100) {
    EXPECT_EQ(bands.Column("v_std")[i], mc.bands.v_std[i]);
    EXPECT_EQ(bands.Column("tau_mean")[i], mc.bands.tau_mean[i]);
  }
}

TEST(UncertaintyCli, LinearSummaryIsTheLibrarys) {
  const fs::path folder = testing::Scratch("uncertainty_linear");
  const testing::CliResult r = RunCli("uncertainty" + kCase + " --driver 2 --method linear " +
                                      "--summary " + Q(folder / "s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json s = ReadJson(folder / "s.json");
  const prediction::RoadPlan plan = CasePlan();
  prediction::ClosedLoop loop;
  loop.model = models::DriverModel::kModel2;
  const double I0 = prediction::IntegratorFromPower(loop, 80000.0, plan.vlim[0] - 23.0);
  const prediction::FirstOrderResult f =
      prediction::PropagateFirstOrder(plan, loop, {23.0, I0, 0.0});
  ASSERT_TRUE(f.ok()) << f.message;
  EXPECT_EQ(s["final_v"]["mean"].get<double>(), f.bands.v_mean.back());
  EXPECT_EQ(s["final_v"]["std"].get<double>(), f.bands.v_std.back());
  EXPECT_EQ(s["final_tau"]["std"].get<double>(), f.bands.tau_std.back());
  EXPECT_EQ(s["saturation"], "smooth");
  EXPECT_GE(s["time_s"].get<double>(), 0.0);
  // The closed loop from a driver file alone (no --driver): the same propagation.
  WriteFileAtomically(folder / "d2.json", [](std::ostream& out) {
    out << R"({"driver": 2, "Kp": 758320, "Ki": 260190, "Kb": 1})"
        << "\n";
  });
  const testing::CliResult from_file =
      RunCli("uncertainty" + kCase + " --method linear --driver-file " + Q(folder / "d2.json") +
             " --summary " + Q(folder / "f.json"));
  ASSERT_EQ(from_file.code, 0) << from_file.err;
  EXPECT_EQ(ReadJson(folder / "f.json")["final_v"]["std"].get<double>(), f.bands.v_std.back());
}

TEST(UncertaintyCli, BadUsageExitsTwo) {
  const fs::path folder = testing::Scratch("uncertainty_usage");
  const std::string summary = " --summary " + Q(folder / "s.json");
  struct Case {
    std::string arguments;
    std::string fragment;
  };
  for (const Case& c :
       {Case{kCase + " --method exact", "--method"},
        Case{kCase + " --method linear", "add --driver 2"},
        Case{kCase + " --method linear --driver 2 --saturation hard", "smooth saturation"},
        Case{kCase + " --samples 1", "at least 2"}, Case{kCase + " --threads -1", "--threads"},
        Case{" --road '" + kRoad + "' --v0 0.5", "below the speed floor"},
        Case{" --road '" + kRoad + "' --v0 20 --horizon 0.2", "shorter than half"}}) {
    const testing::CliResult r = RunCli("uncertainty" + c.arguments + summary);
    EXPECT_EQ(r.code, 2) << c.arguments << ": " << r.err;
    testing::ExpectOneErrorLine(r, c.fragment);
    EXPECT_FALSE(fs::exists(folder / "s.json")) << c.arguments;
  }
  const testing::CliResult r = RunCli("uncertainty" + kCase);
  EXPECT_EQ(r.code, 2);
  testing::ExpectOneErrorLine(r, "--summary");
}

TEST(UncertaintyCli, FailedComputationExitsOneAndWritesNothing) {
  // A truck that cannot climb: the speed falls below the floor; an existing summary stays.
  const fs::path folder = testing::Scratch("uncertainty_failed");
  std::ofstream(folder / "s.json") << "keep me\n";
  for (const char* method : {"mc --samples 20", "linear --driver 2"}) {
    const testing::CliResult r =
        RunCli("uncertainty --road '" + kRoad + "' --s0 2000 --v0 20 --pmax 1e4 --method " +
               method + " --summary " + Q(folder / "s.json") + " --out " + Q(folder / "b.csv"));
    EXPECT_EQ(r.code, 1) << method << ": " << r.err;
    testing::ExpectOneErrorLine(r, "below the floor");
    EXPECT_EQ(ReadWholeFile(folder / "s.json"), "keep me\n");
    EXPECT_FALSE(fs::exists(folder / "b.csv"));
  }
}

}  // namespace
}  // namespace longhaul
