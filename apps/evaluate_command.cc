// `longhaul evaluate`, `longhaul fit-predictor` and `longhaul vecto-log`: any closed loop
// against a measured drive (prediction/drive_evaluation.h), the output-error fit of its driver
// parameters, and VECTO's modal trace as a measurement log (formats/vecto_trace.h).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/plot.h"
#include "apps/prediction_options.h"
#include "apps/size_limits.h"
#include "formats/atomic_file.h"
#include "formats/driver_file.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "formats/truck_file.h"
#include "prediction/drive_evaluation.h"
#include "problems/vecto_comparison.h"

namespace longhaul::apps {
namespace {

namespace fs = std::filesystem;

// The most prediction steps one command may take (starts × horizon/ds, times the fit's
// evaluations): about a minute of the thesis form on this machine's core.
constexpr double kMaxSteps = 5e9;

struct DriveArguments {
  PredictionArguments driver;  // only the driver options and --truck are used
  std::string data;
  std::string road;
  std::string truck;
  double every = 1000.0;
  double horizon = 3000.0;
  double ds = 1.0;
  std::optional<double> from_s;
  std::optional<double> to_s;
  std::string summary;
  std::string out;
  std::string reference;  // evaluate: compare with this log instead of --data
  std::string traces;     // evaluate: one CSV per start into this folder
  bool plot = false;      // evaluate: figures of the worst, median and best starts (--traces)
  double start_window = 0.0;
  int max_evaluations = 600;
  std::vector<std::string> fit_keys;  // fit-predictor --fit
};

// The files a drive command reads (none may be one of its outputs).
std::vector<std::string> DriveInputs(const DriveArguments& a) {
  return {a.data, a.road, a.truck, a.reference, a.driver.driver_file};
}

void AddDriveOptions(CLI::App* command, DriveArguments* a) {
  command->add_option("--data", a->data, "the measured drive: a log with t, s, v, p (gear, vref)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--road", a->road, "road file: CSV s,vlim,alt, Road_Matrix or VECTO .vdri")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--truck", a->truck, "truck JSON (default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->add_option("--every", a->every, "distance between starts [m]")->capture_default_str();
  command->add_option("--horizon", a->horizon, "prediction horizon [m]")->capture_default_str();
  command->add_option("--ds", a->ds, "grid step [m]")->capture_default_str();
  command->add_option("--from-s", a->from_s, "first start position [m] (default: the log's)");
  command->add_option("--to-s", a->to_s,
                      "no horizon beyond this position [m] (default: the log's end)");
  command
      ->add_option("--start-window", a->start_window,
                   "start from the mean v and p over the past this many metres (a noisy log's "
                   "states; 0: the values at s0)")
      ->capture_default_str();
  AddDriverOptions(command, &a->driver);
}

struct DriveSetup {
  Road road;
  prediction::MeasuredDrive drive;
  std::optional<prediction::MeasuredDrive> reference;
  prediction::Predictor predictor;
  std::vector<double> starts;
};

DriveSetup SetUpDrive(const DriveArguments& a, const std::string& command, double evaluations) {
  for (const auto& [name, value] : {std::pair<const char*, double>{"--every", a.every},
                                    {"--horizon", a.horizon},
                                    {"--ds", a.ds}}) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      throw OptionError(std::string(name) + " " + FormatNumber(value) + " must be positive");
    }
  }
  if (a.ds > a.horizon) throw OptionError("--ds must not exceed --horizon");
  if (!(a.start_window >= 0.0 && a.start_window <= 10000.0)) {
    throw OptionError("--start-window must be between 0 and 10000 m");
  }
  if (a.from_s && !std::isfinite(*a.from_s)) throw OptionError("--from-s must be finite");
  if (a.to_s && !std::isfinite(*a.to_s)) throw OptionError("--to-s must be finite");
  const prediction::DriverFile file = ResolveDriver(a.driver);

