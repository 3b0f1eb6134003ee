// The demo's prediction section (Chapter 5, Section 6.5): the reference plant drives the
// default road in cruise mode; predictions started from its state, with its true truck
// parameters and a driver #1 fitted to its drive, are compared with it at horizons of 1, 3, 10
// and 65 km; one 65 km prediction is drawn against the drive (speed, torque, power, like
// Fig. 6.20); and the sensitivity of Section 6.5.1 (K_p ×0.1 and ×10, K_i ×1e-4 and ×10,
// Figs. 6.20–6.24) with the Fig. 6.20 gains.
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "formats/measurement_log.h"
#include "formats/powertrain_file.h"
#include "prediction/drive_comparison.h"
#include "prediction/fast_integrator.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"
#include "problems/default_road.h"
#include "problems/plant.h"

namespace longhaul::apps {
namespace {

using prediction::ClosedLoop;
using prediction::DrivePrediction;
using prediction::IntegratorKind;
using prediction::ReferenceDrive;
using prediction::TrackingErrors;

constexpr double kWholeRoad = 65000.0;    // the thesis's horizon; the default road ends at 64 km
constexpr std::size_t kFigureEvery = 10;  // rows of the figures' files: every 10 m

// Writes a prediction and the drive at the same positions (every 10 m) for a figure.
void WriteComparison(const std::filesystem::path& path, const DrivePrediction& d,
                     const prediction::RoadPlan& plan, const std::string& comment) {
  std::vector<double> columns[8];
  const prediction::Prediction& p = d.predicted;
  for (std::size_t i = 0; i < p.rows(); i += kFigureEvery) {
    const double values[8] = {p.s[i],         p.v[i], d.drive_v[i], p.tau[i],
                              d.drive_tau[i], p.p[i], d.drive_p[i], plan.vlim[i]};
    for (int c = 0; c < 8; ++c) columns[c].push_back(values[c]);
  }
  const char* names[8] = {"s",         "v_pred", "v_plant", "tau_pred",
                          "tau_plant", "p_pred", "p_plant", "vlim"};
  MeasurementLog log;
  for (int c = 0; c < 8; ++c) log.AddColumn(names[c], std::move(columns[c]));
  WriteLog(path, log, {comment});
}

PlotFigure ComparisonFigure(const std::string& csv, const std::string& title) {
  PlotFigure figure;
  figure.title = title;
  figure.xlabel = "distance s [km]";
  figure.panel_height = 230;
  figure.panels = {
      {"speed [km/h]",
       {SeriesAlongRoad(csv, "(column(\"vlim\")*3.6)", "speed limit", "lines dt 2", "#636363"),
        SeriesAlongRoad(csv, "(column(\"v_plant\")*3.6)", "plant", "lines lw 2", "#9ecae1"),
        SeriesAlongRoad(csv, "(column(\"v_pred\")*3.6)", "predicted", "lines lw 1", "#08519c")}},
      {"wheel torque [kNm]",
       {SeriesAlongRoad(csv, "(column(\"tau_plant\")/1000)", "plant", "lines lw 2", "#fdae6b"),
        SeriesAlongRoad(csv, "(column(\"tau_pred\")/1000)", "predicted", "lines lw 1", "#a63603")}},
      {"wheel power [kW]",
       {SeriesAlongRoad(csv, "(column(\"p_plant\")/1000)", "plant", "lines lw 2", "#bcbddc"),
        SeriesAlongRoad(csv, "(column(\"p_pred\")/1000)", "predicted", "lines lw 1", "#54278f")}},
  };
  return figure;
}

std::string Number(double value, int digits = 4) { return FormatNumber(value, digits); }

std::vector<double> Starts(double horizon, double from, double to) {
  std::vector<double> starts;
  for (double s = from; s < to && s + horizon <= kDefaultRoadLength; s += 1000.0) {
    starts.push_back(s);
  }
  if (starts.empty()) starts.push_back(from);
  return starts;
}

// Σ|Δx| per km on a 10 m grid (the Euler recursion's chatter along the saturation, 1e-4 m/s,
// does not count).
double VariationPerKm(const std::vector<double>& x, const std::vector<double>& s) {
  double sum = 0.0;
  for (std::size_t i = kFigureEvery; i < x.size(); i += kFigureEvery) {
    sum += std::abs(x[i] - x[i - kFigureEvery]);
  }
  return sum / ((s.back() - s.front()) / 1000.0);
}

// Section 6.5.1: the Fig. 6.20 gains and four perturbations, predicting the whole road against
// the plant's drive; the report's Markdown (figures and data written into the demo's folder).
std::string SensitivitySection(const DemoContext& context, const Road& road, const ClosedLoop& loop,
                               const ReferenceDrive& drive,
                               const prediction::RoadPlan& whole_plan) {
  std::ostringstream md;
  struct Case {
    std::string name, figure, thesis;
    double kp, ki;
  };
  const std::vector<Case> cases = {
      {"Fig. 6.20 gains", "fig_sensitivity_nominal.png", "Fig. 6.20: good predictions", 1, 1},
      {"K_p ×0.1", "fig_sensitivity_kp_low.png", "Fig. 6.21: the predictions oscillate", 0.1, 1},
      {"K_p ×10", "fig_sensitivity_kp_high.png", "Fig. 6.22: speed fluctuates less", 10, 1},
      {"K_i ×1e-4", "fig_sensitivity_ki_low.png",
       "Fig. 6.23: a little more fluctuation, no significant impact", 1, 1e-4},
      {"K_i ×10", "fig_sensitivity_ki_high.png", "Fig. 6.24: speed fluctuates less, torque more", 1,
       10},
  };
  md << "### Sensitivity to the driver's gains (Section 6.5.1)\n\n"
     << "Predictions of the whole road from its start with the Fig. 6.20 gains (K_p = 7.5832e5, "
        "K_i = 2.6019e5, p_max = 350 kW) and with each perturbed, against the plant's drive. "
        "Fluctuation is the total variation per km of the predicted speed and torque on a 10 m "
        "grid. (The captions of Figs. 6.22 and 6.24 print K_p = 2.5832e6 and 2.5832e5; the text "
        "says ×10 and unchanged, which is what is used here.)\n\n"
     << "| gains | speed variation [m/s per km] | torque variation [Nm per km] | RMSE v [m/s] | "
        "RMSE τ [Nm] | thesis |\n|---|---|---|---|---|---|\n";
  for (const Case& c : cases) {
    ClosedLoop perturbed = loop;
    perturbed.driver.Kp *= c.kp;
    perturbed.driver.Ki *= c.ki;
    const DrivePrediction d = prediction::PredictAlongDrive(road, perturbed, drive, 0.0, kWholeRoad,
                                                            1.0, IntegratorKind::kThesis);
    const prediction::Prediction& p = d.predicted;
    double v2 = 0.0, tau2 = 0.0;
    for (std::size_t i = 0; i < p.rows(); ++i) {
      v2 += (p.v[i] - d.drive_v[i]) * (p.v[i] - d.drive_v[i]);
      tau2 += (p.tau[i] - d.drive_tau[i]) * (p.tau[i] - d.drive_tau[i]);
    }
    const double n = static_cast<double>(p.rows());
    md << "| " << c.name << " | " << Number(VariationPerKm(p.v, p.s), 3) << " | "
       << Number(VariationPerKm(p.tau, p.s), 4) << " | " << Number(std::sqrt(v2 / n), 3) << " | "
       << Number(std::sqrt(tau2 / n), 4) << " | " << c.thesis << " |\n";
    const std::string csv = c.figure.substr(0, c.figure.size() - 4) + ".csv";
    WriteComparison(context.out / csv, d, whole_plan,
                    "longhaul demo: Section 6.5.1, " + c.name + ", every 10 m");
    Progress("demo", "prediction: drawing " + c.figure);
    RenderFigure(ComparisonFigure(csv, "Prediction with " + c.name + " (cf. " +
                                           c.thesis.substr(0, c.thesis.find(':')) + ")"),
                 context.out / c.figure);
  }
  md << "\n";
  for (const Case& c : cases) md << "![" << c.name << "](" << c.figure << ")\n\n";
  return md.str();
}

}  // namespace

std::string DemoPrediction(const DemoContext& context) {
  const Road road = DefaultRoad();
  const PlantTruck truck = MakePlantTruck(context.truck);
  Progress("demo", "prediction: the plant drives the default road in cruise mode (no noise)");
  PlantOptions options;
  options.add_noise = false;
  options.initial_speed = road.vlim.front();
  const ReferenceDrive drive = ReferenceDrive::FromLog(SimulatePlant(road, truck, options).log);

  ClosedLoop loop;
  loop.truck = truck.truck.params;  // the plant's true truck parameters
  Progress("demo", "prediction: fitting driver #1 to the plant's speed on km 0-32");
  const prediction::DriveFit fit =
      prediction::FitDriverToDrive(road, loop, drive, Starts(3000.0, 0.0, 32000.0), 3000.0);
  ClosedLoop fitted = loop;
  fitted.driver = fit.driver;

  std::ostringstream md;
  md << "## Prediction (thesis Chapter 5, Section 6.5)\n\n"
     << "The reference plant (engine, 12-speed AMT, cruise controller with overspeed and brakes) "
        "drives the default road from 80 km/h at its start, noise off. A prediction from "
        "position s0 starts from the plant's state there: v0 = its speed, I0 from its wheel "
        "power by (5.9); it uses the plant's true truck parameters (Table 6.1) and closed loop "
        "#1 (5.3) by the thesis form (Function 1, ds = 1 m). The driver is fitted to the drive: "
        "K_p, K_i and p_max that minimise the squared speed error of 3 km predictions from "
        "every km of the first half of the road (an output-error fit, "
        "`prediction/drive_comparison.h`), giving K_p = "
     << Number(fit.driver.Kp) << " W s/m, K_i = " << Number(fit.driver.Ki)
     << " W/m, p_max = " << Number(fit.driver.pmax / 1000.0) << " kW (training RMSE "
     << Number(fit.v_rmse, 3) << " m/s, " << fit.evaluations << " evaluations).\n\n"
     << "| horizon | predictions | RMSE v [m/s] | RMSE τ [Nm] | final v RMSE [m/s] | "
        "held out (km 32-64): RMSE v, τ | yardstick v = v0 | yardstick v = vlim |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (double horizon : {1000.0, 3000.0, 10000.0, kWholeRoad}) {
    Progress("demo", "prediction: horizon " + Number(horizon / 1000.0) + " km");
    const TrackingErrors all = prediction::CompareWithDrive(
        road, fitted, drive, Starts(horizon, 0.0, 64000.0), horizon, 1.0, IntegratorKind::kThesis);
    const bool whole = horizon > kDefaultRoadLength;
    std::string held_out = "—";
    if (!whole) {
      const TrackingErrors h =
          prediction::CompareWithDrive(road, fitted, drive, Starts(horizon, 32000.0, 64000.0),
                                       horizon, 1.0, IntegratorKind::kThesis);
      held_out = Number(h.v_rmse, 3) + ", " + Number(h.tau_rmse, 4);
    }
    md << "| " << (whole ? std::string("65 km (cut at 64)") : Number(horizon / 1000.0) + " km")
       << " | " << all.starts << " | " << Number(all.v_rmse, 3) << " | " << Number(all.tau_rmse, 4)
       << " | " << Number(all.v_final_rmse, 3) << " | " << held_out << " | "
       << Number(all.constant_v_rmse, 3) << " | " << Number(all.limit_v_rmse, 3) << " |\n";
  }
  md << "\nPredictions start every km with their whole horizon on the road; the yardsticks are "
        "the naive predictions \"the speed stays v0\" and \"the speed equals the limit\". Most of "
        "the remaining error is what the model does not have: the plant's cruise controller "
        "lets the speed run 5 km/h over the set speed downhill before it brakes, its power "
        "limit depends on the gear, and its torque drops to zero in every gear shift.\n\n";

