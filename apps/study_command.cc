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
#include "apps/outputs.h"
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

// "mean ± half" of a 95 % interval, 3 significant digits.
std::string WithInterval(const std::vector<double>& values) {
  double mean, half;
  MeanWithInterval(values, &mean, &half);
  if (!std::isfinite(mean)) return "–";
  return FormatNumber(mean, 3) + (std::isfinite(half) ? " ± " + FormatNumber(half, 2) : "");
}

std::string Unit(TruckParameter p) { return ParameterUnit(p); }

// The tables of docs/results.md: final error with its 95 % interval, σ, within 3σ, NEES with
// its χ² band, 2σ coverage, RMSE and cost, with units.
std::string ReportTables(const StudySpec& spec, const std::vector<EstimatorDigest>& digests) {
  const int np = static_cast<int>(spec.estimated.size());
  std::ostringstream md;
  md << "## Accuracy\n\nFinal error ρ̂ − ρ at the last sample: mean over the ok runs ± the half "
        "width of its 95 % interval (Student t); mean reported σ at the last sample.\n\n"
        "| estimator | method | ok runs |";
  for (TruckParameter p : spec.estimated) {
    md << " final error " << ParameterName(p) << " [" << Unit(p) << "] |";
  }
  for (TruckParameter p : spec.estimated) md << " mean σ " << ParameterName(p) << " |";
  md << "\n|---|---|---|";
  for (int j = 0; j < 2 * np; ++j) md << "---|";
  md << "\n";
  for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
    const EstimatorDigest& d = digests[e];
    md << "| " << spec.estimators[e].name << " | " << spec.estimators[e].method << " | "
       << d.ok.size() << " of " << d.runs << " |";
    for (int j = 0; j < np; ++j) {
      std::vector<double> values;
      for (const RunScore* s : d.ok) values.push_back(s->final_error[j]);
      md << ' ' << WithInterval(values) << " |";
    }
    for (int j = 0; j < np; ++j) {
      std::vector<double> values;
      for (const RunScore* s : d.ok) values.push_back(s->final_std[j]);
      double mean, half;
      MeanWithInterval(values, &mean, &half);
      md << ' ' << FormatNumber(mean, 3) << " |";
    }
    md << "\n";
  }
  md << "\n## Consistency and cost\n\nNEES ε = (ρ̂ − ρ)ᵀ P⁻¹ (ρ̂ − ρ) with the full reported "
        "covariance P, averaged over the last third of each run, then over the runs, against the "
        "two-sided 95 % band of an average of as many χ²("
     << np
     << ") variables; 2σ coverage: the fraction of (sample, parameter) in the last third with "
        "|error| ≤ 2σ; RMSE over the last third; step time: the median per sample (a "
        "`command`'s includes its process start-up: its wall time over its rows).\n\n"
        "| estimator | final error within 3σ | average NEES (last third) [-] | χ² 95 % band | "
        "inside | 2σ coverage |";
  for (TruckParameter p : spec.estimated) {
    md << " RMSE " << ParameterName(p) << " [" << Unit(p) << "] |";
  }
  md << " step time median [µs] |\n|---|---|---|---|---|---|";
  for (int j = 0; j < np; ++j) md << "---|";
  md << "---|\n";
  for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
    const EstimatorDigest& d = digests[e];
    std::vector<double> coverage, times;
    for (const RunScore* s : d.ok) {
      coverage.push_back(100.0 * s->coverage_2sigma);
      times.push_back(s->step_time_median_us);
    }
    md << "| " << spec.estimators[e].name << " | " << FormatNumber(100.0 * d.within_fraction, 3)
       << " % | " << FormatNumber(d.nees_average, 4) << " | [" << FormatNumber(d.band_low, 3)
       << ", " << FormatNumber(d.band_high, 3) << "] | "
       << (d.nees_average >= d.band_low && d.nees_average <= d.band_high ? "yes" : "no") << " | "
       << WithInterval(coverage) << " % |";
    for (int j = 0; j < np; ++j) {
      std::vector<double> values;
      for (const RunScore* s : d.ok) values.push_back(s->rmse_last_third[j]);
      md << ' ' << WithInterval(values) << " |";
    }
    md << ' ' << WithInterval(times) << " |\n";
  }
  return md.str();
}

// Line styles that tell the estimators apart in print (colour, dash, point).
const char* Color(std::size_t e) {
  static const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return kColors[e % 10];
}
std::string Dash(std::size_t e) { return " dt " + std::to_string(1 + e % 5); }
std::string PointType(std::size_t e) {
  static const int kPoints[] = {7, 5, 9, 11, 13, 15, 4, 6, 8, 10};
  return std::to_string(kPoints[e % 10]);
}

