// Issue 25: the README's promises under abuse, as a hostile or careless user meets them. Each
// case failed before its fix: text reaching gnuplot ran commands, outputs were checked after the
// computation or left half-written, sizes went unchecked, wrong answers exited 0, bad usage was
// accepted.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "tests/support/cli_testing.h"
#include "tests/support/gnuplot_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::ExpectOneErrorLine;
using testing::Q;
using testing::RunCli;

const std::string kSource = LONGHAUL_SOURCE_DIR;
const std::string kRoad = kSource + "/data/roads/default.csv";

fs::path Scratch(const std::string& name) { return testing::Scratch("abuse_" + name); }

void Write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

// The files a folder holds (names), for "nothing was written".
std::vector<std::string> Listing(const fs::path& folder) {
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// A 60 s rich log in `folder`/rich.csv.
fs::path RichLog(const fs::path& folder) {
  const fs::path log = folder / "rich.csv";
  const CliResult r = RunCli("construct --kind rich --duration 60 --seed 3 --out " + Q(log));
  EXPECT_EQ(r.code, 0) << r.err;
  return log;
}

// --- Security: no text reaches gnuplot or a shell unescaped. ---------------------------------

// A study whose estimator names carry a backquoted command, $(...), quotes and a line break: the
// figures are drawn (the names are in their legends) and no command runs.
TEST(AbuseGnuplot, StudyEstimatorNamesRunNothing) {
  const fs::path folder = Scratch("study_names");
  const fs::path marker = folder / "pwned";
  const std::string touch = "touch " + marker.string();
  const std::vector<std::string> names = {"ekf`" + touch + "`", "ukf$(" + touch + ")",
                                          "it's \"quoted\"", "two\nlines"};
  nlohmann::json spec = {
      {"estimate", {"C_roll"}},
      {"data", {{"constructed", {{"kind", "rich"}, {"duration", 30}, {"seeds", {1}}}}}},
      {"estimators", nlohmann::json::array()}};
  const char* methods[] = {"ekf", "ukf", "rls", "ekf"};
  for (std::size_t i = 0; i < names.size(); ++i) {
    spec["estimators"].push_back({{"name", names[i]}, {"method", methods[i]}});
  }
  Write(folder / "spec.json", spec.dump(2));
  const CliResult r =
      RunCli("study --threads 1 --spec " + Q(folder / "spec.json") + " --out " + Q(folder / "out"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(marker)) << "a name in the study spec ran a command through gnuplot";
  EXPECT_TRUE(fs::exists(folder / "out" / "fig_error.png")) << r.err;
  const std::string script = ReadWholeFile(folder / "out" / "fig_error.gp");
  EXPECT_TRUE(testing::OnlyInsideSingleQuotes(script)) << script;
}

// --- Outputs: checked first, written as one, none on failure. --------------------------------

TEST(AbuseOutputs, OutEqualToAnInputIsRefused) {
  const fs::path folder = Scratch("out_is_input");
  const fs::path log = RichLog(folder);
  const std::string before = ReadWholeFile(log);
  const std::vector<std::string> commands = {
      "mhe --data " + Q(log) + " --out " + Q(log),
      "mhe --data " + Q(log) + " --summary " + Q(log),
      "estimate --method ekf --data " + Q(log) + " --out " + Q(log),
      "predict --road " + Q(log) + " --v0 20 --out " + Q(log),
  };
  for (const std::string& command : commands) {
    const CliResult r = RunCli(command);
    EXPECT_EQ(r.code, 2) << command << "\n" << r.err;
    ExpectOneErrorLine(r, "is the input");
    EXPECT_EQ(ReadWholeFile(log), before) << command;
  }
  // The same file by another name (a link).
  fs::create_symlink(log, folder / "link.csv");
  const CliResult r = RunCli("mhe --data " + Q(log) + " --out " + Q(folder / "link.csv"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(ReadWholeFile(log), before);
}

TEST(AbuseOutputs, TwoOutputsOnOneFileAreRefused) {
  const fs::path folder = Scratch("two_outputs");
  const fs::path log = RichLog(folder);
  const CliResult r = RunCli("mhe --data " + Q(log) + " --out " + Q(folder / "x") + " --summary " +
                             Q(folder / "x"));
  EXPECT_EQ(r.code, 2) << r.err;
  ExpectOneErrorLine(r, "is also --out");
  EXPECT_FALSE(fs::exists(folder / "x"));
}

// `mhe --out est.csv --summary nodir/s.json` left est.csv behind (and computed first).
TEST(AbuseOutputs, AMissingFolderIsFoundBeforeTheWorkAndNothingIsLeft) {
  const fs::path folder = Scratch("missing_folder");
  const fs::path log = RichLog(folder);
  const std::string missing = Q(folder / "nodir" / "s.json");
  const std::vector<std::string> commands = {
      "mhe --data " + Q(log) + " --out " + Q(folder / "o1.csv") + " --summary " + missing,
      "estimate --method rls --data " + Q(log) + " --out " + Q(folder / "o2.csv") + " --summary " +
          missing,
      "simulate --road " + Q(kRoad) + " --out " + Q(folder / "o3.csv") + " --summary " + missing,
      "uncertainty --road " + Q(kRoad) + " --v0 20 --samples 10 --summary " +
          Q(folder / "o4.json") + " --out " + Q(folder / "o4.csv") + " --finals " + missing,
      "construct --duration 1 --out " + missing,
      "predict --road " + Q(kRoad) + " --v0 20 --out " + missing,
      "solve-window --data " + Q(log) + " --summary " + missing,
      "compare --data " + Q(log) + " --summary " + missing,
      "fit-driver --data " + Q(log) + " --summary " + missing,
  };
  const std::vector<std::string> before = Listing(folder);
  for (const std::string& command : commands) {
    const CliResult r = RunCli(command);
    EXPECT_EQ(r.code, 1) << command << "\n" << r.err;
    ExpectOneErrorLine(r, "does not exist");
    // Checked before the work: no progress line of the computation came first.
    EXPECT_EQ(r.err.find("windows"), std::string::npos) << command << "\n" << r.err;
    EXPECT_EQ(Listing(folder), before) << command;
  }
}

// A device is written in place, never replaced by a regular file.
TEST(AbuseOutputs, DevNullIsWrittenNotReplaced) {
  const fs::path folder = Scratch("dev_null");
  const CliResult r = RunCli("construct --duration 1 --out /dev/null");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  const CliResult s = RunCli("construct --duration 1 --out /dev/stdout");
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_NE(s.out.find("t,s,v,tau,theta"), std::string::npos) << s.out.substr(0, 200);
}

// A FIFO is written directly: a reader at its other end gets the log.
TEST(AbuseOutputs, AFifoIsWrittenDirectly) {
  const fs::path folder = Scratch("fifo");
  const fs::path fifo = folder / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const CliResult r = RunCli("construct --duration 1 --out " + Q(fifo) + " & cat " + Q(fifo) +
                             " > " + Q(folder / "read.csv") + "; wait");
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_NE(ReadWholeFile(folder / "read.csv").find("t,s,v,tau,theta"), std::string::npos);
}

// An --out symlink is written through: the link stays, its target gets the content.
TEST(AbuseOutputs, ASymlinkIsWrittenThrough) {
  const fs::path folder = Scratch("symlink");
  fs::create_directories(folder / "real");
  fs::create_symlink(folder / "real" / "target.csv", folder / "link.csv");
  const CliResult r = RunCli("construct --duration 1 --out " + Q(folder / "link.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(folder / "link.csv"));
  EXPECT_NE(ReadWholeFile(folder / "real" / "target.csv").find("t,s,v"), std::string::npos);
}

TEST(AbuseOutputs, DemoWithAnUnknownSectionLeavesNothing) {
  const fs::path folder = Scratch("demo_only");
  const CliResult r = RunCli("demo --only 'no such section' --out " + Q(folder / "demo"));
  EXPECT_EQ(r.code, 2) << r.err;
  ExpectOneErrorLine(r, "no section 'no such section'");
  EXPECT_TRUE(Listing(folder).empty());
}

TEST(AbuseOutputs, DemoWithoutGnuplotLeavesNothing) {
  const fs::path folder = Scratch("demo_no_gnuplot");
  // The last command of the line runs with a PATH without gnuplot (std::system's /bin/sh is
  // found without PATH).
  const CliResult r = RunCli("--help > /dev/null; PATH=/nonexistent '" + std::string(LONGHAUL_CLI) +
                             "' demo --only 'constructed data' --out " + Q(folder / "demo"));
  EXPECT_EQ(r.code, 1) << r.err;
  ExpectOneErrorLine(r, "gnuplot is not installed");
  EXPECT_TRUE(Listing(folder).empty());
}

// A section that fails half-way (here: its figures, gnuplot failing) leaves the folder as it was.
TEST(AbuseOutputs, AFailingDemoLeavesTheOutputFolderAsItWas) {
  const fs::path folder = Scratch("demo_failing");
  fs::create_directories(folder / "bin");
  Write(folder / "bin" / "gnuplot", "#!/bin/sh\nexit 3\n");
  fs::permissions(folder / "bin" / "gnuplot", fs::perms::owner_all);
  fs::create_directories(folder / "demo");
  Write(folder / "demo" / "mine.txt", "a user's file");
  const CliResult r = RunCli("--help > /dev/null; PATH=" + Q(folder / "bin") + ":/usr/bin:/bin '" +
                             std::string(LONGHAUL_CLI) + "' demo --only 'constructed data' --out " +
                             Q(folder / "demo"));
  EXPECT_EQ(r.code, 1) << r.err;
  ExpectOneErrorLine(r, "gnuplot failed");
  EXPECT_EQ(Listing(folder / "demo"), std::vector<std::string>{"mine.txt"});
  EXPECT_EQ(Listing(folder), (std::vector<std::string>{"bin", "demo"}));
}

// --- Sizes: checked against memory and time before anything is allocated. --------------------

// A flat 5 km road and a steady 20 m/s drive on it, logged every second (t, s, v, p).
void WriteDrive(const fs::path& folder) {
  Write(folder / "road.csv", "s,vlim,alt\n0,20,0\n5000,20,0\n");
  std::string log = "t,s,v,p\n";
  for (int k = 0; k <= 240; ++k) {
    log += std::to_string(k) + "," + std::to_string(20.0 * k) + ",20,60000\n";
  }
  Write(folder / "log.csv", log);
}

TEST(AbuseSizes, EveryOfANanometreIsRefusedBeforeTheStartsAreLaidOut) {
  const fs::path folder = Scratch("every");
  WriteDrive(folder);
  const std::string drive =
      " --data " + Q(folder / "log.csv") + " --road " + Q(folder / "road.csv");
  for (const std::string& command :
       {"evaluate" + drive + " --every 1e-9 --horizon 1000 --summary " + Q(folder / "e.json"),
        "fit-predictor" + drive + " --driver 1 --every 1e-9 --horizon 1000 --summary " +
            Q(folder / "d.json")}) {
    const CliResult r = RunCli(command);
    EXPECT_EQ(r.code, 2) << command << "\n" << r.err;
    ExpectOneErrorLine(r, "--every 1e-09 m over");
  }
  EXPECT_EQ(Listing(folder), (std::vector<std::string>{"log.csv", "road.csv"}));
}

TEST(AbuseSizes, RepeatIsBoundedByTime) {
  const fs::path folder = Scratch("repeat");
  const fs::path log = RichLog(folder);
  // Ipopt on a 600-stage window: tens of ms per solve, so 1e5 solves take an hour or more.
  const CliResult r =
      RunCli("solve-window --data " + Q(log) +
             " --solver ipopt --horizon 600 --repeat 100000 --summary " + Q(folder / "w.json"));
  EXPECT_EQ(r.code, 2) << r.err;
  ExpectOneErrorLine(r, "--repeat: 100000 repetitions of");
  EXPECT_FALSE(fs::exists(folder / "w.json"));
}

// --- Wrong answers are not reported as success. -----------------------------------------------

TEST(AbuseWrongAnswers, ConstructWithAnAbsurdMassFails) {
  const fs::path folder = Scratch("absurd_mass");
  Write(folder / "t.json", "{\"m\": 1e-9}");
  // (--kind poor holds the truck at its steady state, whatever its mass: a consistent log.)
  for (const char* kind : {"rich", "driver1", "driver2"}) {
    const CliResult r = RunCli("construct --kind " + std::string(kind) + " --duration 60 --truck " +
                               Q(folder / "t.json") + " --out " + Q(folder / "o.csv"));
    EXPECT_EQ(r.code, 1) << kind << "\n" << r.err;
    ExpectOneErrorLine(r, "nothing was written");
    EXPECT_FALSE(fs::exists(folder / "o.csv")) << kind;
  }
}

// A VECTO modal trace of four rows, with the columns vecto-log reads.
void WriteTrace(const fs::path& path) {
  Write(path,
        "time [s],dist [m],v_act [km/h],v_targ [km/h],grad [%],Gear [-],Pwheel [kW]\n"
        "0.5,0,72,72,0,12,50\n1.5,20,72,72,0,12,50\n2.5,40,72,72,0,12,50\n"
        "3.5,60,72,72,0,12,50\n");
}

TEST(AbuseWrongAnswers, VectoLogPowerNoiseOfAnOverflowIsRefused) {
  const fs::path folder = Scratch("power_noise");
  WriteTrace(folder / "t.vmod");
  ASSERT_EQ(
      RunCli("vecto-log --trace " + Q(folder / "t.vmod") + " --out " + Q(folder / "ok.csv")).code,
      0);
  const CliResult r = RunCli("vecto-log --trace " + Q(folder / "t.vmod") +
                             " --noise --power-noise 1e308 --out " + Q(folder / "o.csv"));
  EXPECT_EQ(r.code, 2) << r.err;
  ExpectOneErrorLine(r, "--power-noise 1e+308 W must be from 0 to 1e7 W");
  EXPECT_FALSE(fs::exists(folder / "o.csv"));
}

TEST(AbuseWrongAnswers, MheWhoseEveryStepFailedExitsOne) {
  const fs::path folder = Scratch("mhe_all_failed");
  std::string log = "t,s,v,tau,theta\n";
  for (int k = 0; k < 80; ++k) {
    log += std::to_string(k) + "e300," + std::to_string(20 * k) + ",20,1000,0\n";
  }
  Write(folder / "huge_dt.csv", log);
  const CliResult r = RunCli("mhe --data " + Q(folder / "huge_dt.csv") + " --horizon 20 --out " +
                             Q(folder / "e.csv") + " --summary " + Q(folder / "s.json"));
  EXPECT_EQ(r.code, 1) << r.err;
  ExpectOneErrorLine(r, "steps failed");
  EXPECT_FALSE(fs::exists(folder / "e.csv"));
  EXPECT_FALSE(fs::exists(folder / "s.json"));
}

TEST(AbuseWrongAnswers, DriverMheWithEveryWindowSkippedExitsOne) {
  const fs::path folder = Scratch("driver_mhe_skipped");
  ASSERT_EQ(RunCli("construct --kind driver2 --duration 30 --out " + Q(folder / "d2.csv")).code, 0);
  const CliResult r =
      RunCli("driver-mhe --data " + Q(folder / "d2.csv") +
             " --init Kp=6.8e5,Ki=2.3e5 --speed-floor 90 --summary " + Q(folder / "s.json"));
  EXPECT_EQ(r.code, 1) << r.err;
  ExpectOneErrorLine(r, "windows was skipped");
  EXPECT_FALSE(fs::exists(folder / "s.json"));
}

// Poor data (constant torque and slope at the steady speed) inform one combination of C_roll and
// CdAf: the estimate must say so, in the summary and in a warning. Rich data inform C_roll.
TEST(AbuseWrongAnswers, AnEstimateTheDataCannotSupportSaysSo) {
  const fs::path folder = Scratch("unsupported");
  ASSERT_EQ(RunCli("construct --kind poor --duration 120 --out " + Q(folder / "poor.csv")).code, 0);
  const std::string poor = " --estimate C_roll,CdAf --data " + Q(folder / "poor.csv");
  CliResult r = RunCli("mhe" + poor + " --summary " + Q(folder / "p.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: the data hardly inform the estimate"), std::string::npos) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(ReadWholeFile(folder / "p.json"));
  EXPECT_LT(summary["information_over_prior"]["min"].get<double>(), 2.0);
  r = RunCli("estimate --method ekf" + poor + " --summary " + Q(folder / "k.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("hardly inform"), std::string::npos) << r.err;
  const fs::path rich = RichLog(folder);
  // (60 s of rich data inform C_roll well, CdAf hardly: λ = 1.02 with both; 600 s give 9.8.)
  r = RunCli("mhe --estimate C_roll --data " + Q(rich) + " --summary " + Q(folder / "r.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("hardly inform"), std::string::npos) << r.err;
  EXPECT_GT(nlohmann::json::parse(ReadWholeFile(folder / "r.json"))["information_over_prior"]["min"]
                .get<double>(),
            2.0);
}

// --- Bad usage is refused (exit 2). -------------------------------------------------------------

TEST(AbuseUsage, SeedsOutsideTheirRangeAreRefused) {
  const fs::path folder = Scratch("seeds");
  WriteTrace(folder / "t.vmod");
  for (const char* seed : {"-1", "99999999999999999999", "1.5", "0x10"}) {
    for (const std::string& command :
         {"construct --duration 1 --out " + Q(folder / "o.csv"),
          "simulate --out " + Q(folder / "o.csv"),
          "vecto-log --trace " + Q(folder / "t.vmod") + " --noise --out " + Q(folder / "o.csv"),
          "uncertainty --road " + Q(kRoad) + " --v0 20 --summary " + Q(folder / "o.json"),
          "demo --out " + Q(folder / "demo")}) {
      const CliResult r = RunCli(command + " --seed " + seed);
      EXPECT_EQ(r.code, 2) << command << " --seed " << seed << "\n" << r.err;
      ExpectOneErrorLine(r, "--seed");
    }
  }
  EXPECT_EQ(Listing(folder), std::vector<std::string>{"t.vmod"});
  // The largest seed is still a seed.
  EXPECT_EQ(
      RunCli("construct --duration 1 --seed 18446744073709551615 --out " + Q(folder / "o.csv"))
          .code,
      0);
}

TEST(AbuseUsage, NotANumberIsRefusedEverywhere) {
  const fs::path folder = Scratch("nan");
  const fs::path log = RichLog(folder);
  ASSERT_EQ(RunCli("construct --kind driver1 --duration 30 --out " + Q(folder / "d1.csv")).code, 0);
  for (const std::string& command : {
           "construct --kind driver1 --speed-noise nan --out " + Q(folder / "o.csv"),
           "fit-driver --data " + Q(folder / "d1.csv") + " --speed-noise nan --huber none",
           "fit-driver --data " + Q(folder / "d1.csv") + " --from nan",
           "predict --road " + Q(kRoad) + " --v0 nan --out " + Q(folder / "o.csv"),
           "predict --road " + Q(kRoad) + " --v0 20 --horizon -inf --out " + Q(folder / "o.csv"),
           "simulate --dt nan --out " + Q(folder / "o.csv"),
       }) {
    const CliResult r = RunCli(command);
    EXPECT_EQ(r.code, 2) << command << "\n" << r.err;
    ExpectOneErrorLine(r, "is not a finite number");
  }
  EXPECT_FALSE(fs::exists(folder / "o.csv"));
}

TEST(AbuseUsage, FitDriverRangeOutsideTheLogIsRefused) {
  const fs::path folder = Scratch("fit_range");
  ASSERT_EQ(RunCli("construct --kind driver1 --duration 200 --out " + Q(folder / "d1.csv")).code,
            0);
  const std::string fit = "fit-driver --data " + Q(folder / "d1.csv");
  CliResult r = RunCli(fit + " --from 100 --to 50");
  EXPECT_EQ(r.code, 2) << r.err;
  ExpectOneErrorLine(r, "--from 100 s must be before --to 50 s");
  // A range beside the log (bad data for this log, as FitDriverCli's --from 500 --to 600): exit 1.
  r = RunCli(fit + " --from 1e9");
  EXPECT_EQ(r.code, 1) << r.err;
  ExpectOneErrorLine(r, "holds no sample of the log");
  r = RunCli(fit + " --to -5");
  EXPECT_EQ(r.code, 1) << r.err;
  ExpectOneErrorLine(r, "holds no sample of the log");
  // A range inside the log fits that range.
  r = RunCli(fit + " --from 50 --summary " + Q(folder / "f.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GE(nlohmann::json::parse(ReadWholeFile(folder / "f.json"))["from"].get<double>(), 50.0);
}

TEST(AbuseUsage, PredictStartSpeedIsSane) {
  const fs::path folder = Scratch("v0");
  const CliResult r =
      RunCli("predict --road " + Q(kRoad) + " --v0 1e6 --out " + Q(folder / "p.csv"));
  EXPECT_EQ(r.code, 2) << r.err;
  ExpectOneErrorLine(r, "--v0 1000000 m/s is beyond any road speed");
  EXPECT_FALSE(fs::exists(folder / "p.csv"));
}

// docs/cli.md: a horizon past the road's end is cut there. 1e12 m was refused as 1e12 steps.
TEST(AbuseUsage, AHorizonPastTheRoadsEndIsCutThenCounted) {
  const fs::path folder = Scratch("horizon");
  const CliResult r = RunCli("predict --road " + Q(kRoad) +
                             " --v0 20 --s0 60000 --horizon 1e12 --out " + Q(folder / "p.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("horizon cut at the road's end"), std::string::npos) << r.err;
  const testing::Table table = testing::ReadTable(folder / "p.csv");
  EXPECT_GT(table.rows(), 100u);
  EXPECT_LT(table.rows(), 10000u);
}

}  // namespace
}  // namespace longhaul
