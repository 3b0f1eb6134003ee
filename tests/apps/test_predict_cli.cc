// `longhaul predict` as a user meets it: the fixed options and columns, the rows the library
// computes, the horizon cut reported, one error line with exit 1 (data, failed computation) or 2
// (usage), and no output file after a failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"
#include "problems/default_road.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

using Result = testing::CliResult;
using testing::RunCli;

fs::path Scratch(const std::string& name) { return testing::Scratch("predict_" + name); }

// Exactly one stderr line, the error (predict prints no progress).
void ExpectOnlyErrorLine(const Result& r, const std::string& fragment) {
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  testing::ExpectOneErrorLine(r, fragment);
}

using testing::ReadTable;
using testing::Table;

const std::string kDefaultRoad = std::string(LONGHAUL_SOURCE_DIR) + "/data/roads/default.csv";

TEST(PredictCli, HelpNamesTheFixedOptions) {
  const Result r = RunCli("predict --help");
  EXPECT_EQ(r.code, 0);
  for (const char* option :
       {"--road", "--truck", "--s0", "--v0", "--I0", "--p0", "--horizon", "--ds", "--driver",
        "--Kp", "--Ki", "--Kb", "--pmax", "--integrator", "--out"}) {
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
  }
  EXPECT_NE(RunCli("--help").out.find("predict"), std::string::npos);
}