  DriveSetup setup;
  const MeasurementLog log = ReadLog(a.data, {"t", "s", "v", "p"});
  setup.drive = prediction::MeasuredDrive::FromLog(log);
  // A noisy log's starts: one sample's speed carries the noise into every prediction.
  if (const double noise = prediction::WhiteNoiseDeviation(log.Column("v"));
      a.start_window == 0.0 && noise > prediction::kNoisySpeed) {
    Progress(command, "warning: the log's speed has white noise of about " +
                          FormatNumber(noise, 2) +
                          " m/s (from its second differences), and every prediction starts from "
                          "one sample's v and p; --start-window 300 starts from their mean over "
                          "the past 300 m");
  }
  if (!a.reference.empty()) {
    setup.reference =
        prediction::MeasuredDrive::FromLog(ReadLog(a.reference, {"t", "s", "v", "p"}));
  }
  setup.road = ReadRoad(a.road);
  const double from = a.from_s.value_or(setup.drive.start());
  const double to = a.to_s.value_or(setup.drive.end());
  if (!(to > from)) throw OptionError("--to-s must be above --from-s");
  // The road must cover the part of the log that is evaluated.
  const double log_from = std::max(from, setup.drive.start());
  const double log_to = std::min(to, setup.drive.end());
  if (setup.road.s.front() > log_from + 1e-6 || setup.road.s.back() < log_to - 1e-6) {
    throw InputError(setup.road.source, 0, 0,
                     "the road covers " + FormatNumber(setup.road.s.front()) + " to " +
                         FormatNumber(setup.road.s.back()) + " m but the log " + a.data +
                         " runs from " + FormatNumber(log_from) + " to " + FormatNumber(log_to) +
                         " m; give the road of the drive (or limit it with --from-s/--to-s)");
  }
  const TruckFile truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  prediction::Predictor& p = setup.predictor;
  p.driver = file.driver;
  p.ds = a.ds;
  p.start_window = a.start_window;
  p.loop.truck = truck.params;
  p.loop.model = file.driver == 1 ? models::DriverModel::kModel1 : models::DriverModel::kModel2;
  p.loop3 = MakeDriver3Loop(truck, file.three);
  p.Apply(file);
  std::string why;
  if (!p.loop.IsValid(&why)) throw OptionError(why);
  if (file.driver == 3 && !p.loop3.IsValid(&why)) throw OptionError(why);
  CheckStarts(log_to - log_from, a.every);
  setup.starts = prediction::StartPositions(setup.drive, from, to, a.every, a.horizon);
  if (setup.starts.empty()) {
    throw OptionError("no start: the log from " + FormatNumber(log_from) + " to " +
                      FormatNumber(log_to) + " m is shorter than the horizon " +
                      FormatNumber(a.horizon) + " m");
  }
  const double steps = static_cast<double>(setup.starts.size()) * (a.horizon / a.ds) * evaluations;
  if (steps > kMaxSteps) {
    throw OptionError(
        FormatNumber(setup.starts.size()) + " starts of " + FormatNumber(a.horizon / a.ds) +
        " steps" +
        (evaluations > 1 ? " times " + FormatNumber(evaluations) + " evaluations" : std::string()) +
        " is more than " + FormatNumber(kMaxSteps) +
        " prediction steps; raise --every or --ds, or shorten the range");
  }
  Progress(command, std::to_string(setup.starts.size()) + " starts every " + FormatNumber(a.every) +
                        " m from " + FormatNumber(setup.starts.front()) + " m, horizon " +
                        FormatNumber(a.horizon) + " m, closed loop #" + std::to_string(p.driver));
  return setup;
}

nlohmann::json FiguresJson(const prediction::HorizonFigures& f) {
  return {{"horizon", f.horizon},
          {"starts", f.starts},
          {"v_rmse", JsonNumber(f.v_rmse)},
          {"tau_rmse", JsonNumber(f.tau_rmse)},
          {"tau100_rmse", JsonNumber(f.tau100_rmse)},
          {"work_error_rms", JsonNumber(f.work_error_rms)},
          {"yardsticks", {{"v0", JsonNumber(f.v0_rmse)}, {"vlim", JsonNumber(f.vlim_rmse)}}}};
}

nlohmann::json EvaluationJson(const prediction::Evaluation& e) {
  nlohmann::json j = FiguresJson(e.overall);
  j["skipped_stop"] = e.skipped_stop;
  j["failed"] = e.failed;
  nlohmann::json at = nlohmann::json::array();
  for (const prediction::HorizonFigures& f : e.at) at.push_back(FiguresJson(f));
  j["at"] = at;
  const prediction::StopFigures& stops = e.at_stops;
  j["at_stops"] = {{"reach", prediction::kStopReach},
                   {"stops", stops.stops},
                   {"unmatched", stops.unmatched},
                   {"points", stops.points},
                   {"v_rmse", JsonNumber(stops.v_rmse)},
                   {"tau_rmse", JsonNumber(stops.tau_rmse)},
                   {"stop_time_rmse", JsonNumber(stops.stop_time_rmse)},
                   {"launch_time_rmse", JsonNumber(stops.launch_time_rmse)},
                   {"stop_time_mean", JsonNumber(stops.stop_time_mean)},
                   {"launch_time_mean", JsonNumber(stops.launch_time_mean)}};
  return j;
}

std::string Brief(const prediction::Evaluation& e) {
  const prediction::HorizonFigures& f = e.overall;
  return std::to_string(f.starts) + " starts (" + std::to_string(e.skipped_stop) +
         " skipped for a stop or the road's or log's end, " + std::to_string(e.failed) +
         " failed): v_rmse " + FormatNumber(f.v_rmse, 4) + " m/s, tau100_rmse " +
         FormatNumber(f.tau100_rmse, 4) + " Nm, work_error_rms " +
         FormatNumber(100.0 * f.work_error_rms, 3) + " %; yardsticks v0 " +
         FormatNumber(f.v0_rmse, 4) + ", vlim " + FormatNumber(f.vlim_rmse, 4) + " m/s" +
         (e.at_stops.stops + e.at_stops.unmatched > 0
              ? "; at " + std::to_string(e.at_stops.stops) + " stops (" +
                    std::to_string(e.at_stops.unmatched) + " not in the log): v_rmse " +
                    FormatNumber(e.at_stops.v_rmse, 4) + " m/s within " +
                    FormatNumber(prediction::kStopReach) + " m, stop time RMS " +
                    FormatNumber(e.at_stops.stop_time_rmse, 3) + " s, launch time RMS " +
                    FormatNumber(e.at_stops.launch_time_rmse, 3) + " s"
              : std::string());
}

void WriteStarts(const std::string& path, const prediction::Evaluation& e) {
  if (path.empty()) return;
  MeasurementLog table;
  std::vector<double> s0, v, tau, tau100, w_log, w_pred, shifts;
  for (const prediction::StartFigures& f : e.per_start) {
    s0.push_back(f.s0);
    v.push_back(f.v_rmse);
    tau.push_back(f.tau_rmse);
    tau100.push_back(f.tau100_rmse);
    w_log.push_back(f.work_log);
    w_pred.push_back(f.work_predicted);
    shifts.push_back(static_cast<double>(f.shifts));
  }
  table.AddColumn("s0", s0);
  table.AddColumn("v_rmse", v);
  table.AddColumn("tau_rmse", tau);
  table.AddColumn("tau100_rmse", tau100);
  table.AddColumn("work_log", w_log);
  table.AddColumn("work_predicted", w_pred);
  table.AddColumn("shifts", shifts);
  WriteLog(path, table,
           {"longhaul evaluate: one row per start; s0 [m], v_rmse [m/s], tau_rmse and "
            "tau100_rmse [Nm] over the horizon, positive wheel work of the log and the "
            "prediction [J], gear shifts predicted"});
}

// --plot needs --traces and gnuplot (checked before any computation).
void CheckTraceOptions(const DriveArguments& a) {
  if (a.plot && a.traces.empty()) throw OptionError("--plot draws into --traces DIR: give it");
  if (a.plot) RequireGnuplot();
}

// The file of the start at s0 in the traces folder (a name of digits only: no user text).
std::string TraceName(double s0) {
  return "start_" + FormatNumber(std::round(s0 * 1000.0) / 1000.0) + ".csv";
}

void WriteTraces(const fs::path& folder, const std::vector<prediction::StartTrace>& traces) {
  for (const prediction::StartTrace& x : traces) {
    MeasurementLog table;
    table.AddColumn("s", x.s);
    table.AddColumn("t", x.t);
    table.AddColumn("v", x.v);
    table.AddColumn("tau", x.tau);
    table.AddColumn("p", x.p);
    table.AddColumn("gear", x.gear);
    table.AddColumn("vlim", x.vlim);
    table.AddColumn("t_log", x.t_log);
    table.AddColumn("v_log", x.v_log);
    table.AddColumn("tau_log", x.tau_log);
    table.AddColumn("p_log", x.p_log);
    table.AddColumn("gear_log", x.gear_log);
    WriteLog(folder / TraceName(x.s0), table,
             {"longhaul evaluate: the prediction from s0 = " + FormatNumber(x.s0) +
                  " m and the log at its rows",
              "s [m]; predicted t [s] (from s0), v [m/s], tau [Nm], p [W], gear (#3; 0: clutch "
              "open or shifting), vlim [m/s] (the plan's set speed); the log's t_log [s] (from "
              "its time at s0), v_log, tau_log (p_log r_wheel / max(v_log, 1 m/s)), p_log, "
              "gear_log"});
  }
}

// Figures of the worst, median and best starts by their speed RMSE, in the demo's style.
void PlotStarts(const DriveArguments& a, const fs::path& folder, const prediction::Evaluation& e,
                const std::vector<prediction::StartTrace>& traces) {
  if (!a.plot || traces.empty()) return;
  std::vector<std::size_t> order(traces.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return e.per_start[x].v_rmse < e.per_start[y].v_rmse;
  });
  const std::pair<const char*, std::size_t> picks[] = {
      {"worst", order.back()}, {"median", order[order.size() / 2]}, {"best", order.front()}};
  for (const auto& [tag, k] : picks) {
    const prediction::StartFigures& f = e.per_start[k];
    const std::string csv = TraceName(traces[k].s0);
    const auto y = [](const std::string& column, const std::string& scale) {
      return "(column(\"" + column + "\")" + scale;
    };
    PlotFigure figure;
    figure.title = std::string("longhaul evaluate: the ") + tag +
                   " start, s0 = " + FormatNumber(f.s0) + " m (v RMSE " +
                   FormatNumber(f.v_rmse, 3) + " m/s, tau RMSE of 100 m means " +
                   FormatNumber(f.tau100_rmse, 4) + " Nm)";
    figure.xlabel = "distance s [km]";
    figure.panel_height = 230;
    const std::string c = "#d7301f", log = "#252525";
    figure.panels = {
        {"speed [km/h]",
         {SeriesAlongRoad(csv, y("vlim", "*3.6)"), "set speed", "lines dt 2", "#969696"),
          SeriesAlongRoad(csv, y("v_log", "*3.6)"), "drive (log)", "lines lw 3", log),
          SeriesAlongRoad(csv, y("v", "*3.6)"), "prediction", "lines lw 1.5", c)}},
        {"wheel torque [kNm]",
         {SeriesAlongRoad(csv, y("tau_log", "/1000)"), "drive (log)", "lines lw 3", log),
          SeriesAlongRoad(csv, y("tau", "/1000)"), "prediction", "lines lw 1", c)}},
        {"wheel power [kW]",
         {SeriesAlongRoad(csv, y("p_log", "/1000)"), "drive (log)", "lines lw 3", log),
          SeriesAlongRoad(csv, y("p", "/1000)"), "prediction", "lines lw 1", c)}},
        {"time from s0 [s]",
         {SeriesAlongRoad(csv, "t_log", "drive (log)", "lines lw 3", log),
          SeriesAlongRoad(csv, "t", "prediction", "lines lw 1.5", c)}},
        {"gear",
         {SeriesAlongRoad(csv, "gear_log", "drive (log)", "steps lw 3", log),
          SeriesAlongRoad(csv, "gear", "prediction (0: shift)", "steps lw 1", c)}},
    };
    RenderFigure(figure, folder / (std::string("fig_") + tag + ".png"));
  }
}

