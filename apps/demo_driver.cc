// The demo's driver section: the open-loop fit of driver model #1 (4.11) on constructed closed-
// loop #1 data, with the figure of measured and fitted power, speed error and integrated error
// (like the thesis's Figs. 6.15–6.18), and the thesis's single-I_0 fit beside it.
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "estimation/driver_fit.h"
#include "problems/driver_data.h"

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
  figure.title = "Driver #1 open-loop fit (4.11), constructed closed-loop data (cf. Figs. 6.15-6.18)";
  figure.xlabel = "time t [s]";
  figure.panels = {
      {"wheel power [kW]",
       {{"driver_fit.csv", "t", "(column(\"p\")/1000)", "measured", "points pt 7 ps 0.2", "#969696"},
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
        "true K_p = " << FormatNumber(driver.Kp) << ", K_i = " << FormatNumber(driver.Ki)
     << ". The fit (4.11) uses the Huber penalty (Ceres HuberLoss, scale from the residual "
        "spread), masks the saturated samples with a 6 kW margin (4.8), (4.10), and fits "
     << data.segments << " segments with their own integrator offset; the thesis's single I_0 is "
        "shown beside it (docs/method.md, \"Why segments\").\n\n"
     << "| fit | K_p (error) | K_i (error) | I_0 [m] | offsets | RMS residual [kW] |\n"
     << "|---|---|---|---|---|---|\n"
     << row("Huber, offsets per segment", fit) << row("Huber, single I_0 (thesis)", single)
     << "\n![driver fit](fig_driver_fit.png)\n\n";
  return md.str();
}

}  // namespace longhaul::apps
