// `longhaul demo`: the whole chain on the embedded default, with a report and figures.
//
// For now (issue 2): constructed rich and poor data (Section 6.1) and their figures, like the
// thesis's Figs. 6.1 and 6.7. Later capabilities add their sections to the same report.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/outputs.h"
#include "apps/plot.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/truck_file.h"
#include "problems/constructed.h"

namespace longhaul::apps {
namespace {

struct DemoArguments {
  std::string out = "demo-output";
  std::uint64_t seed = 1;
  std::string only;  // one section's name; empty: all
};

struct DataSection {
  std::string kind;
  std::string csv;
  std::string figure;
  MeasurementLog log;
};

PlotFigure DataFigure(const std::string& title, const std::string& csv) {
  const std::string measured_style = "points pt 7 ps 0.25";
  PlotFigure figure;
  figure.title = title;
  figure.xlabel = "time t [s]";
  figure.panels = {
      {"speed v [m/s]",
       {{csv, "t", "v", "measured", measured_style, "#9ecae1"},
        {csv, "t", "v_true", "true", "lines lw 2", "#08519c"}}},
      {"wheel torque tau [Nm]",
       {{csv, "t", "tau", "measured", measured_style, "#fdae6b"},
        {csv, "t", "tau_true", "true", "lines lw 2", "#a63603"}}},
      {"road slope theta [rad]",
       {{csv, "t", "theta", "measured", measured_style, "#a1d99b"},
        {csv, "t", "theta_true", "true", "lines lw 2", "#006d2c"}}},
  };
  return figure;
}

std::string DataTable(const std::vector<DataSection>& sections) {
  const NoiseDeviations table63;
  std::ostringstream md;
  md << "| data | rows | duration [s] | true speed range [m/s] | σ_s [m] | σ_v [m/s] | σ_tau [Nm] "
        "| σ_theta [rad] |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const DataSection& section : sections) {
    const std::vector<double>& v = section.log.Column("v_true");
    const auto [low, high] = std::minmax_element(v.begin(), v.end());
    const std::vector<double>& t = section.log.Column("t");
    md << "| " << section.kind << " | " << section.log.rows() << " | "
       << FormatNumber(t.back() - t.front()) << " | " << FormatNumber(*low, 4) << " – "
       << FormatNumber(*high, 4) << " | "
       << FormatNumber(MeasuredNoiseDeviation(section.log, "s"), 4) << " | "
       << FormatNumber(MeasuredNoiseDeviation(section.log, "v"), 4) << " | "
       << FormatNumber(MeasuredNoiseDeviation(section.log, "tau"), 4) << " | "
       << FormatNumber(MeasuredNoiseDeviation(section.log, "theta"), 4) << " |\n";
  }
  md << "| Table 6.3 | | | | " << FormatNumber(table63.s) << " | " << FormatNumber(table63.v)
     << " | " << FormatNumber(table63.tau) << " | " << FormatNumber(table63.theta) << " |\n";
  return md.str();
}

}  // namespace