// A range [low, high] padded by 8 % (NaN, NaN if no finite value).
void Padded(const std::vector<double>& values, double* low, double* high) {
  *low = *high = NAN;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    *low = std::isfinite(*low) ? std::min(*low, v) : v;
    *high = std::isfinite(*high) ? std::max(*high, v) : v;
  }
  if (!std::isfinite(*low)) return;
  const double pad = *high > *low ? 0.08 * (*high - *low) : 0.1 * std::abs(*low) + 1e-12;
  *low -= pad;
  *high += pad;
}

// The share of the log's first samples left out of the figures' y ranges (the estimators'
// start-up transient: the first sample of the UKF can be 1e3 times the final error).
constexpr double kTransientShare = 0.1;

struct StudyFigures {
  PlotFigure error, nees, cost;
};

// The traces' CSV of each estimator (median and quartiles of the error over the data sets, the
// mean NEES) and the three figures drawn from them.
StudyFigures MakeFigures(const StudySpec& spec, const std::vector<EstimatorDigest>& digests,
                         const fs::path& dir) {
  const int np = static_cast<int>(spec.estimated.size());
  StudyFigures f;
  double t0 = NAN, t1 = NAN;
  for (const EstimatorDigest& d : digests) {
    if (d.ok.empty()) continue;
    t0 = d.ok.front()->trace_t.front();
    t1 = d.ok.front()->trace_t.back();
    break;
  }
  const double from = t0 + kTransientShare * (t1 - t0);
  f.error = {"Error: median over data sets, quartile band",
             "t [s]  (y ranges from t >= " + FormatNumber(from, 3) + " s)",
             {}};
  f.error.print_panel_height_cm = 3.6;
  for (int j = 0; j < np; ++j) {
    const TruckParameter p = spec.estimated[j];
    f.error.panels.push_back(
        {std::string("error ") + ParameterName(p) + " [" + ParameterUnit(p) + "]", {}});
  }
  f.nees = {"Average NEES (log axis), chi2(" + std::to_string(np) + ") band",
            "t [s]",
            {{"average NEES [-]", {}}}};
  f.nees.print_panel_height_cm = 5.0;
  f.nees.panels[0].logscale_y = true;
  f.cost = {"Accuracy against cost",
            "median step time [us] (log axis)",
            {{"relative RMSE, last third [-]", {}}}};
  f.cost.logscale_x = true;
  f.cost.print_panel_height_cm = 5.0;
  std::vector<std::vector<double>> error_range(np);
  std::vector<double> nees_range;
  std::vector<std::pair<double, double>> bands;
  for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
    const EstimatorDigest& d = digests[e];
    const std::string& name = spec.estimators[e].name;
    if (d.ok.empty()) continue;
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
      const double t = d.ok.front()->trace_t[i];
      traces << Number(t) << ',' << Number(nees_mean);
      if (t >= from) nees_range.push_back(nees_mean);
      for (int j = 0; j < np; ++j) {
        std::vector<double> values;
        for (const RunScore* s : d.ok) values.push_back(s->trace_error[j][i]);
        const double q[] = {Quantile(values, 0.25), Quantile(values, 0.5), Quantile(values, 0.75)};
        traces << ',' << Number(q[0]) << ',' << Number(q[1]) << ',' << Number(q[2]);
        if (t >= from) error_range[j].insert(error_range[j].end(), q, q + 3);
      }
      traces << '\n';
    }
    WriteFileAtomically(dir / csv, [&](std::ostream& out) { out << traces.str(); });
    for (int j = 0; j < np; ++j) {
      const std::string q = std::to_string(j);
      f.error.panels[j].series.push_back({csv, "t", "q1_" + q, "",
                                          "filledcurves fs transparent solid 0.15 noborder",
                                          Color(e), "q3_" + q});
      f.error.panels[j].series.push_back(
          {csv, "t", "median_" + q, j + 1 == np ? name : "", "lines lw 1.2" + Dash(e), Color(e)});
    }
    f.nees.panels[0].series.push_back({csv, "t", "nees", name, "lines lw 1.2" + Dash(e), Color(e)});
    if (std::isfinite(d.band_low) &&
        std::find(bands.begin(), bands.end(), std::pair{d.band_low, d.band_high}) == bands.end()) {
      bands.push_back({d.band_low, d.band_high});
      const std::string label = "95 % band, " + std::to_string(d.ok.size()) + " runs";
      f.nees.panels[0].series.push_back({csv, "t", "(" + Number(d.band_low) + ")", "",
                                         "filledcurves fs transparent solid 0.12 noborder",
                                         "#404040", "(" + Number(d.band_high) + ")"});
      f.nees.panels[0].series.push_back(
          {csv, "t", "(" + Number(d.band_low) + ")", label, "lines lw 0.8 dt 3", "#404040"});
      f.nees.panels[0].series.push_back(
          {csv, "t", "(" + Number(d.band_high) + ")", "", "lines lw 0.8 dt 3", "#404040"});
      nees_range.push_back(d.band_low);
      nees_range.push_back(d.band_high);
    }
    // One point per estimator: its median step time [µs] against its relative RMSE.
    const std::string point = "fig_cost_" + std::to_string(e) + ".csv";
    double time_mean, half, relative = 0.0;
    std::vector<double> times;
    for (const RunScore* s : d.ok) times.push_back(s->step_time_median_us);
    MeanWithInterval(times, &time_mean, &half);
    for (int j = 0; j < np; ++j) {
      std::vector<double> values;
      for (const RunScore* s : d.ok) values.push_back(s->rmse_last_third[j]);
      double mean;
      MeanWithInterval(values, &mean, &half);
      relative += std::pow(mean / ParameterField(spec.TruthTruck(), spec.estimated[j]), 2);
    }
    WriteFileAtomically(dir / point, [&](std::ostream& out) {
      out << "step_time_us,relative_rmse,log10_step_time_us\n"
          << Number(time_mean) << ',' << Number(std::sqrt(relative / np)) << ','
          << Number(std::log10(time_mean)) << '\n';
    });
    f.cost.panels[0].series.push_back({point, "step_time_us", "relative_rmse", name,
                                       "points pt " + PointType(e) + " ps 1.2", Color(e)});
  }
  for (int j = 0; j < np; ++j) {
    Padded(error_range[j], &f.error.panels[j].ymin, &f.error.panels[j].ymax);
  }
  double low, high;
  Padded(nees_range, &low, &high);
  std::vector<double> positive;
  for (double v : nees_range) {
    if (std::isfinite(v) && v > 0.0) positive.push_back(v);
  }
  if (!positive.empty()) {
    f.nees.panels[0].ymin = *std::min_element(positive.begin(), positive.end()) / 1.5;
    f.nees.panels[0].ymax = *std::max_element(positive.begin(), positive.end()) * 1.5;
  }
  return f;
}

