// The demo's reference-plant section: the default truck (Table 6.1 with the default VECTO 40 t
// powertrain) on the embedded default road, with figures of speed, wheel torque, power, gear
// and slope against distance (like the thesis's Figs. B.1–B.4), a close-up of the launch (the
// torque steps and dips of Fig. 4.1), and the validation against VECTO: the VECTO 40 t truck on
// VECTO's Long Haul cycle, our speed and VECTO's on one axis.
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "problems/default_road.h"
#include "problems/plant.h"
#include "problems/vecto_comparison.h"

namespace longhaul::apps {
namespace {

namespace fs = std::filesystem;

// Where the project's truck sets are: compiled in (apps/CMakeLists.txt).
const fs::path kDataFolder = LONGHAUL_DATA_DIR;

std::string Kwh(double joules) { return FormatNumber(joules / 3.6e6, 5); }
std::string Percent(double fraction) { return FormatNumber(100.0 * fraction, 3) + " %"; }

// A series with every field named (PlotSeries may grow fields).
PlotSeries Series(const std::string& data, const std::string& x, const std::string& y,
                  const std::string& title, const std::string& style, const std::string& color) {
  PlotSeries series;
  series.data = data;
  series.x = x;
  series.y = y;
  series.title = title;
  series.style = style;
  series.color = color;
  return series;
}

PlotFigure DriveFigure(const std::string& csv) {
  const std::string measured = "points pt 7 ps 0.15";
  const std::string km = "(column(\"s_true\")/1000)";
  PlotFigure figure;
  figure.title =
      "Reference plant: Table 6.1 truck, default powertrain, default road (cf. Figs. B.1-B.4)";
  figure.xlabel = "distance s [km]";
  figure.panel_height = 230;
  figure.panels = {
      {"speed [km/h]",
       {Series(csv, km, "(column(\"v\")*3.6)", "measured", measured, "#9ecae1"),
        Series(csv, km, "(column(\"v_true\")*3.6)", "true", "lines lw 1.5", "#08519c"),
        Series(csv, km, "(column(\"vref\")*3.6)", "set speed", "lines dt 2", "#636363")}},
      {"wheel torque [kNm]",
       {Series(csv, km, "(column(\"tau\")/1000)", "measured", measured, "#fdae6b"),
        Series(csv, km, "(column(\"tau_true\")/1000)", "true", "lines lw 1", "#a63603")}},
      {"wheel power [kW]",
       {Series(csv, km, "(column(\"p\")/1000)", "measured", measured, "#bcbddc"),
        Series(csv, km, "(column(\"p_true\")/1000)", "true", "lines lw 1", "#54278f")}},
      {"gear", {Series(csv, km, "gear", "gear (0: clutch open)", "steps", "#252525")}},
      {"road slope [%]",
       {Series(csv, km, "(column(\"theta\")*100)", "measured", measured, "#a1d99b"),
        Series(csv, km, "(column(\"theta_true\")*100)", "true", "lines lw 1.5", "#006d2c")}},
  };
  return figure;
}

PlotFigure LaunchFigure(const std::string& csv, double until) {
  const std::string t = "(column(\"t\") <= " + FormatNumber(until) + " ? column(\"t\") : 1/0)";
  PlotFigure figure;
  figure.title =
      "Launch from rest: the torque at the wheels steps down with each gear and "
      "drops to zero during each shift (cf. Fig. 4.1)";
  figure.xlabel = "time t [s]";
  figure.panel_height = 230;
  figure.panels = {
      {"wheel torque [kNm]",
       {Series(csv, t, "(column(\"tau_true\")/1000)", "true", "lines lw 1.5", "#a63603")}},
      {"speed [km/h]",
       {Series(csv, t, "(column(\"v_true\")*3.6)", "true", "lines lw 1.5", "#08519c")}},
      {"gear", {Series(csv, t, "gear", "gear", "steps", "#252525")}},
      {"engine speed [rpm]",
       {Series(csv, t, "(column(\"engine_speed\")*30/pi)", "engine", "lines lw 1.5", "#54278f")}},
  };
  return figure;
}

// One row per second of our drive, for the comparison plot.
void WriteSecondly(const fs::path& path, const MeasurementLog& log) {
  const std::vector<double>& t = log.Column("t");
  const std::size_t every = static_cast<std::size_t>(std::lround(1.0 / log.dt()));
  MeasurementLog out;
  std::vector<double> columns[5];
  for (std::size_t k = 0; k < log.rows(); k += std::max<std::size_t>(every, 1)) {
    columns[0].push_back(t[k]);
    columns[1].push_back(log.Column("s_true")[k] / 1000.0);
    columns[2].push_back(log.Column("v_true")[k] * 3.6);
    columns[3].push_back(log.Column("gear")[k]);
    columns[4].push_back(log.Column("p_true")[k] / 1000.0);
  }
  const char* names[] = {"t", "s_km", "v_kmh", "gear", "p_kw"};
  for (int c = 0; c < 5; ++c) out.AddColumn(names[c], std::move(columns[c]));
  WriteLog(path, out, {"longhaul demo: the reference plant on VECTO's Long Haul cycle, 1 s rows"});
}

void WriteTrace(const fs::path& path, const VectoTrace& trace) {
  MeasurementLog out;
  std::vector<double> s, v, p;
  for (std::size_t k = 0; k < trace.time.size(); ++k) {
    s.push_back(trace.distance[k] / 1000.0);
    v.push_back(trace.speed[k] * 3.6);
    p.push_back(trace.wheel_power[k] / 1000.0);
  }
  out.AddColumn("t", trace.time);
  out.AddColumn("s_km", s);
  out.AddColumn("v_kmh", v);
  out.AddColumn("gear", trace.gear);
  out.AddColumn("p_kw", p);
  WriteLog(path, out, {"VECTO 3.0.1 reference output (" + trace.source + "), columns converted"});
}

PlotFigure ComparisonFigure(double from_km, double to_km, const std::string& title) {
  const auto in = [&](const std::string& y) {
    return "(column(\"s_km\") >= " + FormatNumber(from_km) +
           " && column(\"s_km\") <= " + FormatNumber(to_km) + " ? column(\"" + y + "\") : 1/0)";
  };
  const std::string x = in("s_km");  // undefined outside, so the axis spans the range
  PlotFigure figure;
  figure.title = title;
  figure.xlabel = "distance s [km]";
  figure.panel_height = 250;
  figure.panels = {
      {"speed [km/h]",
       {Series("vecto_trace.csv", x, in("v_kmh"), "VECTO 3.0.1", "lines lw 2", "#fd8d3c"),
        Series("vecto_ours.csv", x, in("v_kmh"), "longhaul plant", "lines lw 1", "#08519c")}},
      {"gear",
       {Series("vecto_trace.csv", x, in("gear"), "VECTO 3.0.1", "steps lw 2", "#fd8d3c"),
        Series("vecto_ours.csv", x, in("gear"), "longhaul plant", "steps lw 1", "#08519c")}},
      {"wheel power [kW]",
       {Series("vecto_trace.csv", x, in("p_kw"), "VECTO 3.0.1", "lines lw 2", "#fd8d3c"),
        Series("vecto_ours.csv", x, in("p_kw"), "longhaul plant", "lines lw 1", "#08519c")}},
  };
  return figure;
}

std::string VectoComparisonSection(const DemoContext& context) {
  const fs::path vecto = DemoVectoFolder();
  const fs::path cycle = vecto / "v3.0.1/MissionCycles/Long_Haul.vdri";
  const fs::path results = vecto / "v3.0.1/reference_results";
  const fs::path truck_file = kDataFolder / "trucks/vecto-40t-reference.json";
  std::ostringstream md;
  md << "### Validation against VECTO\n\n";
  if (!fs::exists(cycle) || !fs::exists(results) || !fs::exists(truck_file)) {
    md << "Skipped: the VECTO data (" << vecto.string() << ") or the truck set ("
       << truck_file.string() << ") was not found; set LONGHAUL_VECTO_DIR to the folder "
       << "`shared/data/vecto`.\n\n";
    return md.str();
  }
  Progress("demo", "plant: the VECTO 40 t truck on VECTO's Long Haul cycle (108 km)");
  const Road road = ReadRoad(cycle);
  const PlantTruck truck = ReadPlantTruck(truck_file);
  PlantOptions options;
  options.add_noise = false;
  const PlantResult ours = SimulatePlant(road, truck, options);
  const VectoTrace trace =
      ReadVectoTrace(results / "40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod");
  const VectoSums sums =
      ReadVectoSums(results / "40t_Long_Haul_Truck.vsum", "Long_Haul.vdri", 19300.0);
  const VectoComparison c =
      CompareWithVecto(ours, truck.powertrain.params.gear_count(), trace, sums);
  WriteSecondly(context.out / "vecto_ours.csv", ours.log);
  WriteTrace(context.out / "vecto_trace.csv", trace);
  Progress("demo", "drawing fig_vecto_speed.png, fig_vecto_zoom.png");
  RenderFigure(ComparisonFigure(0, 110,
                                "The VECTO 40 t truck (reference loading) on VECTO's "
                                "Long Haul cycle: longhaul's plant and VECTO 3.0.1"),
               context.out / "fig_vecto_speed.png");
  RenderFigure(ComparisonFigure(53, 58, "Close-up, km 53-58: a 30 km/h stretch"),
               context.out / "fig_vecto_zoom.png");
  const auto row = [&md](const std::string& what, const std::string& ours_value,
                         const std::string& vecto_value, const std::string& difference,
                         const std::string& bound) {
    md << "| " << what << " | " << ours_value << " | " << vecto_value << " | " << difference
       << " | " << bound << " |\n";
  };
  md << "The VECTO 40 t truck (`data/trucks/vecto-40t-reference.json`, reference loading "
        "19 300 kg) on VECTO 3.0.1's Long Haul cycle (`Long_Haul.vdri`, 108 km, 1 m "
        "resolution), noise off, against VECTO's own output for the same truck and cycle "
        "(`"
     << results.filename().string()
     << "/40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod` and the `.vsum` line). "
        "Simulated in "
     << FormatNumber(ours.summary.wall_time, 3) << " s.\n\n"
     << "| figure | longhaul | VECTO | difference | issue's bound |\n|---|---|---|---|---|\n";
  row("mean speed difference on distance", FormatNumber(3.6 * c.mean_speed_difference, 3) + " km/h",
      "", "", "≤ 2 km/h");
  row("trip time", FormatNumber(c.duration, 6) + " s", FormatNumber(c.vecto_duration, 6) + " s",
      Percent(c.duration / c.vecto_duration - 1), "± 2 %");
  row("positive wheel energy", Kwh(c.wheel_positive) + " kWh", Kwh(c.vecto_wheel_positive) + " kWh",
      Percent(c.wheel_positive / c.vecto_wheel_positive - 1), "± 5 %");
  row("rolling energy", Kwh(c.roll) + " kWh", Kwh(c.vecto_roll) + " kWh",
      Percent(c.roll / c.vecto_roll - 1), "± 5 %");
  row("air energy", Kwh(c.air) + " kWh", Kwh(c.vecto_air) + " kWh",
      Percent(c.air / c.vecto_air - 1), "± 5 %");
  row("brake energy", Kwh(ours.summary.energy.brake) + " kWh", Kwh(sums.brake) + " kWh",
      Percent(ours.summary.energy.brake / sums.brake - 1), "(not bounded)");
  row("top gear, share of the moving time", Percent(c.top_gear_share),
      Percent(c.vecto_top_gear_share),
      FormatNumber(100 * (c.top_gear_share - c.vecto_top_gear_share), 3) + " points",
      "± 10 points");
  md << "\nC_roll and CdAf of the truck set are the effective values that VECTO's trace shows "
        "(its power split); the agreement of the rolling and air energies therefore checks the "
        "speed profile and the distance, not the coefficients. Data: `vecto_ours.csv`, "
        "`vecto_trace.csv` (1 s rows).\n\n"
     << "![VECTO comparison](fig_vecto_speed.png)\n\n![close-up](fig_vecto_zoom.png)\n\n";
  return md.str();
}

}  // namespace

std::string DemoPlant(const DemoContext& context) {
  Progress("demo", "plant: the default truck on the default road (64 km, Table 6.3 noise)");
  const Road road = DefaultRoad();
  const PlantTruck truck = MakePlantTruck(context.truck);
  PlantOptions options;
  options.seed = context.seed;
  const PlantResult result = SimulatePlant(road, truck, options);
  const std::string csv = "plant_default.csv";
  WriteLog(context.out / csv, result.log,
           {"longhaul demo: the reference plant, Table 6.1 truck, default powertrain, default "
            "road, seed " +
            std::to_string(context.seed)});
  Progress("demo", "drawing fig_plant_drive.png, fig_plant_launch.png");
  RenderFigure(DriveFigure(csv), context.out / "fig_plant_drive.png");
  RenderFigure(LaunchFigure(csv, 90.0), context.out / "fig_plant_launch.png");

  const PlantSummary& s = result.summary;
  const PlantEnergies& e = s.energy;
  std::ostringstream md;
  md << "## Reference plant (issue 5)\n\n"
     << "A truck with a 325 kW engine (full-load and drag curves, auxiliaries), a 12-speed AMT "
        "(VECTO's shift polygons, skip gears, early upshifts, 2 s between shifts, 1 s traction "
        "interruption, clutch slip at launch) and a cruise controller (PI on speed to a wheel "
        "torque limited by the gear's full load and an acceleration limit; brakes on descents "
        "past 5 km/h overspeed and before lower limits; look-ahead coasting), integrated with "
        "RK4 at dt = 0.1 s and logged with Table 6.3 noise (docs/method.md, \"Reference "
        "plant\"). Here: the Table 6.1 truck with the default (VECTO 40 t) powertrain on the "
        "embedded default road (`data/roads/default.csv`, 64 km, written by the project).\n\n"
     << "| drive | |\n|---|---|\n"
     << "| time | " << FormatNumber(s.duration, 6) << " s (average "
     << FormatNumber(3.6 * s.distance / s.duration, 4) << " km/h) |\n"
     << "| shifts | " << s.shifts << " |\n"
     << "| top gear | " << Percent(s.gear_time.back() / s.moving_time) << " of the moving time |\n"
     << "| positive wheel energy | " << Kwh(e.wheel_positive) << " kWh |\n"
     << "| rolling, air, grade, kinetic | " << Kwh(e.roll) << ", " << Kwh(e.air) << ", "
     << Kwh(e.grade) << ", " << Kwh(e.kinetic) << " kWh |\n"
     << "| brakes | " << Kwh(e.brake) << " kWh |\n"
     << "| energy balance: driveline − brakes − sinks | " << Kwh(e.residual) << " kWh ("
     << Percent(e.residual / e.wheel_positive) << " of the positive wheel energy) |\n"
     << "| simulated in | " << FormatNumber(s.wall_time, 3) << " s |\n\n"
     << "![drive](fig_plant_drive.png)\n\n"
     << "![launch](fig_plant_launch.png)\n\n"
     << "Data: [`" << csv << "`](" << csv
     << ") (the measured columns t,s,v,tau,theta,p,vref, their truth, gear, engine speed and "
        "torque, the driveline and brake torques).\n\n"
     << VectoComparisonSection(context);
  return md.str();
}

std::filesystem::path DemoVectoFolder() {
  if (const char* folder = std::getenv("LONGHAUL_VECTO_DIR")) return folder;
  return LONGHAUL_VECTO_DIR;
}

}  // namespace longhaul::apps
