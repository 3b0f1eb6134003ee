// The demo's drive-evaluation section (issue 12): closed loops #1, #2 and #3, each with its
// default parameters, predicting a measured drive from the drive's own states
// (prediction/drive_evaluation.h): the reference plant's drive on the default road and, where
// the VECTO data is present, VECTO 3.0.1's reference-loading trace on its Long Haul cycle. A table
// of the figures (speed RMSE, torque RMSE of 100 m means, positive wheel work error, the
// yardsticks) and, per drive, a figure in the style of the thesis's Fig. 6.20: speed, torque,
// power and gear along one prediction of a few km through a lower limit and the acceleration
// after it, where the coasting before the limit and the shifts' traction dips show.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "apps/prediction_options.h"
#include "formats/measurement_log.h"
#include "formats/powertrain_file.h"
#include "formats/road.h"
#include "formats/truck_file.h"
#include "formats/vecto_trace.h"
#include "prediction/drive_evaluation.h"
#include "prediction/driver3_integrator.h"
#include "prediction/road_plan.h"
#include "problems/default_road.h"
#include "problems/plant.h"

namespace longhaul::apps {
namespace {

namespace fs = std::filesystem;

constexpr double kEvery = 1000.0;    // [m] between starts
constexpr double kHorizon = 3000.0;  // [m] each prediction
constexpr double kStretch = 5000.0;  // [m] the figure's one prediction
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();  // not predicted

const fs::path kDataFolder = LONGHAUL_DATA_DIR;

// A measured drive with its road and truck, where it is evaluated and where the figure is.
struct Drive {
  std::string name;  // in the table
  std::string tag;   // in file names
  std::string what;  // a sentence for the report
  Road road;
  TruckFile truck;
  prediction::MeasuredDrive drive;
  double from = 0.0, to = 0.0;  // the evaluated range [m]
  double stretch_s0 = 0.0;      // the figure's start [m]
};

// Closed loop `driver` of `truck` with the default parameters (models::DriverParams and
// models::Driver3Params as declared), ds = 1 m, thesis form.
prediction::Predictor DefaultPredictor(int driver, const TruckFile& truck) {
  prediction::Predictor p;
  p.driver = driver;
  p.ds = 1.0;
  p.loop.truck = truck.params;
  p.loop.model = driver == 1 ? models::DriverModel::kModel1 : models::DriverModel::kModel2;
  p.loop3 = MakeDriver3Loop(truck, models::Driver3Params{});
  return p;
}

std::string Percent(double fraction) { return FormatNumber(100.0 * fraction, 3) + " %"; }

struct Result {
  prediction::Evaluation evaluation[3];  // #1, #2, #3
  std::size_t shifts_predicted = 0;      // #3 on the figure's stretch
  std::size_t shifts_logged = 0;         // the log's gear changes on it
};

// One prediction per driver over the stretch, with the log at the same points, into `csv`.
Result Stretch(const Drive& d, const prediction::Predictor (&predictors)[3], const fs::path& csv) {
  Result result;
  prediction::RoadPlan plan;
  if (prediction::BuildRoadPlan(d.road, {d.stretch_s0, kStretch, 1.0}, &plan) !=
      prediction::RoadPlanStatus::kOk) {
    throw std::runtime_error("demo: no road plan for the stretch from " +
                             FormatNumber(d.stretch_s0) + " m");
  }
  prediction::Driver3Integrator integrator({predictors[2].speed_floor, 0});
  prediction::Prediction out[3];
  prediction::Driver3Trace trace;
  for (int k = 0; k < 3; ++k) {
    prediction::PredictFromDrive(plan, predictors[k], d.drive, &integrator, &out[k],
                                 k == 2 ? &trace : nullptr);
  }
  result.shifts_predicted = trace.shifts;
  const double r = d.truck.params.r_wheel;
  MeasurementLog table;
  std::vector<double> s, vlim, v_log, tau_log, p_log, gear_log, gear3;
  std::vector<double> v[3], tau[3], p[3];
  double last_gear = 0.0;
  for (std::size_t i = 0; i < plan.s.size(); ++i) {
    const double si = plan.s[i];
    s.push_back(si);
    vlim.push_back(plan.vlim[i]);
    v_log.push_back(d.drive.SpeedAt(si));
    p_log.push_back(d.drive.PowerAt(si));
    tau_log.push_back(p_log.back() * r / v_log.back());  // τ = p r_wheel / v, as evaluated
    gear_log.push_back(d.drive.GearAt(si));
    // A shift: a gear engaged that differs from the last one engaged (0: clutch open).
    if (gear_log.back() > 0) {
      if (last_gear > 0 && gear_log.back() != last_gear) ++result.shifts_logged;
      last_gear = gear_log.back();
    }
    for (int k = 0; k < 3; ++k) {
      const bool in = i < out[k].rows();  // a failed prediction stops early
      v[k].push_back(in ? out[k].v[i] : kNaN);
      tau[k].push_back(in ? out[k].tau[i] : kNaN);
      p[k].push_back(in ? out[k].p[i] : kNaN);
    }
    gear3.push_back(trace.gear.empty() ? 0.0 : trace.gear[std::min(i, trace.gear.size() - 1)]);
  }
  table.AddColumn("s", s);
  table.AddColumn("vlim", vlim);
  table.AddColumn("v_log", v_log);
  table.AddColumn("tau_log", tau_log);
  table.AddColumn("p_log", p_log);
  table.AddColumn("gear_log", gear_log);
  for (int k = 0; k < 3; ++k) {
    const std::string n = std::to_string(k + 1);
    table.AddColumn("v" + n, v[k]);
    table.AddColumn("tau" + n, tau[k]);
    table.AddColumn("p" + n, p[k]);
  }
  table.AddColumn("gear3", gear3);
  WriteLog(csv, table,
           {"longhaul demo: one " + FormatNumber(kStretch) +
            " m prediction of closed loops #1, #2, "
            "#3 (defaults) from " +
            d.name + " at s0 = " + FormatNumber(d.stretch_s0) +
            " m; s [m], v [m/s], tau [Nm], p [W]; gear3 0: traction interrupted"});
  return result;
}

PlotFigure StretchFigure(const std::string& title, const std::string& csv) {
  const std::string kmh = "*3.6)";
  const auto y = [](const std::string& column, const std::string& scale) {
    return "(column(\"" + column + "\")" + scale;
  };
  const std::string c1 = "#74c476", c2 = "#9e9ac8", c3 = "#d7301f", log = "#252525";
  PlotFigure figure;
  figure.title = title;
  figure.xlabel = "distance s [km]";
  figure.panel_height = 230;
  figure.panels = {
      {"speed [km/h]",
       {SeriesAlongRoad(csv, y("vlim", kmh), "limit", "lines dt 2", "#969696"),
        SeriesAlongRoad(csv, y("v_log", kmh), "drive (log)", "lines lw 3", log),
        SeriesAlongRoad(csv, y("v1", kmh), "#1", "lines lw 1.5", c1),
        SeriesAlongRoad(csv, y("v2", kmh), "#2", "lines lw 1.5", c2),
        SeriesAlongRoad(csv, y("v3", kmh), "#3", "lines lw 1.5", c3)}},
      {"wheel torque [kNm]",
       {SeriesAlongRoad(csv, y("tau_log", "/1000)"), "drive (log)", "lines lw 3", log),
        SeriesAlongRoad(csv, y("tau1", "/1000)"), "#1", "lines lw 1", c1),
        SeriesAlongRoad(csv, y("tau2", "/1000)"), "#2", "lines lw 1", c2),
        SeriesAlongRoad(csv, y("tau3", "/1000)"), "#3", "lines lw 1", c3)}},
      {"wheel power [kW]",
       {SeriesAlongRoad(csv, y("p_log", "/1000)"), "drive (log)", "lines lw 3", log),
        SeriesAlongRoad(csv, y("p1", "/1000)"), "#1", "lines lw 1", c1),
        SeriesAlongRoad(csv, y("p2", "/1000)"), "#2", "lines lw 1", c2),
        SeriesAlongRoad(csv, y("p3", "/1000)"), "#3", "lines lw 1", c3)}},
      {"gear",
       {SeriesAlongRoad(csv, "gear_log", "drive (log)", "steps lw 3", log),
        SeriesAlongRoad(csv, "gear3", "#3 (0: shift)", "steps lw 1", c3)}},
  };
  return figure;
}

void TableRows(std::ostringstream& md, const Drive& d, const Result& r) {
  const char* names[] = {"#1", "#2", "#3"};
  for (int k = 0; k < 3; ++k) {
    const prediction::Evaluation& e = r.evaluation[k];
    const prediction::HorizonFigures& f = e.overall;
    md << "| " << d.name << " | " << names[k] << " defaults | " << f.starts << " ("
       << e.skipped_stop << ", " << e.failed << ") | " << FormatNumber(f.v_rmse, 3) << " | "
       << FormatNumber(f.tau100_rmse, 4) << " | " << Percent(f.work_error_rms) << " |\n";
  }
  const prediction::HorizonFigures& f = r.evaluation[2].overall;
  md << "| " << d.name << " | yardstick v = v0 | " << f.starts << " | "
     << FormatNumber(f.v0_rmse, 3) << " | | |\n"
     << "| " << d.name << " | yardstick v = vlim | " << f.starts << " | "
     << FormatNumber(f.vlim_rmse, 3) << " | | |\n";
}

// Which of the targets (speed ≤ 0.25 m/s, 100 m torque ≤ 550 Nm, work ≤ 2.5 %) #3 meets.
std::string Targets(const prediction::HorizonFigures& f) {
  const auto mark = [](bool met) { return met ? "met" : "missed"; };
  return std::string("speed ") + mark(f.v_rmse <= 0.25) + ", torque " +
         mark(f.tau100_rmse <= 550.0) + ", work " + mark(f.work_error_rms <= 0.025);
}

Result Run(const Drive& d, const DemoContext& context) {
  Progress("demo", "drive evaluation: closed loops #1, #2, #3 on " + d.name);
  const prediction::Predictor predictors[3] = {
      DefaultPredictor(1, d.truck), DefaultPredictor(2, d.truck), DefaultPredictor(3, d.truck)};
  const std::vector<double> starts =
      prediction::StartPositions(d.drive, d.from, d.to, kEvery, kHorizon);
  Result result = Stretch(d, predictors, context.out / ("drivers_" + d.tag + ".csv"));
  for (int k = 0; k < 3; ++k) {
    result.evaluation[k] =
        prediction::EvaluatePredictor(d.road, predictors[k], d.drive, starts, kHorizon);
  }
  return result;
}

std::string Describe(const Drive& d, const Result& r) {
  const prediction::HorizonFigures& f1 = r.evaluation[0].overall;
  const prediction::HorizonFigures& f3 = r.evaluation[2].overall;
  std::ostringstream md;
  md << "On " << d.name << ", #3's speed RMSE is " << FormatNumber(f3.v_rmse, 3) << " m/s against "
     << FormatNumber(f1.v_rmse, 3) << " m/s of #1 and " << FormatNumber(f3.vlim_rmse, 3)
     << " m/s of the vlim yardstick; its 100 m torque RMSE " << FormatNumber(f3.tau100_rmse, 4)
     << " Nm (#1: " << FormatNumber(f1.tau100_rmse, 4) << " Nm), its work error "
     << Percent(f3.work_error_rms) << " (#1: " << Percent(f1.work_error_rms)
     << "). Against the issue's VECTO targets #3 with its defaults has: " << Targets(f3)
     << ". On the figure's stretch (" << FormatNumber(d.stretch_s0 / 1000.0, 4) << " – "
     << FormatNumber((d.stretch_s0 + kStretch) / 1000.0, 4) << " km) #3 predicts "
     << r.shifts_predicted << " shifts; the log has " << r.shifts_logged << " there.\n\n";
  return md.str();
}

}  // namespace

std::string DemoDriveEvaluation(const DemoContext& context) {
  std::vector<Drive> drives;
  {
    Progress("demo", "drive evaluation: the reference plant on the default road, noise off");
    Drive d;
    d.name = "the reference plant";
    d.tag = "plant";
    d.road = DefaultRoad();
    d.truck = context.truck;
    PlantOptions options;
    options.add_noise = false;
    const PlantResult plant = SimulatePlant(d.road, MakePlantTruck(context.truck), options);
    d.drive = prediction::MeasuredDrive::FromLog(plant.log);
    d.from = kDefaultRoadLength / 2;
    d.to = d.road.s.back();
    d.stretch_s0 = 39500.0;  // the 50 km/h limit at 41-42 km and the acceleration after it
    d.what = "the reference plant (the demo's truck, default powertrain, default road, noise off)";
    drives.push_back(std::move(d));
  }
  const fs::path vecto = DemoVectoFolder();
  const fs::path cycle = vecto / "v3.0.1/MissionCycles/Long_Haul.vdri";
  const fs::path vmod =
      vecto / "v3.0.1/reference_results/40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod";
  const fs::path truck_file = kDataFolder / "trucks/vecto-40t-reference.json";
  const bool have_vecto = fs::exists(cycle) && fs::exists(vmod) && fs::exists(truck_file);
  if (have_vecto) {
    Drive d;
    d.name = "VECTO's reference-loading trace";
    d.tag = "vecto";
    d.road = ReadRoad(cycle);
    d.truck = ReadTruck(truck_file);
    d.drive = prediction::MeasuredDrive::FromLog(VectoTraceToLog(ReadVectoTrace(vmod)));
    d.from = (d.drive.start() + d.drive.end()) / 2;
    d.to = std::min(d.drive.end(), d.road.s.back());
    d.stretch_s0 = 53500.0;  // the 75, 60 and 30 km/h limits at 54.9-55.4 km, back to 85 km/h
    d.what =
        "VECTO 3.0.1's 40 t truck, reference loading, on `Long_Haul.vdri` (`vecto-log`'s "
        "conversion of its .vmod), with `data/trucks/vecto-40t-reference.json`";
    drives.push_back(std::move(d));
  }

  std::vector<Result> results;
  for (const Drive& d : drives) results.push_back(Run(d, context));

  const models::DriverParams basic;
  const models::Driver3Params three;
  std::ostringstream md;
  md << "## Drivers #1, #2 and #3 on a measured drive (issue 12)\n\n"
     << "Each closed loop predicts the drive from the drive's own states (speed, power and, for "
        "#3, gear at the start), "
     << FormatNumber(kHorizon) << " m ahead every " << FormatNumber(kEvery)
     << " m over the second half of the drive, ds = 1 m, thesis form "
        "(`longhaul evaluate`, prediction/drive_evaluation.h). Every driver has its **default "
        "parameters**, not fitted (docs/results.md has the fitted ones): #1 and #2 K_p = "
     << FormatNumber(basic.Kp, 5) << " W s/m, K_i = " << FormatNumber(basic.Ki, 5)
     << " W/m/s, p_max = " << FormatNumber(basic.pmax / 1000.0, 4)
     << " kW (K_b = " << FormatNumber(basic.Kb)
     << " s for #2); #3 the same gains, the truck's powertrain and "
        "shift rules, overspeed δ = "
     << FormatNumber(three.overspeed * 3.6, 3) << " km/h, preview "
     << FormatNumber(three.preview_distance)
     << " m, a_coast = " << FormatNumber(three.coast_deceleration)
     << " m/s², a_brake = " << FormatNumber(three.brake_deceleration)
     << " m/s², a_acc = " << FormatNumber(three.acceleration_limit) << " m/s². The drives: ";
  for (std::size_t k = 0; k < drives.size(); ++k) {
    md << (k ? "; " : "") << drives[k].what << ", starts from " << FormatNumber(drives[k].from)
       << " m";
  }
  md << ".";
  if (!have_vecto) {
    md << " VECTO's trace is skipped: the VECTO data (" << vecto.string() << ") or "
       << truck_file.string() << " was not found; set LONGHAUL_VECTO_DIR to `shared/data/vecto`.";
  }
  md << "\n\n| drive | predictor | starts (skipped, failed) | speed RMSE [m/s] | torque RMSE, 100 "
        "m "
        "means [Nm] | positive wheel work, RMS error |\n"
     << "|---|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < drives.size(); ++k) TableRows(md, drives[k], results[k]);
  md << "\n";
  for (std::size_t k = 0; k < drives.size(); ++k) md << Describe(drives[k], results[k]);
  for (std::size_t k = 0; k < drives.size(); ++k) {
    const Drive& d = drives[k];
    const std::string figure = "fig_drivers_" + d.tag + ".png";
    Progress("demo", "drawing " + figure);
    RenderFigure(
        StretchFigure("One " + FormatNumber(kStretch / 1000.0) +
                          " km prediction of #1, #2, #3 (defaults) from " + d.name + " at " +
                          FormatNumber(d.stretch_s0 / 1000.0, 4) + " km (cf. Fig. 6.20)",
                      "drivers_" + d.tag + ".csv"),
        context.out / figure);
    md << "![drivers on " << d.name << "](" << figure << ")\n\n"
       << "Data: [`drivers_" << d.tag << ".csv`](drivers_" << d.tag
       << ".csv), figure script: `fig_drivers_" << d.tag
       << ".gp`. Drawn: the limit, the drive (the log) and the three predictions from the "
          "same start; #3's gear is 0 while the traction is interrupted.\n\n";
  }
  return md.str();
}

}  // namespace longhaul::apps