  // One 65 km prediction against the drive (Fig. 6.20's setting, with the fitted driver).
  Progress("demo", "prediction: drawing fig_prediction_65km.png");
  const prediction::RoadPlan whole_plan = prediction::MakeRoadPlan(road, {0.0, kWholeRoad, 1.0});
  const DrivePrediction whole = prediction::PredictAlongDrive(road, fitted, drive, 0.0, kWholeRoad,
                                                              1.0, IntegratorKind::kThesis);
  WriteComparison(context.out / "prediction_65km.csv", whole, whole_plan,
                  "longhaul demo: 65 km prediction (cut at 64 km) with the fitted driver #1 and "
                  "the plant's drive, every 10 m");
  RenderFigure(ComparisonFigure("prediction_65km.csv",
                                "65 km prediction from the plant's state at s = 0, fitted driver "
                                "#1 (cf. Fig. 6.20)"),
               context.out / "fig_prediction_65km.png");
  md << "![65 km prediction](fig_prediction_65km.png)\n\n"
     << "Data: [`prediction_65km.csv`](prediction_65km.csv) (every 10 m: s, predicted and plant "
        "speed, torque, power, and the limit).\n\n";

  md << SensitivitySection(context, road, loop, drive, whole_plan);
  return md.str();
}

}  // namespace longhaul::apps
