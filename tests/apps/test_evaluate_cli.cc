// `longhaul predict --driver 3`, driver files, `evaluate`, `fit-predictor` and `vecto-log` as a
// user meets them: the rows the library computes, a driver file read back with explicit options
// overriding it, the summary's keys, and one error line with nothing written for bad input (a log
// without p, a road that does not cover the log, an unknown key or a non-finite value in a driver
// file).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/powertrain_file.h"
#include "formats/road.h"
#include "prediction/driver3_integrator.h"
#include "prediction/road_plan.h"
#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::Q;
using testing::RunCli;

const std::string kSource = LONGHAUL_SOURCE_DIR;
const std::string kTruck = kSource + "/data/trucks/vecto-40t-reference.json";
const std::string kRoad = kSource + "/data/roads/default.csv";

fs::path Scratch(const std::string& name) { return testing::Scratch("evaluate_" + name); }

void Write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

// A flat 5 km road and a steady 20 m/s drive on it, logged every second (t, s, v, p).
void WriteDrive(const fs::path& folder, bool with_p, double road_end = 5000.0) {
  Write(folder / "road.csv", "s,vlim,alt\n0,20,0\n" + std::to_string(road_end) + ",20,0\n");
  std::string log = with_p ? "t,s,v,p\n" : "t,s,v\n";
  for (int k = 0; k <= 240; ++k) {
    log +=
        std::to_string(k) + "," + std::to_string(20.0 * k) + ",20" + (with_p ? ",60000\n" : "\n");
  }
  Write(folder / "log.csv", log);
}