std::string DemoConstructedData(const DemoContext& context) {
  namespace fs = std::filesystem;
  std::vector<DataSection> sections;
  for (const auto& [kind, name] : {std::pair{ConstructedKind::kRich, std::string("rich")},
                                   std::pair{ConstructedKind::kPoor, std::string("poor")}}) {
    Progress("demo", "constructing " + name + " data (Section 6.1, 600 s, Table 6.3 noise)");
    ConstructOptions options;
    options.kind = kind;
    options.seed = context.seed;
    DataSection section{name, name + ".csv", "fig_" + name + "_data.png",
                        ConstructData(context.truck.params, options)};
    WriteLog(
        context.out / section.csv, section.log,
        {"longhaul demo: constructed " + name + " data, seed " + std::to_string(context.seed)});
    Progress("demo", "drawing " + section.figure);
    RenderFigure(DataFigure("Constructed " + name + " data (Section 6.1, cf. Fig. " +
                                (name == "rich" ? "6.1" : "6.7") + ")",
                            section.csv),
                 context.out / section.figure);
    sections.push_back(std::move(section));
  }

  std::ostringstream md;
  md << "## Constructed data (thesis Section 6.1)\n\n"
     << "The truck model (2.4) with the Table 6.1 constants, forward Euler (2.5) at dt = 0.1 s, "
        "driven by *rich* inputs (torque and slope that fluctuate enough to excite C_roll, CdAf "
        "and W) and by *poor* inputs (constant torque and slope at the steady-state speed), with "
        "the Gaussian sensor noise of Table 6.3 (both logs draw it from the same seed). The "
        "measured deviations below are the sample standard deviations of measured − true over "
        "the whole log.\n\n"
     << DataTable(sections) << "\n";
  for (const DataSection& section : sections) {
    md << "### " << section.kind << " data\n\n"
       << "![" << section.kind << " data](" << section.figure << ")\n\n"
       << "Data: [`" << section.csv << "`](" << section.csv
       << ") (columns t,s,v,tau,theta and their truth), figure script: `"
       << fs::path(section.figure).stem().string() << ".gp`.\n\n";
  }
  return md.str();
}

std::vector<DemoSection> DemoSections() {
  return {
      {"constructed data", DemoConstructedData},
      {"truck-parameter MHE", DemoMhe},
      {"window solvers", DemoSolvers},
      {"driver fit", DemoDriverFit},
      {"driver MHE", DemoDriverMhe},
      {"reference plant", DemoPlant},
      {"prediction", DemoPrediction},
      {"uncertainty", DemoUncertainty},
      {"drive evaluation", DemoDriveEvaluation},
  };
}

namespace {

void Run(const DemoArguments& a) {
  namespace fs = std::filesystem;
  std::vector<DemoSection> sections = DemoSections();
  if (!a.only.empty()) {
    std::string names;
    for (const DemoSection& section : sections) names += (names.empty() ? "" : ", ") + section.name;
    std::erase_if(sections, [&](const DemoSection& section) { return section.name != a.only; });
    if (sections.empty()) {
      throw OptionError("--only: no section '" + a.only + "' (sections: " + names + ")");
    }
  }
  // Everything is checked before anything is written; the report and its files are written into
  // a staging folder and moved into --out only when every section has succeeded.
  RequireGnuplot();
  StagedFolder folder(a.out);
  DemoContext context;
  context.out = folder.path();
  context.seed = a.seed;
  context.truck = DefaultTruck();
  std::ostringstream md;
  md << "# longhaul demo report\n\n"
     << "Made by `longhaul demo --out " << a.out << " --seed " << a.seed
     << "`. Every number below is computed by this run; with the same seed the data, estimates "
        "and predictions repeat exactly, while measured times vary from run to run.\n\n";
  for (std::size_t i = 0; i < sections.size(); ++i) {
    Progress("demo", "[" + std::to_string(i + 1) + "/" + std::to_string(sections.size()) + "] " +
                         sections[i].name);
    md << sections[i].run(context);
  }
  WriteFileAtomically(context.out / "report.md", [&](std::ostream& stream) { stream << md.str(); });
  folder.Commit();
  Progress("demo", "wrote " + (fs::path(a.out) / "report.md").string());
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto arguments = std::make_shared<DemoArguments>();
  CLI::App* command = app.add_subcommand(
      "demo", "The whole chain on the embedded default; writes report.md with figures.");
  command->add_option("--out", arguments->out, "output folder (created if missing)")
      ->capture_default_str();
  command->add_option("--seed", arguments->seed, "seed of every random draw")
      ->capture_default_str();
  command->add_option("--only", arguments->only,
                      "run one section only, by name (e.g. \"driver MHE\"; default: all)");
  command->callback([arguments] { Run(*arguments); });
}

}  // namespace longhaul::apps