// The figures' data files and the report; figures drawn by gnuplot (a missing gnuplot is said
// in the report, not an error).
std::string WriteReport(const StudySpec& spec, const std::vector<EstimatorDigest>& digests,
                        const fs::path& dir, bool draw, double wall_s, int threads) {
  std::ostringstream md;
  md << "# Study report\n\nSpec: `" << spec.source.string() << "`; " << spec.data.size()
     << " data sets × " << spec.estimators.size() << " estimators = " << spec.runs() << " runs on "
     << threads << " thread(s), " << FormatNumber(wall_s, 4) << " s. Units: m [kg], C_roll [-], "
     << "CdAf [m²], W [m/s].\n\n"
     << ReportTables(spec, digests) << "\n";
  const StudyFigures figures = MakeFigures(spec, digests, dir);
  if (draw) {
    try {
      for (const auto& [figure, name] : {std::pair{&figures.error, "fig_error"},
                                         {&figures.nees, "fig_nees"},
                                         {&figures.cost, "fig_cost"}}) {
        RenderFigureFormats(*figure, dir / (std::string(name) + ".png"));
      }
      md << "## Figures\n\nEach as PNG (300 dpi), PDF and SVG, 8.5 cm wide (one column) with 8 pt "
            "text; `gnuplot fig_error.gp` (and so on) in this folder redraws all three from the "
            "`fig_*.csv` files beside them. The error panels' y ranges leave out the first "
         << FormatNumber(100 * kTransientShare, 2)
         << " % of the log (the start-up transient).\n\n"
            "![error](fig_error.png)\n\n![NEES](fig_nees.png)\n\n![cost](fig_cost.png)\n";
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
  // A private scratch folder (mkdtemp): never one someone made beforehand, removed when done.
  const ScratchFolder scratch_folder("longhaul-study-");
  const fs::path& scratch = scratch_folder.path();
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
