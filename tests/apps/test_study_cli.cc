// `longhaul study`: the outputs, their independence of the thread count (and of MPI), external
// estimators, and specs with errors (one located error line, nothing written).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "formats/atomic_file.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::Q;
using testing::RunCli;
using testing::Scratch;

// runs.csv without its time columns (the last four), which are measured and differ run to run.
std::string WithoutTimes(const std::string& csv) {
  std::istringstream in(csv);
  std::ostringstream out;
  for (std::string line; std::getline(in, line);) {
    for (int i = 0; i < 4; ++i) line = line.substr(0, line.rfind(','));
    out << line << '\n';
  }
  return out.str();
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class StudyCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new fs::path(Scratch("study"));
    std::ofstream(*folder_ / "spec.json")
        << R"({
  "estimate": ["C_roll", "CdAf", "W"],
  "init": {"C_roll": 0.0072, "CdAf": 7.155, "W": 2.5},
  "data": {"constructed": {"kind": "rich", "duration": 40, "seeds": {"from": 1, "to": 3}}},
  "estimators": [
    {"name": "rti", "method": "mhe", "horizon": 30},
    {"name": "ekf", "method": "ekf"},
    {"name": "ukf", "method": "ukf", "alpha": 1.0},
    {"name": "rls", "method": "rls", "window": 20},
    {"name": "batch", "method": "batch"},
    {"name": "prior", "method": "command",
     "command": ["python3", ")" LONGHAUL_SOURCE_DIR
           R"(/docs/example_estimator.py", "{data}", "{out}", "{estimate}"]},
    {"name": "broken", "method": "command", "command": ["false"]}
  ]
})";
  }
  static void TearDownTestSuite() { delete folder_; }
  static fs::path* folder_;
};
fs::path* StudyCli::folder_ = nullptr;

TEST_F(StudyCli, WritesRunsSummaryAndReportTheSameForAnyThreadCount) {
  const fs::path one = *folder_ / "one", three = *folder_ / "three";
  CliResult r = RunCli("study --no-figures --spec " + Q(*folder_ / "spec.json") + " --out " +
                       Q(one) + " --threads 1");
  // "broken" has no successful run: everything is written, then one line and exit 1.
  ASSERT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("21/21"), std::string::npos) << r.err;  // progress on stderr
  EXPECT_NE(r.err.find("longhaul: error: study: no successful run of broken (3 runs, first error: "
                       "'false' exited with status 1"),
            std::string::npos)
      << r.err;
  r = RunCli("study --no-figures --spec " + Q(*folder_ / "spec.json") + " --out " + Q(three) +
             " --threads 3");
  ASSERT_EQ(r.code, 1) << r.err;
  const std::string runs = ReadWholeFile(one / "runs.csv");
  EXPECT_EQ(WithoutTimes(runs), WithoutTimes(ReadWholeFile(three / "runs.csv")));
  const std::vector<std::string> lines = Lines(runs);
  ASSERT_EQ(lines.size(), 1u + 3u * 7u);
  for (const char* column :
       {"estimator", "data", "status", "final_error_C_roll", "final_std_W", "rmse_last_third_CdAf",
        "nees_last_third", "coverage_2sigma", "step_time_median_us"}) {
    EXPECT_NE(lines[0].find(column), std::string::npos) << column;
  }
  // The failing command is a row with its status; every built-in run is ok.
  int errors = 0, ok = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].find(",broken,") != std::string::npos) {
      EXPECT_NE(lines[i].find(",error,"), std::string::npos) << lines[i];
      ++errors;
    } else if (lines[i].find(",ok,") != std::string::npos) {
      ++ok;
    }
  }
  EXPECT_EQ(errors, 3);
  EXPECT_EQ(ok, 18);
  const nlohmann::json summary = nlohmann::json::parse(ReadWholeFile(one / "summary.json"));
  const auto& ekf = summary["estimators"]["ekf"];
  EXPECT_EQ(ekf["ok_runs"], 3);
  EXPECT_TRUE(ekf["nees_band"]["low"].get<double>() < 3.0 &&
              ekf["nees_band"]["high"].get<double>() > 3.0);
  EXPECT_TRUE(ekf["final_error"]["CdAf"].contains("ci95"));
  // The external estimator reports the prior: its error is the prior's offset, exactly.
  EXPECT_NEAR(summary["estimators"]["prior"]["final_error"]["C_roll"]["mean"].get<double>(),
              0.2 * 4.8e-3, 1e-15);
  EXPECT_TRUE(fs::exists(one / "report.md"));
}