void RunEvaluate(const DriveArguments& a) {
  CheckOutputs({{"--summary", a.summary}, {"--out", a.out}}, DriveInputs(a));
  CheckTraceOptions(a);
  // --traces DIR: written into a staging folder, moved into DIR only when everything succeeded
  // (InputError now if DIR is a file or its parent folder is missing).
  std::optional<StagedFolder> staged;
  if (!a.traces.empty()) staged.emplace(a.traces);
  const DriveSetup setup = SetUpDrive(a, "evaluate", 1.0);
  std::vector<prediction::StartTrace> traces;
  const prediction::Evaluation e = prediction::EvaluatePredictor(
      setup.road, setup.predictor, setup.drive, setup.starts, a.horizon,
      setup.reference ? &*setup.reference : nullptr, a.traces.empty() ? nullptr : &traces);
  Progress("evaluate", Brief(e));
  if (!a.summary.empty()) {
    nlohmann::json j = EvaluationJson(e);
    j["driver"] = setup.predictor.driver;
    j["every"] = a.every;
    j["data"] = a.data;
    j["road"] = a.road;
    WriteFileAtomically(a.summary, [&](std::ostream& out) { out << j.dump(2) << "\n"; });
  }
  WriteStarts(a.out, e);
  if (staged) {
    WriteTraces(staged->path(), traces);
    PlotStarts(a, staged->path(), e, traces);
    staged->Commit();
  }
}

