// `longhaul study`: many estimators over many logs or seeds, scored against the truth
// (estimation/study.h); writes DIR/runs.csv, DIR/summary.json and DIR/report.md with figures.
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/plot.h"
#include "apps/study_mpi.h"
#include "estimation/study.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "problems/worker_threads.h"

namespace longhaul::apps {
namespace {

namespace fs = std::filesystem;

struct StudyArguments {
  std::string spec;
  std::string out;
  int threads = 0;  // 0: one per core
  bool no_figures = false;
  std::string seeds;       // A..B: override the spec's seeds
  std::string estimators;  // a,b: only these of the spec's estimators
};

// "A..B" (or one seed "A") → A, B; OptionError otherwise.
void ParseSeeds(const std::string& text, long long* from, long long* to) {
  const std::size_t dots = text.find("..");
  const std::string first = text.substr(0, dots);
  const std::string last = dots == std::string::npos ? first : text.substr(dots + 2);
  const auto integer = [&](const std::string& part, long long* value) {
    char* end = nullptr;
    errno = 0;
    *value = std::strtoll(part.c_str(), &end, 10);
    return !part.empty() && *end == '\0' && errno == 0;
  };
  if (!integer(first, from) || !integer(last, to)) {
    throw OptionError("--seeds '" + text + "' is not A..B (two non-negative integers, A <= B)");
  }
}

std::vector<std::string> SplitNames(const std::string& list) {
  std::vector<std::string> names;
  std::stringstream in(list);
  for (std::string name; std::getline(in, name, ',');) {
    if (!name.empty()) names.push_back(name);
  }
  return names;
}

std::string Number(double value) {
  if (!std::isfinite(value)) return "nan";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

std::string Clean(std::string text) {
  for (char& c : text) {
    if (c == ',' || c == '\n' || c == '"') c = ';';
  }
  return text;
}

// The figures' data files and the report; figures drawn by gnuplot (a missing gnuplot is said
// in the report, not an error).
std::string WriteReport(const StudySpec& spec, const std::vector<EstimatorDigest>& digests,
                        const fs::path& dir, bool draw, double wall_s, int threads) {
  const int np = static_cast<int>(spec.estimated.size());
  std::ostringstream md;
  md << "# Study report\n\nSpec: `" << spec.source.string() << "`; " << spec.data.size()
     << " data sets × " << spec.estimators.size() << " estimators = " << spec.runs() << " runs on "
     << threads << " thread(s), " << FormatNumber(wall_s, 4) << " s.\n\n";
  md << "| estimator | method | ok runs | final error within 3σ | average NEES (last third) | "
        "χ² 95 % band | inside |";
  for (TruckParameter p : spec.estimated) md << " RMSE " << ParameterName(p) << " |";
  md << " step time median [µs] |\n|---|---|---|---|---|---|---|";
  for (int j = 0; j < np; ++j) md << "---|";
  md << "---|\n";
  PlotFigure error_figure{"Error against time: median over data sets, quartile band", "t [s]", {}};
  for (int j = 0; j < np; ++j)
    error_figure.panels.push_back({std::string("error ") + ParameterName(spec.estimated[j]), {}});
  PlotFigure nees_figure{
      "Average NEES over data sets against its chi-square 95 % band", "t [s]", {{"NEES", {}}}};
  std::ostringstream cost_csv;
  cost_csv << "name,step_time_us,relative_rmse\n";
  PlotFigure cost{"Accuracy against cost (one point per estimator)",
                  "log10 of the median step time [us]",
                  {{"RMS over parameters of RMSE/truth, last third", {}}}};
  static const char* kColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
    const EstimatorDigest& d = digests[e];
    const std::string& name = spec.estimators[e].name;
    std::vector<double> rmse_mean(np, NAN), times;
    for (int j = 0; j < np; ++j) {
      std::vector<double> values;
      for (const RunScore* s : d.ok) values.push_back(s->rmse_last_third[j]);
      double half;
      MeanWithInterval(values, &rmse_mean[j], &half);
    }
    for (const RunScore* s : d.ok) times.push_back(s->step_time_median_us);
    double time_mean, time_half;
    MeanWithInterval(times, &time_mean, &time_half);
    md << "| " << name << " | " << spec.estimators[e].method << " | " << d.ok.size() << " | "
       << FormatNumber(100.0 * d.within_fraction, 3) << " % | " << FormatNumber(d.nees_average, 4)
       << " | [" << FormatNumber(d.band_low, 4) << ", " << FormatNumber(d.band_high, 4) << "] | "
       << (d.nees_average >= d.band_low && d.nees_average <= d.band_high ? "yes" : "no") << " |";
    double relative = 0.0;
    for (int j = 0; j < np; ++j) {
      md << ' ' << FormatNumber(rmse_mean[j], 3) << " |";
      const double truth = ParameterField(spec.truck.params, spec.estimated[j]);
      relative += std::pow(rmse_mean[j] / truth, 2);
    }
    md << ' ' << FormatNumber(time_mean, 4) << " |\n";
    cost_csv << "\"" << Clean(name) << "\"," << Number(time_mean) << ','
             << Number(std::sqrt(relative / np)) << '\n';
    if (d.ok.empty()) continue;
    // Median and quartiles over data sets at each trace point.
    const std::string csv = "fig_" + std::to_string(e) + "_traces.csv";
    std::ostringstream traces;
    traces << "t,nees";
    for (int j = 0; j < np; ++j) traces << ",q1_" << j << ",median_" << j << ",q3_" << j;
    traces << '\n';
    for (int i = 0; i < kTraceSamples; ++i) {
      std::vector<double> nees;
      for (const RunScore* s : d.ok) nees.push_back(s->trace_nees[i]);
      double nees_mean, half;
      MeanWithInterval(nees, &nees_mean, &half);
      traces << Number(d.ok.front()->trace_t[i]) << ',' << Number(nees_mean);
      for (int j = 0; j < np; ++j) {
        std::vector<double> values;
        for (const RunScore* s : d.ok) values.push_back(s->trace_error[j][i]);
        traces << ',' << Number(Quantile(values, 0.25)) << ',' << Number(Quantile(values, 0.5))
               << ',' << Number(Quantile(values, 0.75));
      }
      traces << '\n';
    }
    WriteFileAtomically(dir / csv, [&](std::ostream& out) { out << traces.str(); });
    const std::string color = kColors[e % 10];
    for (int j = 0; j < np; ++j) {
      const std::string q = std::to_string(j);
      error_figure.panels[j].series.push_back(
          {csv, "t", "q1_" + q, "",
           "filledcurves fs transparent solid 0.2 noborder lc rgb '" + color + "'", "", "q3_" + q});
      error_figure.panels[j].series.push_back({csv, "t", "median_" + q, name, "lines lw 2", color});
    }
    nees_figure.panels[0].series.push_back({csv, "t", "nees", name, "lines lw 2", color});
    const std::string band = "(" + Number(d.band_high) + ")";
    nees_figure.panels[0].series.push_back({csv, "t", band, "", "lines dt 2 lw 1", color});
    nees_figure.panels[0].series.push_back(
        {csv, "t", "(" + Number(d.band_low) + ")", "", "lines dt 2 lw 1", color});
    // One point per estimator: log10 of its median step time against its relative RMSE.
    const std::string point = "fig_cost_" + std::to_string(e) + ".csv";
    WriteFileAtomically(dir / point, [&](std::ostream& out) {
      out << "log10_step_time_us,relative_rmse\n"
          << Number(std::log10(time_mean)) << ',' << Number(std::sqrt(relative / np)) << '\n';
    });
    cost.panels[0].series.push_back(
        {point, "log10_step_time_us", "relative_rmse", name, "points pt 7 ps 2", color});
  }
  WriteFileAtomically(dir / "fig_cost.csv", [&](std::ostream& out) { out << cost_csv.str(); });
  md << "\nNEES: ε = (ρ̂ − ρ)ᵀ P⁻¹ (ρ̂ − ρ), averaged over the last third of each run, then over "
        "the runs; the band is that of an average of as many χ²("
     << np << ") variables (two-sided 95 %).\n\n";
  if (draw) {
    try {
      RenderFigure(error_figure, dir / "fig_error.png");
      RenderFigure(nees_figure, dir / "fig_nees.png");
      RenderFigure(cost, dir / "fig_cost.png");
      md << "![error](fig_error.png)\n\n![NEES](fig_nees.png)\n\n![cost](fig_cost.png)\n";
    } catch (const std::exception& error) {
      md << "Figures not drawn: " << error.what() << "\n";
    }
  }
  return md.str();
}

void RunStudyCommand(const StudyArguments& a) {
  // Everything is checked before any run and before anything is written.
  StudySpec spec = ReadStudySpec(a.spec);
  if (!a.seeds.empty()) {
    long long from = 0, to = 0;
    ParseSeeds(a.seeds, &from, &to);
    SelectStudySeeds(&spec, from, to);
  }
  if (!a.estimators.empty()) SelectStudyEstimators(&spec, SplitNames(a.estimators));
  const fs::path dir = fs::absolute(a.out);
  std::error_code error;
  if (fs::exists(dir, error) && !fs::is_directory(dir, error)) {
    throw InputError(a.out, 0, 0, "--out: exists and is not a folder");
  }
  const fs::path parent = fs::exists(dir, error) ? dir : dir.parent_path();
  if (!fs::is_directory(parent, error)) {
    throw InputError(a.out, 0, 0, "--out: the folder " + parent.string() + " does not exist");
  }
  if (::access(parent.c_str(), W_OK) != 0) {
    throw InputError(a.out, 0, 0, "--out: " + parent.string() + " is not writable");
  }
  const bool root = StudyMpiIsRoot();
  // --threads 0 (the default): one per core, as `uncertainty`; the runs.csv is the same for any
  // count (the runs are independent and written in their order).
  const int threads = WorkerThreads(a.threads);
  const fs::path scratch =
      fs::temp_directory_path() / ("longhaul-study-" + std::to_string(::getpid()));
  fs::create_directories(scratch);
  if (root) {
    Progress("study", std::to_string(spec.runs()) + " runs (" + std::to_string(spec.data.size()) +
                          " data sets x " + std::to_string(spec.estimators.size()) +
                          " estimators) on " +
                          (StudyMpiSize() > 1 ? std::to_string(StudyMpiSize()) + " MPI ranks"
                                              : std::to_string(threads) + " thread(s)"));
  }
  const auto begin = std::chrono::steady_clock::now();
  auto progress = [](std::size_t done, std::size_t all, const RunScore& s) {
    Progress("study", std::to_string(done) + "/" + std::to_string(all) + " " + s.estimator + " " +
                          s.data + ": " + s.status +
                          (s.message.empty() ? "" : " (" + s.message + ")"));
  };
  std::vector<RunScore> scores;
  if (StudyMpiSize() > 1) {
    scores = RunStudyMpi(spec, scratch, progress);
  } else {
    scores = RunStudy(spec, threads, scratch, progress);
  }
  fs::remove_all(scratch, error);
  if (!root) return;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  fs::create_directories(dir);
  WriteFileAtomically(dir / "runs.csv",
                      [&](std::ostream& out) { out << FormatStudyRuns(spec, scores); });
  // Each run's standard error (a command's) or failure details (a traceback), DIR/runs/<n>.stderr.
  for (const RunScore& s : scores) {
    if (s.stderr_text.empty()) continue;
    fs::create_directories(dir / "runs");
    WriteFileAtomically(dir / "runs" / (std::to_string(s.index) + ".stderr"),
                        [&](std::ostream& out) { out << s.stderr_text; });
  }
  std::vector<EstimatorDigest> digests;
  nlohmann::json summary = {{"spec", a.spec},
                            {"runs", scores.size()},
                            {"threads", threads},
                            {"mpi_ranks", StudyMpiSize()},
                            {"wall_time_s", wall_s},
                            {"estimate", nlohmann::json::array()},
                            {"estimators", SummarizeStudy(spec, scores, &digests)}};
  for (TruckParameter p : spec.estimated) summary["estimate"].push_back(ParameterName(p));
  WriteFileAtomically(dir / "summary.json", [&](std::ostream& out) {
    out << summary.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  });
  const std::string report = WriteReport(spec, digests, dir, !a.no_figures, wall_s,
                                         StudyMpiSize() > 1 ? StudyMpiSize() : threads);
  WriteFileAtomically(dir / "report.md", [&](std::ostream& out) { out << report; });
  int failed = 0;
  for (const RunScore& s : scores) failed += s.status == "ok" ? 0 : 1;
  Progress("study", "wrote " + (dir / "runs.csv").string() + ", summary.json, report.md (" +
                        FormatNumber(wall_s, 4) + " s" +
                        (failed > 0 ? ", " + std::to_string(failed) + " runs not ok" : "") + ")");
  // Exit 1 (everything written) when an estimator has no successful run.
  std::string none;
  for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
    if (!digests[e].ok.empty()) continue;
    none += (none.empty() ? "" : "; ") + spec.estimators[e].name + " (" +
            std::to_string(digests[e].runs) + " runs, first " + digests[e].first_message + ")";
  }
  if (!none.empty()) {
    throw std::runtime_error("study: no successful run of " + none + "; see " +
                             (dir / "runs.csv").string());
  }
}

}  // namespace

void AddStudyCommand(CLI::App& app) {
  auto a = std::make_shared<StudyArguments>();
  CLI::App* command = app.add_subcommand(
      "study",
      "Many estimators over many logs or seeds, scored against the truth (error, NEES, coverage,\n"
      "cost); writes DIR/runs.csv, DIR/summary.json and DIR/report.md with figures. Under\n"
      "mpirun the runs are spread over the ranks.");
  command->add_option("--spec", a->spec, "the study spec (JSON, docs/formats.md)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--out", a->out, "the folder to write")->required();
  command
      ->add_option("--threads", a->threads,
                   "worker threads, 0: one per core (ignored under mpirun -n K > 1)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  command->add_flag("--no-figures", a->no_figures, "skip the gnuplot figures");
  command->add_option("--seeds", a->seeds,
                      "A..B: the constructed data's seeds A to B instead of the spec's");
  command->add_option("--estimators", a->estimators,
                      "a,b: only these of the spec's estimators (in the spec's order)");
  command->callback([a] { RunStudyCommand(*a); });
}

}  // namespace longhaul::apps
