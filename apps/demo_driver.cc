// The demo's driver section: the open-loop fit of driver model #1 (4.11) on constructed closed-
// loop #1 data, with the figure of measured and fitted power, speed error and integrated error
// (like the thesis's Figs. 6.15–6.18), and the thesis's single-I_0 fit beside it.
#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "estimation/driver_fit.h"
#include "formats/powertrain_file.h"
#include "problems/default_road.h"
#include "problems/driver_data.h"
#include "problems/plant.h"

namespace longhaul::apps {

std::string DemoDriverFit(const DemoContext& context) {
  const models::DriverParams driver;
  DriverDataOptions data_options;
  data_options.seed = context.seed;
  Progress("demo", "driver #1 open-loop fit on constructed closed-loop data (900 s)");
  const MeasurementLog log = ConstructDriverData(context.truck.params, driver, data_options);
  const double margin = 3.0 * data_options.power_noise;
  const DriverFitData data = PrepareDriverFit(log, driver.pmax, margin, 1.0, 0.0);
  DriverFitOptions segmented, thesis;
  thesis.single_offset = true;
  const DriverFitResult fit = FitDriver(data, segmented);
  const DriverFitResult single = FitDriver(data, thesis);

  MeasurementLog table;
  const std::vector<double> fitted = FittedPower(data, fit, driver.pmax);
  const std::vector<double> fitted_single = FittedPower(data, single, driver.pmax);
  std::vector<double> integral(data.error.size()), mask(data.error.size());
  for (std::size_t k = 0; k < data.error.size(); ++k) {
    integral[k] = data.integral[k] + fit.offset_values[data.segment[k]] / fit.Ki;
    mask[k] = data.fitted[k] ? 1.0 : 0.0;
  }
  table.AddColumn("t", log.Column("t"));
  table.AddColumn("p", log.Column("p"));
  table.AddColumn("p_fit", fitted);
  table.AddColumn("p_fit_single", fitted_single);
  table.AddColumn("e", data.error);
  table.AddColumn("I_fit", integral);
  table.AddColumn("I_true", log.Column("I_true"));
  table.AddColumn("eta", mask);
  WriteLog(context.out / "driver_fit.csv", table);

  PlotFigure figure;
  figure.title =
      "Driver #1 open-loop fit (4.11), constructed closed-loop data (cf. Figs. 6.15-6.18)";
  figure.xlabel = "time t [s]";
  figure.panels = {
      {"wheel power [kW]",
       {{"driver_fit.csv", "t", "(column(\"p\")/1000)", "measured", "points pt 7 ps 0.2",
         "#969696"},
        {"driver_fit.csv", "t", "(column(\"p_fit_single\")/1000)", "fit, single I_0 (thesis)",
         "lines lw 1", "#fdae6b"},
        {"driver_fit.csv", "t", "(column(\"p_fit\")/1000)", "fit, offsets per segment",
         "lines lw 1.5", "#08519c"}}},
      {"speed error e [m/s]", {{"driver_fit.csv", "t", "e", "e = vref - v", "lines", "#31a354"}}},
      {"integrated error I [m]",
       {{"driver_fit.csv", "t", "I_true", "true", "lines lw 2", "#000000"},
        {"driver_fit.csv", "t", "I_fit", "fit", "lines lw 1 dt 2", "#e6550d"}}},
  };
  RenderFigure(figure, context.out / "fig_driver_fit.png");

  auto row = [&](const std::string& name, const DriverFitResult& r) {
    std::ostringstream line;
    line << "| " << name << " | " << FormatNumber(r.Kp, 5) << " ("
         << FormatNumber(100.0 * (r.Kp / driver.Kp - 1.0), 2) << " %) | " << FormatNumber(r.Ki, 5)
         << " (" << FormatNumber(100.0 * (r.Ki / driver.Ki - 1.0), 2) << " %) | "
         << FormatNumber(r.I0, 4) << " | " << r.offsets << " | " << FormatNumber(r.rms / 1000.0, 3)
         << " |\n";
    return line.str();
  };
  std::ostringstream md;
  md << "## Driver #1 open-loop fit (thesis Section 4.1.1)\n\n"
     << "Closed loop #1 simulated in time (900 s, speed limits stepping every 150 s, hills up to "
        "±4.5 %, so that the power saturates uphill and brakes downhill; 2 kW power noise), "
        "true K_p = "
     << FormatNumber(driver.Kp) << ", K_i = " << FormatNumber(driver.Ki)
     << ". The fit (4.11) uses the Huber penalty (Ceres HuberLoss, scale from the residual "
        "spread), masks the saturated samples with a 6 kW margin (4.8), (4.10), and fits "
     << data.segments
     << " segments with their own integrator offset; the thesis's single I_0 is "
        "shown beside it (docs/method.md, \"Why segments\").\n\n"
     << "| fit | K_p (error) | K_i (error) | I_0 [m] | offsets | RMS residual [kW] |\n"
     << "|---|---|---|---|---|---|\n"
     << row("Huber, offsets per segment", fit) << row("Huber, single I_0 (thesis)", single)
     << "\n![driver fit](fig_driver_fit.png)\n\n";

  // The four window kinds of Figs. 6.15–6.18 on the reference plant's drive of the default road
  // (cruise control, noise-free, as the thesis fitted its simulator's data).
  Progress("demo", "driver #1 fit on the reference plant's windows (Figs. 6.15-6.18, Table 6.5)");
  PlantOptions plant_options;
  plant_options.add_noise = false;
  const PlantResult drive =
      SimulatePlant(DefaultRoad(), MakePlantTruck(context.truck), plant_options);
  const std::vector<double>& power = drive.log.Column("p");
  const double plant_max = *std::max_element(power.begin(), power.end());
  const std::vector<DriverWindow> windows = FindDriverWindows(drive.log, plant_max, margin, 300.0);
  md << "### On the reference plant (Figs. 6.15–6.18, Table 6.5)\n\n"
     << "The plant's cruise control on the default road, noise-free; 300 s windows of the four "
        "kinds of the thesis found automatically; p_max = the largest wheel power of the drive, "
     << FormatNumber(plant_max / 1000.0, 4)
     << " kW (the plant's real limit depends on the gear). Each window fitted by the Huber fit "
        "with offsets per segment and with the thesis's single I_0.\n\n"
     << "| window | t [s] | K_p | K_i | I_0 | RMS [kW] | single I_0: K_p | K_i | I_0 | RMS [kW] |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const DriverWindow& window : windows) {
    const DriverFitData window_data =
        PrepareDriverFit(drive.log, plant_max, margin, window.from, window.to);
    const DriverFitResult a = FitDriver(window_data, segmented);
    const DriverFitResult b = FitDriver(window_data, thesis);
    md << "| " << DriverWindowName(window.kind) << " | " << FormatNumber(window.from, 5) << "–"
       << FormatNumber(window.to, 5) << " | " << FormatNumber(a.Kp, 3) << " | "
       << FormatNumber(a.Ki, 3) << " | " << FormatNumber(a.I0, 3) << " | "
       << FormatNumber(a.rms / 1000.0, 3) << " | " << FormatNumber(b.Kp, 3) << " | "
       << FormatNumber(b.Ki, 3) << " | " << FormatNumber(b.I0, 3) << " | "
       << FormatNumber(b.rms / 1000.0, 3) << " |\n";
  }
  md << "\nWhere the power never saturates, the plant's PI cruise control is fitted almost "
        "exactly (its PI acts on torque, so the power gains move with the speed from window to "
        "window); where it saturates at a gear-dependent limit that the constant p_max misses, "
        "the gains collapse by an order of magnitude, as in the thesis's Table 6.5.\n\n";
  return md.str();
}

}  // namespace longhaul::apps