void RunFit(const DriveArguments& a) {
  CheckOutputs({{"--summary", a.summary}}, DriveInputs(a));
  if (a.max_evaluations < 1 || a.max_evaluations > 100000) {
    throw OptionError("--max-evaluations must be between 1 and 100000");
  }
  const DriveSetup setup = SetUpDrive(a, "fit-predictor", a.max_evaluations);
  const prediction::PredictorFit fit =
      prediction::FitPredictor(setup.road, setup.predictor, setup.drive, setup.starts, a.horizon,
                               a.max_evaluations, a.fit_keys);
  if (!fit.held.empty()) {
    std::string held;
    for (const std::string& key : fit.held) held += (held.empty() ? "" : ", ") + key;
    Progress("fit-predictor", "held " + held +
                                  ": the training drive holds no lower limit ahead to identify "
                                  "them (prediction/drive_evaluation.h, PreviewDrops)");
  }
  Progress("fit-predictor", std::to_string(fit.evaluations) + " evaluations, cost " +
                                FormatNumber(fit.cost, 5) + "; " + Brief(fit.training));
  prediction::DriverFile file = fit.predictor.AsDriverFile();
  file.description = "fitted by longhaul fit-predictor on " + a.data;
  nlohmann::json training = EvaluationJson(fit.training);
  file.fit = nlohmann::ordered_json{{"cost", fit.cost},
                                    {"evaluations", fit.evaluations},
                                    {"fitted", fit.keys},
                                    {"held", fit.held},
                                    {"data", a.data},
                                    {"road", a.road},
                                    {"from_s", setup.starts.front()},
                                    {"to_s", setup.starts.back() + a.horizon},
                                    {"every", a.every},
                                    {"horizon", a.horizon},
                                    {"training", nlohmann::ordered_json::parse(training.dump())}};
  if (!a.summary.empty()) {
    const std::string text = prediction::FormatDriverFile(file);
    WriteFileAtomically(a.summary, [&](std::ostream& out) { out << text; });
  }
}

