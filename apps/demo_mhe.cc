// The demo's MHE section: separate estimation of C_roll, CdAf and W on the rich and poor
// constructed data with both arrival costs (like the thesis's Figs. 6.2 and 6.8), joint
// estimation of all three (Fig. 6.6), and the table of errors against the truth.
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "estimation/mhe_runner.h"
#include "problems/constructed.h"

namespace longhaul::apps {
namespace {

constexpr TruckParameter kAll[] = {TruckParameter::kRollingResistance, TruckParameter::kDragArea,
                                   TruckParameter::kWind};

// Initial guesses away from the truth: 150 % of C_roll and CdAf, half the wind.
double InitialGuess(const models::TruckParams& truck, TruckParameter p) {
  const double truth = ParameterField(truck, p);
  return p == TruckParameter::kWind ? 0.5 * truth : 1.5 * truth;
}

const char* Unit(TruckParameter p) {
  switch (p) {
    case TruckParameter::kMass:
      return "[kg]";
    case TruckParameter::kRollingResistance:
      return "[-]";
    case TruckParameter::kDragArea:
      return "[m²]";
    case TruckParameter::kWind:
      break;
  }
  return "[m/s]";
}

// Writes t, the estimates, std_<name> and the truth of `result` as CSV.
void WriteEstimates(const std::filesystem::path& path, const MheResult& result,
                    const std::vector<TruckParameter>& estimated,
                    const models::TruckParams& truck) {
  MeasurementLog table;
  std::vector<double> t;
  for (const MheSample& s : result.samples) t.push_back(s.t);
  table.AddColumn("t", t);
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    std::vector<double> estimate, deviation, truth;
    for (const MheSample& s : result.samples) {
      estimate.push_back(s.estimate(static_cast<int>(j)));
      deviation.push_back(s.deviation(static_cast<int>(j)));
      truth.push_back(ParameterField(truck, estimated[j]));
    }
    const std::string name = ParameterName(estimated[j]);
    table.AddColumn(name, estimate);
    table.AddColumn("std_" + name, deviation);
    table.AddColumn(name + "_true", truth);
  }
  WriteLog(path, table);
}

PlotSeries Band(const std::string& csv, const std::string& name, const std::string& title,
                const std::string& color) {
  PlotSeries band{csv,
                  "t",
                  "(column(\"" + name + "\")-column(\"std_" + name + "\"))",
                  title,
                  "filledcurves fs transparent solid 0.25 noborder",
                  color};
  band.y2 = "(column(\"" + name + "\")+column(\"std_" + name + "\"))";
  return band;
}

}  // namespace