// The file holds exactly what the library computes (the CLI adds no numerics): columns
// s,t,v,tau,p,I, n + 1 rows, numbers that read back to the same doubles.
TEST(PredictCli, WritesTheLibrarysPrediction) {
  const fs::path folder = Scratch("thesis");
  const Result r = RunCli("predict --road '" + kDefaultRoad +
                          "' --s0 10000 --v0 19 --p0 60000 --horizon 3000 --ds 1 --driver 1 "
                          "--out '" +
                          (folder / "p.csv").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Table log = ReadTable(folder / "p.csv");
  ASSERT_EQ(log.names, (std::vector<std::string>{"s", "t", "v", "tau", "p", "I"}));
  ASSERT_EQ(log.rows(), 3001u);

  const prediction::RoadPlan plan = prediction::MakeRoadPlan(DefaultRoad(), {10000, 3000, 1});
  prediction::ClosedLoop loop;
  prediction::Prediction expected;
  const double I0 = prediction::IntegratorFromPower(loop, 60000.0, plan.vlim[0] - 19.0);
  ASSERT_TRUE(prediction::PredictThesisForm(plan, loop, {19.0, I0, 0.0}, &expected).ok());
  for (std::size_t i = 0; i < log.rows(); i += 250) {
    EXPECT_EQ(log.Column("s")[i], expected.s[i]);
    EXPECT_EQ(log.Column("t")[i], expected.t[i]);
    EXPECT_EQ(log.Column("v")[i], expected.v[i]);
    EXPECT_EQ(log.Column("tau")[i], expected.tau[i]);
    EXPECT_EQ(log.Column("p")[i], expected.p[i]);
    EXPECT_EQ(log.Column("I")[i], expected.I[i]);
  }
  // (5.9): the first row's power is the measured one.
  EXPECT_NEAR(log.Column("p")[0], 60000.0, 1e-6);
  EXPECT_NEAR(log.Column("tau")[0], 60000.0 * 0.49 / 19.0, 1e-9);
  // Same command, same bytes.
  const std::string first = ReadWholeFile(folder / "p.csv");
  ASSERT_EQ(RunCli("predict --road '" + kDefaultRoad +
                   "' --s0 10000 --v0 19 --p0 60000 --horizon 3000 --out '" +
                   (folder / "p.csv").string() + "'")
                .code,
            0);
  EXPECT_EQ(ReadWholeFile(folder / "p.csv"), first);
}

// The fast form writes the same rows; it agrees with the thesis form within the thesis form's
// own error at ds = 1 m (test_fast_integrator: ~0.03 m/s on this window).
TEST(PredictCli, FastIntegratorWritesTheSameRows) {
  const fs::path folder = Scratch("fast");
  for (const char* integrator : {"thesis", "fast"}) {
    const Result r = RunCli(
        "predict --road '" + kDefaultRoad +
        "' --s0 10000 --v0 19 --p0 60000 --horizon 3000 --driver 2 --integrator " + integrator +
        " --out '" + (folder / (std::string(integrator) + ".csv")).string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  const Table thesis = ReadTable(folder / "thesis.csv");
  const Table fast = ReadTable(folder / "fast.csv");
  ASSERT_EQ(fast.rows(), thesis.rows());
  for (std::size_t i = 0; i < fast.rows(); ++i) {
    ASSERT_EQ(fast.Column("s")[i], thesis.Column("s")[i]);
    ASSERT_NEAR(fast.Column("v")[i], thesis.Column("v")[i], 0.05) << i;
  }
  EXPECT_NE(ReadWholeFile(folder / "fast.csv").find("fast form"), std::string::npos);
}

TEST(PredictCli, SaysWhereTheHorizonIsCut) {
  const fs::path folder = Scratch("cut");
  const Result r = RunCli("predict --road '" + kDefaultRoad +
                          "' --s0 62000 --v0 22 --horizon 3000 "
                          "--out '" +
                          (folder / "p.csv").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("horizon cut at the road's end at 64000 m"), std::string::npos) << r.err;
  const std::string text = ReadWholeFile(folder / "p.csv");
  EXPECT_NE(text.find("# initial state: v0 = 22 m/s, I0 = 0; road plan: horizon cut"),
            std::string::npos);
  EXPECT_EQ(ReadTable(folder / "p.csv").rows(), 2001u);
}

// A VECTO-style road: a stop at 500 m whose zero limit holds until 700 m.
TEST(PredictCli, AStopCutsTheHorizonAndCannotBeAStart) {
  const fs::path folder = Scratch("stop");
  std::ofstream(folder / "stop.vdri") << "<s>,<v>,<grad>,<stop>\n0,0,0,10\n10,60,1,0\n"
                                         "500,0,0,30\n700,60,0,0\n3000,60,0,0\n";
  const std::string road = "'" + (folder / "stop.vdri").string() + "'";
  Result r = RunCli("predict --road " + road + " --s0 10 --v0 16 --out '" +
                    (folder / "p.csv").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("horizon cut at the stop at 500 m"), std::string::npos) << r.err;
  EXPECT_EQ(ReadTable(folder / "p.csv").rows(), 491u);
  r = RunCli("predict --road " + road + " --s0 600 --v0 16 --out '" + (folder / "q.csv").string() +
             "'");
  EXPECT_EQ(r.code, 2);
  ExpectOnlyErrorLine(r, "inside the stop at 500 m");
  EXPECT_NE(r.err.find("start at or after 700 m"), std::string::npos);
  EXPECT_FALSE(fs::exists(folder / "q.csv"));
}

TEST(PredictCli, BadUsageExitsTwo) {
  const fs::path folder = Scratch("usage");
  const std::string out = " --out '" + (folder / "p.csv").string() + "'";
  const std::string road = " --road '" + kDefaultRoad + "'";
  struct Case {
    std::string arguments;
    std::string fragment;
  };
  for (const Case& c :
       {Case{road + " --v0 20 --s0 -5", "outside"},
        Case{road + " --v0 0.5", "below the speed floor"},
        Case{road + " --v0 20 --I0 1 --p0 3", "excludes"},
        Case{road + " --v0 20 --driver 4", "--driver"},
        Case{road + " --v0 20 --ds 0", "must be positive"},
        Case{road + " --v0 20 --horizon 0.2", "shorter than half a step"},
        Case{road + " --v0 20 --driver 2 --Kb 0", "Kb"},
        Case{road + " --v0 20 --Ki 0 --p0 1e5", "needs Ki > 0"}, Case{road + " --v0 nan", "finite"},
        Case{road + " --v0 20 --integrator euler", "--integrator"}, Case{" --v0 20", "--road"}}) {
    const Result r = RunCli("predict" + c.arguments + out);
    EXPECT_EQ(r.code, 2) << c.arguments << ": " << r.err;
    ExpectOnlyErrorLine(r, c.fragment);
    EXPECT_FALSE(fs::exists(folder / "p.csv")) << c.arguments;
  }
}

TEST(PredictCli, BadDataAndFailedPredictionsExitOne) {
  const fs::path folder = Scratch("data");
  std::ofstream(folder / "bad.csv") << "s,vlim,alt\n0,22,0\n100,abc,1\n";
  Result r = RunCli("predict --road '" + (folder / "bad.csv").string() + "' --v0 20 --out '" +
                    (folder / "p.csv").string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOnlyErrorLine(r, "bad.csv:3:2:");
  // A truck that cannot climb: the speed falls below the floor; nothing is written, and an
  // existing output stays as it was.
  std::ofstream(folder / "p.csv") << "keep me\n";
  r = RunCli("predict --road '" + kDefaultRoad + "' --s0 2000 --v0 20 --pmax 1e4 --out '" +
             (folder / "p.csv").string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOnlyErrorLine(r, "below the floor 1 m/s");
  EXPECT_EQ(ReadWholeFile(folder / "p.csv"), "keep me\n");
  // An output folder that does not exist.
  r = RunCli("predict --road '" + kDefaultRoad + "' --v0 20 --out '" +
             (folder / "missing" / "p.csv").string() + "'");
  EXPECT_EQ(r.code, 1);
  ExpectOnlyErrorLine(r, "does not exist");
}

}  // namespace
}  // namespace longhaul