struct VectoLogArguments {
  std::string trace;
  std::string out;
  bool noise = false;
  std::uint64_t seed = 1;
  double power_noise = 2000.0;
  std::optional<double> dt;  // the log's uniform step [s]
  std::string truck;         // r_wheel for tau
};

void RunVectoLog(const VectoLogArguments& a) {
  std::vector<std::string> inputs = {a.trace};
  if (!a.truck.empty()) inputs.push_back(a.truck);
  CheckOutputs({{"--out", a.out}}, inputs);
  if (!(a.power_noise >= 0.0 && a.power_noise <= 1e7)) {  // 10 MW: 30 times a truck's power
    throw OptionError("--power-noise " + FormatNumber(a.power_noise) +
                      " W must be from 0 to 1e7 W");
  }
  if (a.dt && !(*a.dt >= 0.01 && *a.dt <= 10.0)) {
    throw OptionError("--dt " + FormatNumber(*a.dt) + " s must be between 0.01 and 10 s");
  }
  const TruckFile truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  const double r = truck.params.r_wheel;
  const VectoTrace trace = ReadVectoTrace(a.trace);
  // VECTO 3.x's variable steps are resampled (--dt, default 1 s); a uniform 2.x trace keeps its
  // own steps unless --dt asks for the resampling.
  const bool resample = !trace.step.empty() || a.dt.has_value();
  MeasurementLog log;
  std::string how;
  if (resample) {
    const double dt = a.dt.value_or(1.0);
    log = ResampleVectoTrace(trace, dt, r);
    how = "resampled to a uniform " + FormatNumber(dt) +
          " s step (formats/vecto_trace.h, ResampleVectoTrace): t [s] from the first step's "
          "start, s [m] the position at t, v [m/s] and p [W] the means over [t - dt/2, t + dt/2], "
          "tau [Nm] = r_wheel * their wheel energy / distance";
  } else {
    log = VectoTraceToLog(trace);
    AddVectoTorque(r, &log);
    how =
        "VECTO's own uniform steps: t [s] (time less the first row's, the step's middle), s [m] "
        "(dist, at the step's end), v [m/s] (v_act), p [W] (Pwheel), tau [Nm] = p r_wheel / v";
  }
  std::string noise = "no noise";
  if (a.noise) {
    const LogSampling sampling = log.sampling();
    log = AddMeasurementNoise(log, NoiseDeviations{}, a.power_noise, a.seed);
    log.set_sampling(sampling);
    noise = "Table 6.3 noise on s, v, theta and " + FormatNumber(a.power_noise) + " W on p, seed " +
            std::to_string(a.seed);
  }
  RequireFiniteLog(log, "the noisy log overflowed (is --power-noise a power in W?)");
  WriteLog(a.out, log,
           {"longhaul vecto-log --trace " + a.trace + "; " + noise,
            "VECTO's trace, " + how +
                " (0 at rest), gear (Gear), vref [m/s] (v_targ), theta [rad] "
                "(atan(grad/100)); r_wheel = " +
                FormatNumber(r) + " m"});
}

}  // namespace