std::string DemoMhe(const DemoContext& context) {
  const models::TruckParams& truck = context.truck.params;
  std::ostringstream table;
  table << "| data | parameter | truth | arrival | final estimate | final error | reported σ | "
           "mean error, last third | RMS error, last third |\n"
        << "|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream figures;
  for (const auto& [kind, name] : {std::pair{ConstructedKind::kRich, std::string("rich")},
                                   std::pair{ConstructedKind::kPoor, std::string("poor")}}) {
    ConstructOptions construct;
    construct.kind = kind;
    construct.seed = context.seed;
    const MeasurementLog log = ConstructData(truck, construct);
    PlotFigure figure;
    figure.title = "Separate estimation on " + name +
                   " data, N = 70, one RTI step per sample (cf. Fig. " +
                   (name == "rich" ? "6.2" : "6.8") + "); bands: ±1 reported σ";
    figure.xlabel = "time t [s]";
    for (TruckParameter p : kAll) {
      PlotPanel panel;
      panel.ylabel = std::string(ParameterName(p)) + " " + Unit(p);
      for (ArrivalMode mode : {ArrivalMode::kFixed, ArrivalMode::kUpdated}) {
        Progress("demo", "MHE of " + std::string(ParameterName(p)) + " on " + name + " data, " +
                             ArrivalModeName(mode) + " arrival cost");
        MheOptions options;
        options.estimated = {p};
        options.arrival = mode;
        options.initial = ParameterVector::Constant(1, InitialGuess(truck, p));
        const MheResult result = RunMhe(log, truck, options);
        const std::string csv =
            "mhe_" + name + "_" + ParameterName(p) + "_" + ArrivalModeName(mode) + ".csv";
        WriteEstimates(context.out / csv, result, {p}, truck);
        const ErrorStatistics e = ErrorAgainstTruth(result, 0, ParameterField(truck, p));
        table << "| " << name << " | " << ParameterName(p) << " | "
              << FormatNumber(ParameterField(truck, p), 4) << " | " << ArrivalModeName(mode)
              << " | " << FormatNumber(result.samples.back().estimate(0), 4) << " | "
              << FormatNumber(e.final_error, 3) << " | " << FormatNumber(e.final_deviation, 3)
              << " | " << FormatNumber(e.mean_error_last_third, 3) << " | "
              << FormatNumber(e.rms_error_last_third, 3) << " |\n";
        const std::string n = ParameterName(p);
        if (mode == ArrivalMode::kFixed) {
          panel.series.push_back({csv, "t", n, "fixed (thesis)", "lines lw 1", "#fdae6b"});
        } else {
          panel.series.push_back(Band(csv, n, "±σ updated", "#6baed6"));
          panel.series.push_back({csv, "t", n, "updated", "lines lw 2", "#08519c"});
          panel.series.push_back({csv, "t", n + "_true", "truth", "lines lw 2 dt 2", "#000000"});
        }
      }
      figure.panels.push_back(panel);
    }
    const std::string png = "fig_mhe_" + name + ".png";
    RenderFigure(figure, context.out / png);
    figures << "![separate estimation, " << name << " data](" << png << ")\n\n";
  }

  // Joint estimation of all three on rich data (Fig. 6.6).
  Progress("demo", "joint MHE of C_roll, CdAf, W on rich data");
  ConstructOptions construct;
  construct.seed = context.seed;
  const MeasurementLog rich = ConstructData(truck, construct);
  MheOptions joint;
  joint.estimated = {kAll[0], kAll[1], kAll[2]};
  joint.initial.resize(3);
  for (int j = 0; j < 3; ++j) joint.initial(j) = InitialGuess(truck, kAll[j]);
  const MheResult joint_result = RunMhe(rich, truck, joint);
  WriteEstimates(context.out / "mhe_rich_joint.csv", joint_result, joint.estimated, truck);
  PlotFigure figure;
  figure.title =
      "Joint estimation of C_roll, CdAf and W on rich data, updated arrival (cf. Fig. 6.6)";
  figure.xlabel = "time t [s]";
  for (TruckParameter p : kAll) {
    const std::string n = ParameterName(p);
    figure.panels.push_back(
        {n + " " + Unit(p),
         {Band("mhe_rich_joint.csv", n, "±σ", "#6baed6"),
          {"mhe_rich_joint.csv", "t", n, "estimate", "lines lw 2", "#08519c"},
          {"mhe_rich_joint.csv", "t", n + "_true", "truth", "lines lw 2 dt 2", "#000000"}}});
  }
  RenderFigure(figure, context.out / "fig_mhe_joint.png");

  std::ostringstream md;
  md << "## Truck-parameter MHE (thesis Chapter 3, Section 6.1)\n\n"
     << "Moving horizon estimation (3.17) with N = 70 samples (7 s), one Gauss-Newton RTI step "
        "per sample, the Riccati KKT solver, stage weights from Table 6.3 and q_A = 0.5 "
        "(Table 6.2). Each parameter is estimated alone, the others held at their Table 6.1 "
        "values, from an initial guess of 150 % (C_roll, CdAf) or 50 % (W) of the truth. "
        "*fixed* is the thesis's arrival cost (ρ̄ = previous estimate, q_A unchanged); *updated* "
        "carries the information of every sample that leaves the window forward "
        "(docs/method.md). σ is the standard deviation of the estimate from (3.33).\n\n"
     << table.str() << "\n"
     << figures.str()
     << "Joint estimation of all three parameters on rich data (the multiple solutions of "
        "Section 7.2: the estimate fits the data as well as the truth does, but need not equal "
        "it):\n\n![joint estimation](fig_mhe_joint.png)\n\n";
  return md.str();
}

}  // namespace longhaul::apps