TEST(Driver3Cli, PredictWritesTheLibrarysRows) {
  const fs::path folder = Scratch("predict3");
  const CliResult r = RunCli("predict --road " + Q(kRoad) + " --truck " + Q(kTruck) +
                             " --s0 10000 --v0 20 --p0 60000 --horizon 3000 --driver 3 --gear 12"
                             " --out " +
                             Q(folder / "p.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const testing::Table table = testing::ReadTable(folder / "p.csv");
  ASSERT_EQ(table.names,
            (std::vector<std::string>{"s", "t", "v", "tau", "p", "I", "gear", "brake_power"}));
  // The library's prediction from the same inputs.
  const PlantTruck truck = ReadPlantTruck(kTruck);
  prediction::Driver3Loop loop;
  loop.truck = truck.truck.params;
  loop.has_powertrain = true;
  loop.powertrain = truck.powertrain.params;
  loop.shift = ShiftRulesOf(truck.powertrain.shift);
  const prediction::RoadPlan plan = prediction::MakeRoadPlan(ReadRoad(kRoad), {10000, 3000, 1});
  prediction::InitialState start;
  start.v = 20;
  start.I = prediction::Driver3IntegratorFromPower(loop.driver, 60000, plan.vlim[0] - 20);
  prediction::Prediction out;
  prediction::Driver3Trace trace;
  ASSERT_TRUE(
      prediction::Driver3Integrator({1.0, 12}).Predict(plan, loop, start, &out, &trace).ok());
  ASSERT_EQ(table.rows(), out.rows());
  for (std::size_t i = 0; i < out.rows(); ++i) {
    ASSERT_EQ(table.Column("v")[i], out.v[i]) << i;  // %.17g reads back exactly
    ASSERT_EQ(table.Column("p")[i], out.p[i]) << i;
    ASSERT_EQ(table.Column("gear")[i], trace.gear[i]) << i;
  }
}

// A driver file gives the parameters; an explicit option overrides its key.
TEST(Driver3Cli, DriverFileAndOverride) {
  const fs::path folder = Scratch("file");
  Write(folder / "d.json", "{\"driver\": 3, \"Kp\": 400000, \"overspeed\": 0.5}\n");
  const std::string base = "predict --road " + Q(kRoad) + " --truck " + Q(kTruck) +
                           " --s0 10000 --v0 20 --p0 60000 --horizon 2000 ";
  ASSERT_EQ(
      RunCli(base + "--driver-file " + Q(folder / "d.json") + " --out " + Q(folder / "a.csv")).code,
      0);
  ASSERT_EQ(
      RunCli(base + "--driver 3 --Kp 400000 --overspeed 0.5 --out " + Q(folder / "b.csv")).code, 0);
  ASSERT_EQ(RunCli(base + "--driver-file " + Q(folder / "d.json") + " --Kp 700000 --out " +
                   Q(folder / "c.csv"))
                .code,
            0);
  ASSERT_EQ(
      RunCli(base + "--driver 3 --Kp 700000 --overspeed 0.5 --out " + Q(folder / "e.csv")).code, 0);
  const auto v = [&](const char* name) { return testing::ReadTable(folder / name).Column("v"); };
  EXPECT_EQ(v("a.csv"), v("b.csv"));
  EXPECT_EQ(v("c.csv"), v("e.csv"));
  EXPECT_NE(v("a.csv"), v("c.csv"));
}

TEST(Driver3Cli, BadDriverFilesGetOneErrorLineAndNoOutput) {
  const fs::path folder = Scratch("bad_file");
  const std::string base = "predict --road " + Q(kRoad) + " --v0 20 --horizon 500 --out " +
                           Q(folder / "p.csv") + " --driver-file ";
  Write(folder / "unknown.json", "{\"driver\": 3,\n  \"Kpp\": 1}\n");
  CliResult r = RunCli(base + Q(folder / "unknown.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "unknown.json:2:3: unknown key 'Kpp'");
  Write(folder / "infinite.json", "{\"driver\": 3, \"Ki\": 1e999}\n");
  r = RunCli(base + Q(folder / "infinite.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "not finite");
  Write(folder / "range.json", "{\"driver\": 3, \"overspeed\": 50}\n");
  r = RunCli(base + Q(folder / "range.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "range.json:1:15: overspeed must be between 0 and 10 m/s");
  Write(folder / "other.json", "{\"driver\": 1, \"overspeed\": 1}\n");
  r = RunCli(base + Q(folder / "other.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "is a parameter of driver #3");
  EXPECT_FALSE(fs::exists(folder / "p.csv"));
}

TEST(EvaluateCli, WritesTheSummaryKeysAndTheStarts) {
  const fs::path folder = Scratch("keys");
  WriteDrive(folder, true);
  const CliResult r =
      RunCli("evaluate --data " + Q(folder / "log.csv") + " --road " + Q(folder / "road.csv") +
             " --truck " + Q(kTruck) + " --driver 3 --every 500 --horizon 1000 --summary " +
             Q(folder / "e.json") + " --out " + Q(folder / "starts.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json e = nlohmann::json::parse(ReadWholeFile(folder / "e.json"));
  for (const char* key : {"starts", "v_rmse", "tau_rmse", "tau100_rmse", "work_error_rms",
                          "yardsticks", "skipped_stop", "at"}) {
    EXPECT_TRUE(e.contains(key)) << key;
  }
  EXPECT_TRUE(e["yardsticks"].contains("v0") && e["yardsticks"].contains("vlim"));
  // Starts at 0, 500, ..., 3800 m: the log ends at 4800 m, so 8 starts of 1000 m.
  EXPECT_EQ(e["starts"], 8);
  EXPECT_EQ(testing::ReadTable(folder / "starts.csv").rows(), 8u);
  // A steady drive at the limit on the flat: the prediction holds it (to the PI's settling from
  // p0 = 60 kW to the steady power, a few cm/s).
  EXPECT_LT(e["v_rmse"].get<double>(), 0.1);
  EXPECT_EQ(e["yardsticks"]["v0"].get<double>(), 0.0);
}

TEST(EvaluateCli, WarnsThatANoisyLogsStartsCarryItsNoise) {
  const fs::path folder = Scratch("noisy");
  WriteDrive(folder, true);
  const std::string evaluate = "evaluate --data " + Q(folder / "log.csv") + " --road " +
                               Q(folder / "road.csv") + " --truck " + Q(kTruck) +
                               " --driver 3 --every 500 --horizon 1000 --summary " +
                               Q(folder / "e.json");
  CliResult r = RunCli(evaluate);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  // The same drive with ±0.5 m/s alternating on v: second differences of ±2 m/s, a white-noise
  // estimate of √(4/6) = 0.82 m/s.
  std::string log = "t,s,v,p\n";
  for (int k = 0; k <= 240; ++k) {
    log += std::to_string(k) + "," + std::to_string(20.0 * k) + "," +
           (k % 2 == 0 ? "20.5" : "19.5") + ",60000\n";
  }
  Write(folder / "log.csv", log);
  r = RunCli(evaluate);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("white noise of about 0.82 m/s"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--start-window 300"), std::string::npos) << r.err;
  r = RunCli(evaluate + " --start-window 300");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
}

TEST(EvaluateCli, ALogWithoutPowerIsRefused) {
  const fs::path folder = Scratch("no_p");
  WriteDrive(folder, false);
  const CliResult r =
      RunCli("evaluate --data " + Q(folder / "log.csv") + " --road " + Q(folder / "road.csv") +
             " --driver 1 --summary " + Q(folder / "e.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "column 'p' is missing");
  EXPECT_FALSE(fs::exists(folder / "e.json"));
}

TEST(EvaluateCli, ARoadThatDoesNotCoverTheLogIsRefused) {
  const fs::path folder = Scratch("short_road");
  WriteDrive(folder, true, 3000.0);
  for (const char* command : {"evaluate", "fit-predictor"}) {
    const CliResult r =
        RunCli(std::string(command) + " --data " + Q(folder / "log.csv") + " --road " +
               Q(folder / "road.csv") + " --driver 2 --summary " + Q(folder / "e.json"));
    EXPECT_EQ(r.code, 1) << command;
    testing::ExpectOneErrorLine(r, "the road covers 0 to 3000 m but the log");
    EXPECT_FALSE(fs::exists(folder / "e.json"));
  }
}

TEST(EvaluateCli, AMissingOutputFolderIsRefusedBeforeComputing) {
  const fs::path folder = Scratch("no_folder");
  WriteDrive(folder, true);
  const CliResult r =
      RunCli("evaluate --data " + Q(folder / "log.csv") + " --road " + Q(folder / "road.csv") +
             " --summary " + Q(folder / "missing" / "e.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "does not exist");
}

// fit-predictor writes a driver file that predict and evaluate read back.
TEST(FitPredictorCli, WritesADriverFileThatReadsBack) {
  const fs::path folder = Scratch("fit");
  WriteDrive(folder, true);
  const CliResult r = RunCli("fit-predictor --data " + Q(folder / "log.csv") + " --road " +
                             Q(folder / "road.csv") + " --truck " + Q(kTruck) +
                             " --driver 3 --every 1000 --horizon 1000 --max-evaluations 20"
                             " --summary " +
                             Q(folder / "d.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json d = nlohmann::json::parse(ReadWholeFile(folder / "d.json"));
  EXPECT_EQ(d["driver"], 3);
  EXPECT_TRUE(d.contains("fit") && d["fit"].contains("cost"));
  // A flat road at one limit holds no lower limit ahead: the preview's decelerations are held.
  EXPECT_EQ(d["fit"]["held"], nlohmann::json({"coast_deceleration", "brake_deceleration"}));
  EXPECT_EQ(d["fit"]["fitted"], nlohmann::json({"Kp", "Ki", "overspeed"}));
  const CliResult e =
      RunCli("evaluate --data " + Q(folder / "log.csv") + " --road " + Q(folder / "road.csv") +
             " --truck " + Q(kTruck) + " --driver-file " + Q(folder / "d.json") +
             " --every 1000 --horizon 1000 --summary " + Q(folder / "e.json"));
  ASSERT_EQ(e.code, 0) << e.err;
  const nlohmann::json j = nlohmann::json::parse(ReadWholeFile(folder / "e.json"));
  EXPECT_EQ(j["driver"], 3);
  // The fit's own training figure is what evaluate finds with its file on the same starts.
  EXPECT_DOUBLE_EQ(j["v_rmse"].get<double>(), d["fit"]["training"]["v_rmse"].get<double>());
}

// uncertainty --driver 3 runs the Monte Carlo of closed loop #3 (prediction/monte_carlo3.h, whose
// tests check the numbers); the first-order method refuses it (its gear is discrete), nothing
// written.
TEST(Driver3Cli, UncertaintyRunsTheMonteCarloAndRefusesFirstOrder) {
  const fs::path folder = Scratch("uncertainty3");
  const std::string base = "uncertainty --road " + Q(kRoad) + " --truck " + Q(kTruck) +
                           " --v0 20 --p0 80000 --horizon 500 --driver 3 --samples 64 --summary ";
  CliResult r = RunCli(base + Q(folder / "u.json") + " --out " + Q(folder / "u.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json u = nlohmann::json::parse(ReadWholeFile(folder / "u.json"));
  EXPECT_EQ(u["driver"], 3);
  EXPECT_EQ(u["samples"], 64);
  EXPECT_GT(u["final_v"]["std"].get<double>(), 0.0);
  EXPECT_EQ(testing::ReadTable(folder / "u.csv").rows(), 501u);
  r = RunCli(base + Q(folder / "l.json") + " --method linear");
  EXPECT_EQ(r.code, 2);
  testing::ExpectOneErrorLine(r, "does not apply to closed loop #3");
  EXPECT_FALSE(fs::exists(folder / "l.json"));
}

// A 14 km road with two climbs, two drops of the limit to 60 km/h and descents: the plant
// (noise off) drives it, fit-predictor fits closed loop #3 on the first half from poor
// parameters (K_p, K_i at 0.4× their defaults, δ = 0.5 m/s), and the fitted driver predicts the
// second half within the figures the reference plant itself reaches on VECTO's trace (issue 12:
// speed 0.20 m/s, 100 m torque means 438 Nm, positive work 1.2 %). The poor start misses them.
TEST(FitPredictorCli, RecoversParametersThatPredictThePlantsDrive) {
  const fs::path folder = Scratch("fit_plant");
  Write(folder / "road.csv",
        "s,vlim,alt\n0,22.5,0\n1500,22.5,0\n2500,22.5,35\n3200,16.7,35\n4000,22.5,35\n"
        "5000,22.5,0\n6500,22.5,0\n7500,22.5,40\n8300,16.7,40\n9200,22.5,40\n10200,22.5,5\n"
        "11500,22.5,5\n14000,22.5,0\n");
  const std::string road = " --road " + Q(folder / "road.csv") + " --truck " + Q(kTruck);
  CliResult r = RunCli("simulate" + road + " --noise none --initial-speed 22 --out " +
                       Q(folder / "plant.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string drive =
      " --data " + Q(folder / "plant.csv") + road + " --driver 3 --every 1000 --horizon 3000 ";
  const std::string poor = " --Kp 3e5 --Ki 1e5 --overspeed 0.5 ";
  r = RunCli("fit-predictor" + drive + poor + "--to-s 7000 --max-evaluations 80 --summary " +
             Q(folder / "d.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json d = nlohmann::json::parse(ReadWholeFile(folder / "d.json"));
  // The drops of the limit make the preview's decelerations identifiable: all five fitted.
  EXPECT_EQ(d["fit"]["fitted"].size(), 5u);
  const std::string second = " --from-s 7000 --to-s 13990 --summary ";
  r = RunCli("evaluate" + drive + "--driver-file " + Q(folder / "d.json") + second +
             Q(folder / "e.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json e = nlohmann::json::parse(ReadWholeFile(folder / "e.json"));
  EXPECT_EQ(e["starts"], 4);
  EXPECT_LE(e["v_rmse"].get<double>(), 0.20);
  EXPECT_LE(e["tau100_rmse"].get<double>(), 438.0);
  EXPECT_LE(e["work_error_rms"].get<double>(), 0.012);
  r = RunCli("evaluate" + drive + poor + second + Q(folder / "p.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json p = nlohmann::json::parse(ReadWholeFile(folder / "p.json"));
  EXPECT_GT(p["work_error_rms"].get<double>(), 0.012) << "the poor start should miss the figures";
}

// fit-predictor's bad input: one error line, no driver file written.
TEST(FitPredictorCli, BadInputGetsOneErrorLineAndWritesNothing) {
  const fs::path folder = Scratch("fit_bad");
  const fs::path out = folder / "d.json";
  const auto fit = [&](const std::string& log, const std::string& road, const std::string& extra) {
    return RunCli("fit-predictor --data " + Q(folder / log) + " --road " + Q(folder / road) +
                  " --truck " + Q(kTruck) + " --every 1000 --horizon 1000 --max-evaluations 5 " +
                  extra + " --summary " + Q(out));
  };
  WriteDrive(folder, false);
  CliResult r = fit("log.csv", "road.csv", "--driver 3");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "column 'p' is missing");
  WriteDrive(folder, true, 3000.0);
  r = fit("log.csv", "road.csv", "--driver 3");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "the road covers 0 to 3000 m");
  WriteDrive(folder, true);
  Write(folder / "unknown.json", "{\"driver\": 3,\n  \"Kpp\": 1}\n");
  r = fit("log.csv", "road.csv", "--driver-file " + Q(folder / "unknown.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "unknown.json:2:3: unknown key 'Kpp'");
  Write(folder / "infinite.json", "{\"driver\": 3, \"Ki\": 1e999}\n");
  r = fit("log.csv", "road.csv", "--driver-file " + Q(folder / "infinite.json"));
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "not finite");
  r = fit("log.csv", "road.csv", "--driver 3 --fit Kp,pmax");
  EXPECT_EQ(r.code, 2);
  testing::ExpectOneErrorLine(r, "driver #3 cannot fit 'pmax'");
  EXPECT_FALSE(fs::exists(out));
}

// Issue 22's bad input: a stop without a time, a stop inside the first metre of a horizon, a
// variable-step trace whose dt column disagrees with its times, a trace without Pwheel or dist:
// one error line, exit 1, nothing written.
TEST(StopsCli, BadStopsAndTracesGetOneErrorLineAndWriteNothing) {
  const fs::path folder = Scratch("stops_bad");
  const fs::path out = folder / "p.csv";
  // A CSV road with a limit of 0 at 1000 m and no stop column: a stop without a time.
  Write(folder / "no_time.csv", "s,vlim,alt\n0,20,0\n1000,0,0\n1100,20,0\n5000,20,0\n");
  const auto predict = [&](const std::string& road, const std::string& s0) {
    return RunCli("predict --road " + Q(folder / road) + " --truck " + Q(kTruck) + " --s0 " + s0 +
                  " --v0 20 --p0 60000 --horizon 2000 --driver 3 --out " + Q(out));
  };
  CliResult r = predict("no_time.csv", "0");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "is not positive at a point that is not a stop");
  Write(folder / "stop.csv", "s,vlim,alt,stop\n0,20,0,0\n1000,0,0,30\n1100,20,0,0\n5000,20,0,0\n");
  r = predict("stop.csv", "999.5");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "is inside the first metre of the horizon from s0 = 999.5 m");
  EXPECT_FALSE(fs::exists(out));
  // A start at the stop itself is a start at rest there; after it, the horizon goes on.
  r = RunCli("predict --road " + Q(folder / "stop.csv") + " --truck " + Q(kTruck) +
             " --s0 1000 --v0 0 --p0 0 --horizon 2000 --driver 3 --out " + Q(out));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(testing::ReadTable(out).rows(), 2001u);
  fs::remove(out);

  // VECTO 3.x traces.
  const std::string header = "time [s],dt [s],dist [m],v_act [km/h],v_targ,Gear [-],Pwheel [kW]\n";
  Write(folder / "good.vmod", header +
                                  "0.25,0.5,0,0,0,0,0\n1,1,1,3.6,45,4,20\n1.75,0.5,2,"
                                  "7.2,45,4,30\n");
  Write(folder / "bad_dt.vmod", header +
                                    "0.25,0.5,0,0,0,0,0\n1,1,1,3.6,45,4,20\n1.75,0.9,2,"
                                    "7.2,45,4,30\n");
  Write(folder / "no_power.vmod",
        "time [s],dt [s],dist [m],v_act [km/h],Gear [-]\n0.25,0.5,0,0,0\n");
  Write(folder / "no_dist.vmod",
        "time [s],dt [s],v_act [km/h],Gear [-],Pwheel [kW]\n0.25,0.5,0,0,0\n");
  const auto convert = [&](const std::string& trace) {
    return RunCli("vecto-log --trace " + Q(folder / trace) + " --truck " + Q(kTruck) + " --out " +
                  Q(out));
  };
  r = convert("bad_dt.vmod");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "bad_dt.vmod:4:1: time 1.75 s with dt 0.9 s starts its step at");
  r = convert("no_power.vmod");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "column 'Pwheel [kW]' is missing");
  r = convert("no_dist.vmod");
  EXPECT_EQ(r.code, 1);
  testing::ExpectOneErrorLine(r, "column 'dist [m]' is missing");
  EXPECT_FALSE(fs::exists(out));
  r = convert("good.vmod");
  ASSERT_EQ(r.code, 0) << r.err;
}

// vecto-log's resampling of a variable-step trace: rows every --dt from the first step's start,
// positions exact at every instant (the VECTO steps' ends, linear between: a constant mean speed
// per step), v and p the means over each row's centred step, tau = p r_wheel / v.
TEST(StopsCli, VectoLogResamplesVariableStepsExactly) {
  const fs::path folder = Scratch("resample");
  // Steps [0, 0.5], [0.5, 1.5], [1.5, 2] s at 0, 1 and 2 m/s (0, 1, 2 m travelled), powers 0, 20
  // and 30 kW.
  Write(folder / "t.vmod",
        "time [s],dt [s],dist [m],v_act [km/h],v_targ,Gear [-],Pwheel [kW]\n"
        "0.25,0.5,0,0,0,0,0\n1,1,1,3.6,45,4,20\n1.75,0.5,2,7.2,45,5,30\n");
  const CliResult r = RunCli("vecto-log --trace " + Q(folder / "t.vmod") + " --truck " + Q(kTruck) +
                             " --dt 0.5 --out " + Q(folder / "log.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const testing::Table log = testing::ReadTable(folder / "log.csv");
  ASSERT_EQ(log.rows(), 5u);  // t = 0, 0.5, 1, 1.5, 2
  // The positions of the piecewise-constant speeds: s(t) = 0, 0, 0.5, 1, 2 m. Exact to the
  // rounding of one interpolation (a few ulp of 2 m).
  const double expected_s[] = {0.0, 0.0, 0.5, 1.0, 2.0};
  // v over [t − 0.25, t + 0.25] ∩ [0, 2]: 0, 0.5, 1, 1.5, 2 m/s; p likewise: 0, 10, 20, 25, 30 kW.
  const double expected_v[] = {0.0, 0.5, 1.0, 1.5, 2.0};
  const double expected_p[] = {0.0, 10000.0, 20000.0, 25000.0, 30000.0};
  constexpr double kUlps = 1e-12;  // relative: a handful of roundings of numbers of order 1
  for (std::size_t j = 0; j < 5; ++j) {
    EXPECT_NEAR(log.Column("t")[j], 0.5 * j, kUlps) << j;
    EXPECT_NEAR(log.Column("s")[j], expected_s[j], kUlps) << j;
    EXPECT_NEAR(log.Column("v")[j], expected_v[j], kUlps) << j;
    EXPECT_NEAR(log.Column("p")[j], expected_p[j], 1e-12 * 30000.0) << j;
    const double tau = expected_v[j] > 0 ? expected_p[j] * 0.4882675 / expected_v[j] : 0.0;
    EXPECT_NEAR(log.Column("tau")[j], tau, 1e-9 * 1e4) << j;
  }
  EXPECT_NE(ReadWholeFile(folder / "log.csv").find("# sampling: v=step_mean, s=instant"),
            std::string::npos);
}

}  // namespace
}  // namespace longhaul