void AddEvaluateCommand(CLI::App& app) {
  auto a = std::make_shared<DriveArguments>();
  CLI::App* command = app.add_subcommand(
      "evaluate",
      "Predictions of closed loop #1, #2 or #3 from every start of a measured drive, against\n"
      "the drive at the same positions: speed and torque RMSE, 100 m torque means, positive\n"
      "wheel work, and the yardsticks v = v0 and v = vlim (prediction/drive_evaluation.h).");
  AddDriveOptions(command, a.get());
  command->add_option("--summary", a->summary, "JSON summary")->required();
  command->add_option("--out", a->out, "one CSV row per start");
  command
      ->add_option("--reference", a->reference,
                   "compare with this log (t, s, v, p) instead of --data, e.g. the noise-free "
                   "drive of a noisy log; the starts stay --data's")
      ->check(CLI::ExistingFile);
  command->add_option("--traces", a->traces,
                      "folder for one CSV per start: the prediction and the log at its rows (s, "
                      "t, v, tau, p, gear, vlim and their _log columns)");
  command->add_flag("--plot", a->plot,
                    "draw the worst, median and best starts (by v RMSE) into --traces as PNG "
                    "figures (gnuplot)");
  command->callback([a] { RunEvaluate(*a); });
}

void AddFitPredictorCommand(CLI::App& app) {
  auto a = std::make_shared<DriveArguments>();
  CLI::App* command = app.add_subcommand(
      "fit-predictor",
      "Output-error fit of the driver parameters of closed loop #1, #2 or #3 to a measured\n"
      "drive: the parameters whose predictions from the drive's own states match it best.\n"
      "Writes a driver file (read back by --driver-file).");
  AddDriveOptions(command, a.get());
  command->add_option("--summary", a->summary, "the driver file to write (JSON)")->required();
  command->add_option("--max-evaluations", a->max_evaluations, "cost evaluations at most")
      ->capture_default_str();
  command
      ->add_option("--fit", a->fit_keys,
                   "the driver-file keys to fit, comma-separated (default #1, #2: Kp,Ki,pmax; "
                   "#3: Kp,Ki,overspeed,coast_deceleration,brake_deceleration); the others are "
                   "held at their given values")
      ->delimiter(',');
  command->callback([a] { RunFit(*a); });
}

void AddVectoLogCommand(CLI::App& app) {
  auto a = std::make_shared<VectoLogArguments>();
  CLI::App* command = app.add_subcommand(
      "vecto-log",
      "VECTO's modal trace (.vmod, 2.x uniform or 3.x variable steps) as a measurement log on a\n"
      "uniform step: t, s, v, tau, p, gear, vref, theta, with its sampling line.");
  command->add_option("--trace", a->trace, "VECTO .vmod file")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--out", a->out, "the log to write (CSV)")->required();
  command->add_flag("--noise", a->noise,
                    "add Table 6.3 noise to s, v, theta and --power-noise to p (seeded)");
  command->add_option("--seed", a->seed, "seed of the noise")->capture_default_str();
  command->add_option("--power-noise", a->power_noise, "σ of the noise on p [W]")
      ->capture_default_str();
  command->add_option("--dt", a->dt,
                      "the log's uniform step [s] (default 1 s for VECTO 3.x's variable steps, "
                      "which are resampled; a uniform 2.x trace keeps its own step unless given)");
  command
      ->add_option("--truck", a->truck,
                   "truck JSON whose r_wheel (VECTO's r_dyn) gives tau = p r_wheel / v "
                   "(default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->callback([a] { RunVectoLog(*a); });
}

}  // namespace longhaul::apps