TEST_F(StudyCli, BadSpecsGetOneLocatedErrorAndWriteNothing) {
  const fs::path out = *folder_ / "never";
  auto run = [&](const std::string& text) {
    std::ofstream(*folder_ / "bad.json") << text;
    return RunCli("study --spec " + Q(*folder_ / "bad.json") + " --out " + Q(out));
  };
  const std::string data =
      R"("data": {"constructed": {"kind": "rich", "duration": 20, "seeds": [1]}})";
  CliResult r = run("{\"estimate\": [\"C_roll\"],\n  \"colour\": 1, " + data +
                    ", \"estimators\": [{\"name\": \"e\", \"method\": \"ekf\"}]}");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "bad.json:2:3: unknown key 'colour'");
  r = run("{\"estimate\": [\"C_roll\"], " + data +
          ",\n \"estimators\": [{\"name\": \"e\", \"method\": \"kalman\"}]}");
  ExpectOneErrorLine(r, ":2:");
  ExpectOneErrorLine(r, "unknown method 'kalman'");
  r = run(R"({"estimate": ["C_roll"], "data": {"constructed": {"seeds": []}},
    "estimators": [{"name": "e", "method": "ekf"}]})");
  ExpectOneErrorLine(r, "'seeds' is empty");
  std::ofstream(*folder_ / "notruth.csv") << "t,s,v,tau,theta\n0,0,20,1000,0\n0.1,2,20,1000,0\n";
  r = run(R"({"estimate": ["C_roll"], "data": {"logs": ["notruth.csv"]},
    "estimators": [{"name": "e", "method": "ekf"}]})");
  ExpectOneErrorLine(r, "no truth column s_true");
  r = run(R"({"estimate": ["C_roll"], "data": {"logs": ["missing.csv"]},
    "estimators": [{"name": "e", "method": "ekf"}]})");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "missing.csv");
  r = run(R"({"estimate": ["C_roll"], )" + data +
          R"(, "estimators": [{"name": "e", "method": "ekf", "window": 3}]})");
  ExpectOneErrorLine(r, "unknown key 'window' in estimator 'e' (ekf)");
  r = run(R"({"estimate": ["C_roll"], )" + data +
          R"(, "estimators": [{"name": "e", "method": "mhe", "arrival": "fixed",
          "random_walk": {"C_roll": 1e-5}}]})");
  ExpectOneErrorLine(r, "a random walk of the parameters needs the updated arrival");
  // The JSON readers' shared start (json_text::ParseJsonObject): a number beyond a double was an
  // unlocated nlohmann exception here.
  r = run("{\"estimate\": 1e999}");
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "bad.json:1:14: value is not finite (1e999 overflows a double)");
  r = run("{\"estimate\": }");
  ExpectOneErrorLine(r, "bad.json:1:14: malformed JSON");
  r = run("[1]");
  ExpectOneErrorLine(r, "bad.json:1:1: the study spec must be a JSON object ({...}), not array");
  EXPECT_FALSE(fs::exists(out));
  // A missing output folder is found before any run.
  r = RunCli("study --spec " + Q(*folder_ / "spec.json") + " --out " + Q(*folder_ / "no" / "dir"));
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r, "does not exist");
  EXPECT_EQ(r.err.find("runs ("), std::string::npos) << "runs started: " << r.err;
}

#if defined(LONGHAUL_MPIEXEC)
// The same study under `mpirun -n 2` (OpenMPI's switches for running as root in CI) gives the
// threaded runs.csv, times aside.
TEST_F(StudyCli, MpiRunEqualsTheThreadedRun) {
  const fs::path threaded = *folder_ / "threaded", mpi = *folder_ / "mpi";
  ASSERT_EQ(RunCli("study --no-figures --spec " + Q(*folder_ / "spec.json") + " --out " +
                   Q(threaded) + " --threads 2")
                .code,
            1);  // "broken" has no successful run (everything is written)
  // Under the sanitizers (make test-sanitize) the ranks' leak check is off: OpenMPI's components,
  // loaded at MPI_Init and unloaded at MPI_Finalize, keep allocations until exit by design, and
  // their stacks end in unloaded modules that no suppression can name. Every other check stays on,
  // and the threaded run of the same study (here and above) checks the project's own code for
  // leaks. A later ASAN_OPTIONS entry overrides an earlier one; without a sanitizer it is unused.
  const char* asan_options = std::getenv("ASAN_OPTIONS");
  const std::string command =
      std::string("ASAN_OPTIONS='") + (asan_options ? asan_options : "") + ":detect_leaks=0' " +
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 '" + LONGHAUL_MPIEXEC +
      "' --oversubscribe -n 2 '" + LONGHAUL_CLI + "' study --no-figures --spec " +
      Q(*folder_ / "spec.json") + " --out " + Q(mpi) + " > /dev/null 2> " + Q(*folder_ / "mpi.err");
  // Rank 0 exits 1 ("broken" has no successful run) after writing everything.
  ASSERT_NE(std::system(command.c_str()), 0) << ReadWholeFile(*folder_ / "mpi.err");
  EXPECT_NE(ReadWholeFile(*folder_ / "mpi.err").find("no successful run of broken"),
            std::string::npos);
  EXPECT_EQ(WithoutTimes(ReadWholeFile(mpi / "runs.csv")),
            WithoutTimes(ReadWholeFile(threaded / "runs.csv")));
  const nlohmann::json summary = nlohmann::json::parse(ReadWholeFile(mpi / "summary.json"));
  EXPECT_EQ(summary["mpi_ranks"], 2);
}
#endif

}  // namespace
}  // namespace longhaul
