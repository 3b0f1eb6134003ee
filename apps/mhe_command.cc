// `longhaul mhe` (moving horizon estimation over a whole log), `longhaul solve-window` (one
// window solved to convergence by one back end) and `longhaul compare` (the same window by every
// back end, and one RTI step), and `longhaul estimate` (the MHE or a baseline estimator, issue 13):
// parse, call estimation/, write the outputs.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/size_limits.h"
#include "estimation/baseline_estimators.h"
#include "estimation/information_check.h"
#include "estimation/innovation_check.h"
#include "estimation/mhe_runner.h"
#include "estimation/sqp.h"
#include "estimation/window_solver.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "formats/truck_file.h"
#include "problems/truck_parameters.h"

namespace longhaul::apps {
namespace {

// est.csv holds finite numbers only (it reads back as a log): where the covariance could not be
// computed, std_<name> is -1 and every cov_<a>_<b> this.
constexpr double kUnavailableCovariance = 0.0;

// Options shared by both commands.
struct WindowArguments {
  std::string data;
  std::string estimate = "C_roll,CdAf,W";
  std::string truck;
  std::string init;
  std::string arrival_weight = "0.5";
  std::string sigma;
  std::string solver;
  int horizon = 70;
  std::string summary;
  // Back-end options (Ceres multiple shooting, Ipopt).
  std::string process_noise;
  std::string ipopt_hessian = "exact";
};

struct MheArguments : WindowArguments {
  std::string truck_out;  // the truck file with the final estimates in place (issue 21)
  int iterations = 1;
  std::string arrival = "updated";
  std::string kkt = "riccati";
  std::string out;
  // NAME=VAL,...: σ_rw per √s (mhe: on the updated arrival; ekf, ukf: process noise on ρ).
  std::string random_walk;
};

struct SolveWindowArguments : WindowArguments {
  long start = 0;
  std::string kkt = "riccati";
  int repeat = 1;
};

struct CompareArguments : SolveWindowArguments {
  std::string solvers = "sqp,ceres,ceres-ms,ipopt";
  int rti_repeat = 101;
};

void AddWindowOptions(CLI::App* command, WindowArguments* a) {
  command->add_option("--data", a->data, "measurement log (CSV with t,s,v,tau,theta)")
      ->required()
      ->check(CLI::ExistingFile);
  command
      ->add_option("--estimate", a->estimate,
                   "parameters to estimate, any subset of m,C_roll,CdAf,W (m: the mass [kg])")
      ->capture_default_str();
  command->add_option("--truck", a->truck, "truck JSON (default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->add_option("--init", a->init,
                      "initial values and arrival means NAME=VAL,... (default: the truck's)");
  command
      ->add_option("--arrival-weight", a->arrival_weight,
                   "q_A: one number for all, or NAME=VAL,... (Table 6.2: 0.5)")
      ->capture_default_str();
  command->add_option("--sigma", a->sigma,
                      "noise deviations s=,v=,tau=,theta= (default Table 6.3: 7, 0.5, 40, 1.7e-3)");
  command->add_option("--horizon", a->horizon, "N, samples in the window after its first")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  command->add_option("--summary", a->summary, "JSON summary to write");
  command->add_option("--process-noise", a->process_noise,
                      "ceres-ms: process-noise deviations s=,v= per step (default 1e-3 m, "
                      "1e-4 m/s)");
  command->add_option("--ipopt-hessian", a->ipopt_hessian, "ipopt: Hessian of the Lagrangian")
      ->check(CLI::IsMember({"exact", "gauss-newton", "limited-memory"}))
      ->capture_default_str();
}

// The back ends' options from --process-noise, --ipopt-hessian and --kkt.
WindowSolverOptions ResolveBackends(const WindowArguments& a, const std::string& kkt) {
  WindowSolverOptions options;
  options.sqp.kkt = ParseKktBackend(kkt);
  for (const auto& [name, value] :
       ParseNamedValues(a.process_noise, {"s", "v"}, "--process-noise")) {
    if (!(value > 0.0)) throw OptionError("--process-noise: " + name + " must be positive");
    (name == "s" ? options.ceres.process_noise_s : options.ceres.process_noise_v) = value;
  }
  options.ipopt.hessian = ParseIpoptHessian(a.ipopt_hessian);
  return options;
}

std::vector<std::string> Names(const std::vector<TruckParameter>& parameters) {
  std::vector<std::string> names;
  for (TruckParameter p : parameters) names.push_back(ParameterName(p));
  return names;
}

// The resolved set-up of a window problem.
struct Setup {
  MeasurementLog log;
  TruckFile truck;
  std::vector<TruckParameter> estimated;
  ParameterVector initial;
  ParameterVector arrival_weight;
  NoiseDeviations sigma;
};

Setup Resolve(const WindowArguments& a) {
  Setup setup;
  setup.estimated = ParseParameterList(a.estimate);
  const std::vector<std::string> names = Names(setup.estimated);
  const int np = static_cast<int>(setup.estimated.size());
  setup.truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  // --init: only estimated parameters.
  const auto init = ParseNamedValues(a.init, AllParameterNames(), "--init");
  setup.initial.resize(np);
  for (int j = 0; j < np; ++j) {
    setup.initial(j) = ParameterField(setup.truck.params, setup.estimated[j]);
  }
  for (const auto& [name, value] : init) {
    bool found = false;
    for (int j = 0; j < np; ++j) {
      if (names[j] == name) {
        if (setup.estimated[j] == TruckParameter::kMass && !(value > 0.0)) {
          throw OptionError("--init: the mass m must be positive [kg], not " + FormatNumber(value));
        }
        setup.initial(j) = value;
        found = true;
      }
    }
    if (!found) {
      throw OptionError("--init names " + name + ", which is not estimated (--estimate " +
                        a.estimate + "); set fixed values in the truck file");
    }
  }
  // --arrival-weight: a number, or NAME=VAL per parameter.
  setup.arrival_weight = ParameterVector::Constant(np, 0.5);
  if (a.arrival_weight.find('=') == std::string::npos) {
    char* end = nullptr;
    const double weight = std::strtod(a.arrival_weight.c_str(), &end);
    if (a.arrival_weight.empty() || *end != '\0' || !std::isfinite(weight) || weight < 0.0) {
      throw OptionError("--arrival-weight: '" + a.arrival_weight +
                        "' is neither a non-negative number nor NAME=VAL,...");
    }
    setup.arrival_weight.setConstant(weight);
  } else {
    for (const auto& [name, value] :
         ParseNamedValues(a.arrival_weight, names, "--arrival-weight")) {
      if (value < 0.0) throw OptionError("--arrival-weight: " + name + " must be non-negative");
      for (int j = 0; j < np; ++j) {
        if (names[j] == name) setup.arrival_weight(j) = value;
      }
    }
  }
  for (const auto& [name, value] :
       ParseNamedValues(a.sigma, {"s", "v", "tau", "theta"}, "--sigma")) {
    if (!(value > 0.0)) throw OptionError("--sigma: " + name + " must be positive");
    if (name == "s") setup.sigma.s = value;
    if (name == "v") setup.sigma.v = value;
    if (name == "tau") setup.sigma.tau = value;
    if (name == "theta") setup.sigma.theta = value;
  }
  setup.log = ReadLog(a.data, kTruckEstimationColumns);
  return setup;
}

nlohmann::json NamedValues(const std::vector<TruckParameter>& estimated, const ParameterVector& v) {
  return NamedNumbers(estimated, v, [](TruckParameter p) { return ParameterName(p); });
}

// {"cov_<a>_<b>": value} for a <= b (null where unavailable).
nlohmann::json CovarianceObject(const std::vector<TruckParameter>& estimated,
                                const ParameterMatrix& covariance) {
  nlohmann::json object = nlohmann::json::object();
  const int np = static_cast<int>(estimated.size());
  for (int a = 0; a < np; ++a) {
    for (int b = a; b < np; ++b) {
      object[CovarianceColumnName(estimated[a], estimated[b])] =
          covariance.rows() == np ? JsonNumber(covariance(a, b)) : nlohmann::json(nullptr);
    }
  }
  return object;
}

void WriteJson(const std::string& path, const nlohmann::json& object) {
  WriteFileAtomically(path, [&](std::ostream& out) { out << object.dump(2) << "\n"; });
}

// The estimates CSV (t, each name, std_<name>, failed) and the JSON summary (estimates, std,
// steps, failed steps, step times, plus `keys`) of an MHE or baseline run.
//
// And the check of the stated σ against the log's noise (estimation/innovation_check.h), with the
// final estimates: its ratios in the summary (`innovation_rms_over_sigma`) and a warning on
// stderr for a channel far from 1.
// The truck file of --truck-out: the given one with the final estimates in place (every other
// key, the powertrain included, as given), readable by every --truck.
void WriteEstimatedTruck(const std::string& path, const Setup& setup, const MheResult& result,
                         const models::TruckParams& estimated_truck, const char* command) {
  const MheSample& last = result.samples.back();
  std::string what;
  for (std::size_t j = 0; j < setup.estimated.size(); ++j) {
    const int i = static_cast<int>(j);
    if (!std::isfinite(last.estimate(i))) {
      throw std::runtime_error(std::string("--truck-out: the final estimate of ") +
                               ParameterName(setup.estimated[j]) +
                               " is not finite; nothing was written");
    }
    what += std::string(what.empty() ? "" : ", ") + ParameterName(setup.estimated[j]) + " " +
            FormatNumber(last.estimate(i), 6) + " (std " + FormatNumber(last.deviation(i), 3) + ")";
  }
  TruckFile truck = setup.truck;
  truck.params = estimated_truck;
  truck.description = "longhaul " + std::string(command) + " estimated " + what +
                      (setup.truck.source.empty() ? "" : " from " + setup.truck.source) +
                      (setup.truck.description.empty() ? "" : "; " + setup.truck.description);
  WriteTruck(path, truck);
}

void WriteEstimateOutputs(const char* command, const Setup& setup, const MheResult& result,
                          const std::string& out, const std::string& summary_path,
                          const std::string& provenance, const nlohmann::json& keys,
                          const std::string& truck_out) {
  // A run whose every step failed has no estimate (it exited 0 with null deviations).
  if (!result.samples.empty() && result.failed_steps == static_cast<int>(result.samples.size())) {
    throw std::runtime_error("every one of the " + std::to_string(result.samples.size()) +
                             " steps failed (first: " + result.first_failure +
                             "); no estimate, nothing was written");
  }
  models::TruckParams estimated_truck = setup.truck.params;
  if (!result.samples.empty()) {
    for (std::size_t j = 0; j < setup.estimated.size(); ++j) {
      const double value = result.samples.back().estimate(static_cast<int>(j));
      if (std::isfinite(value)) ParameterField(estimated_truck, setup.estimated[j]) = value;
    }
  }
  const InnovationCheck innovations = CheckInnovations(setup.log, estimated_truck, setup.sigma);
  if (!truck_out.empty() && !result.samples.empty()) {
    WriteEstimatedTruck(truck_out, setup, result, estimated_truck, command);
  }
  // Can the data support the estimate? Its information against the prior's.
  const InformationCheck information =
      result.samples.empty()
          ? InformationCheck{}
          : CheckInformation(result.samples.back().covariance, setup.arrival_weight);
  if (!out.empty()) {
    MeasurementLog table;
    std::vector<double> t;
    for (const MheSample& sample : result.samples) t.push_back(sample.t);
    table.AddColumn("t", t);
    const int np = static_cast<int>(setup.estimated.size());
    for (int j = 0; j < np; ++j) {
      std::vector<double> estimate, deviation;
      for (const MheSample& sample : result.samples) {
        estimate.push_back(sample.estimate(j));
        deviation.push_back(std::isfinite(sample.deviation(j)) ? sample.deviation(j) : -1.0);
      }
      table.AddColumn(ParameterName(setup.estimated[j]), estimate);
      table.AddColumn(std::string("std_") + ParameterName(setup.estimated[j]), deviation);
    }
    // The whole covariance, cov_<a>_<b> for a <= b (NaN where unavailable, as -1 marks σ).
    for (int a = 0; a < np; ++a) {
      for (int b = a; b < np; ++b) {
        std::vector<double> covariance;
        for (const MheSample& sample : result.samples) {
          const bool has = sample.covariance.rows() == np && sample.covariance.cols() == np &&
                           std::isfinite(sample.covariance(a, b));
          covariance.push_back(has ? sample.covariance(a, b) : kUnavailableCovariance);
        }
        table.AddColumn(CovarianceColumnName(setup.estimated[a], setup.estimated[b]), covariance);
      }
    }
    std::vector<double> status;
    for (const MheSample& sample : result.samples)
      status.push_back(sample.status == SolverStatus::kConverged ||
                               sample.status == SolverStatus::kMaxIterations
                           ? 0.0
                           : 1.0);
    table.AddColumn("failed", status);
    WriteLog(out, table,
             {provenance,
              "std_<name> = -1 and cov_<a>_<b> = 0 where the covariance could not be computed; "
              "cov_<a>_<b> (a <= b) is the covariance of the estimates a and b; failed = 1 where "
              "the step failed and the last good estimate was kept"});
  }
  if (!summary_path.empty()) {
    const MheSample& last = result.samples.back();
    const TimeStatistics times = StepTimeStatistics(result);
    nlohmann::json summary = {
        {"estimates", NamedValues(setup.estimated, last.estimate)},
        {"std", NamedValues(setup.estimated, last.deviation)},
        {"covariance", CovarianceObject(setup.estimated, last.covariance)},
        {"steps", result.samples.size()},
        {"failed_steps", result.failed_steps},
        {"failed_arrival_updates", result.failed_arrival},
        {"step_time_us", {{"median", times.median}, {"p90", times.p90}, {"max", times.max}}},
        {"total_time_us", result.total_time_us},
    };
    for (const auto& [key, value] : keys.items()) summary[key] = value;
    if (!result.first_failure.empty()) summary["first_failure"] = result.first_failure;
    summary["innovation_rms_over_sigma"] = {{"s", JsonNumber(innovations.s_ratio)},
                                            {"v", JsonNumber(innovations.v_ratio)}};
    if (information.computed) {
      summary["information_over_prior"] = {
          {"min", information.over_prior},
          {"direction", NamedValues(setup.estimated, information.direction)}};
    }
    WriteJson(summary_path, summary);
  }
  for (const std::string& warning : InnovationWarnings(innovations, setup.sigma)) {
    Progress(command, "warning: " + warning);
  }
  for (const std::string& warning : InformationWarnings(information, Names(setup.estimated))) {
    Progress(command, "warning: " + warning);
  }
}

ParameterVector PerParameter(const std::string& list, const std::vector<TruckParameter>& estimated,
                             double fallback, const std::string& option);

void RunMheCommand(const MheArguments& a) {
  CheckOutputs({{"--out", a.out}, {"--summary", a.summary}, {"--truck-out", a.truck_out}},
               {a.data, a.truck});
  if (a.kkt == "dense" && a.horizon > 0) {
    // The dense KKT matrix of (3.11) and its factors: about four n x n matrices of doubles, n =
    // N(4 + np) + 2 variables and 2N + np(N - 1) constraints (estimation/kkt_layout.cc), np <= 4.
    const double n = static_cast<double>(a.horizon) * (6.0 + 2.0 * kMaxEstimated) + 2.0;
    CheckMemory(4.0 * n * n * 8.0, "--horizon " + std::to_string(a.horizon) + " with --kkt dense",
                "use --kkt riccati or sparse (memory linear in N) or a shorter --horizon");
  }
  Setup setup = Resolve(a);
  MheOptions options;
  options.estimated = setup.estimated;
  options.horizon = a.horizon;
  options.iterations = a.iterations;
  options.converge = a.solver == "sqp";
  if (a.solver != "rti" && a.solver != "sqp") options.window_solver = ParseWindowSolver(a.solver);
  options.window_solver_options = ResolveBackends(a, a.kkt);
  options.arrival = ParseArrivalMode(a.arrival);
  options.arrival_weight = setup.arrival_weight;
  options.initial = setup.initial;
  options.sigma = setup.sigma;
  options.kkt = ParseKktBackend(a.kkt);
  if (!a.random_walk.empty()) {
    options.random_walk = PerParameter(a.random_walk, setup.estimated, 0.0, "--random-walk");
  }
  Progress("mhe", "estimating " + a.estimate + " over " + std::to_string(setup.log.rows()) +
                      " samples of " + a.data + " (" + a.solver + ", " + a.kkt +
                      ", N = " + std::to_string(a.horizon) + ")");
  const MheResult result =
      RunMhe(setup.log, setup.truck.params, options, [](std::size_t done, std::size_t all) {
        Progress("mhe", std::to_string(done) + "/" + std::to_string(all) + " windows");
      });
  nlohmann::json keys = {{"solver", a.solver},   {"kkt", a.kkt},
                         {"horizon", a.horizon}, {"iterations", a.iterations},
                         {"arrival", a.arrival}, {"data", a.data}};
  std::string provenance = "longhaul mhe --data " + a.data + " --estimate " + a.estimate +
                           " --solver " + a.solver + " --kkt " + a.kkt + " --horizon " +
                           std::to_string(a.horizon) + " --arrival " + a.arrival;
  if (!a.random_walk.empty()) {
    keys["random_walk"] = NamedValues(setup.estimated, options.random_walk);
    provenance += " --random-walk " + a.random_walk;
  }
  WriteEstimateOutputs("mhe", setup, result, a.out, a.summary, provenance, keys, a.truck_out);
  if (result.failed_steps > 0) {
    Progress("mhe",
             std::to_string(result.failed_steps) +
                 " windows failed and kept the last good estimate; first: " + result.first_failure);
  }
}

// One window solved by one back end, `repeat` times from the same initial guess.
struct WindowResult {
  SolverSummary summary;        // of the last solve
  MheVariables solution;        // in the window's units (m / kMassUnit)
  ParameterVector estimate;     // the solution's ρ in physical units (kg for m)
  ParameterVector deviation;    // σ from (3.33) at the solution (NaN if unavailable), physical
  double median_time_us = 0.0;  // over the solves
};

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? 0.0 : values[values.size() / 2];
}

WindowResult SolveWindow(const MheWindow& window, WindowSolverKind kind,
                         const WindowSolverOptions& options, int repeat) {
  const int np = window.num_parameters();
  const std::unique_ptr<WindowSolver> solver =
      MakeWindowSolver(kind, window.horizon(), np, options);
  WindowResult result;
  std::vector<double> times;
  for (int r = 0; r < repeat; ++r) {
    result.solution = window.InitialGuess();
    result.summary = solver->Solve(window, &result.solution);
    times.push_back(result.summary.time_us);
    // Bounded by time: the first solve says how long the rest would take.
    if (r == 0) {
      CheckPlannedTime(repeat, 1e-6 * result.summary.time_us, "--repeat",
                       "ask for fewer repetitions");
    }
  }
  result.median_time_us = Median(times);
  result.deviation = ParameterVector::Constant(np, std::numeric_limits<double>::quiet_NaN());
  ParameterMatrix covariance;
  SqpSolver covariance_solver(window.horizon(), np, options.sqp);
  if (result.summary.usable() &&
      covariance_solver.Covariance(window, result.solution, &covariance) == KktStatus::kOk) {
    result.deviation = covariance.diagonal().cwiseSqrt();
  }
  result.estimate = ToPhysicalUnits(window.estimated(), result.solution.rho);
  result.deviation = ToPhysicalUnits(window.estimated(), result.deviation);
  return result;
}

// The `solve-window` object (also each entry of `compare`'s `solvers`).
nlohmann::json WindowObject(const Setup& setup, const SolveWindowArguments& a,
                            WindowSolverKind kind, const WindowResult& r) {
  const SolverSummary& s = r.summary;
  return {{"estimates", NamedValues(setup.estimated, r.estimate)},
          {"std", NamedValues(setup.estimated, r.deviation)},
          {"objective", s.final_cost},
          {"initial_objective", s.initial_cost},
          {"iterations", s.iterations},
          {"time_us", r.median_time_us},
          {"repetitions", a.repeat},
          {"converged", s.converged()},
          {"status", SolverStatusName(s.status)},
          {"message", s.message},
          {"max_defect", s.max_defect},
          {"backend",
           {{"name", s.backend.name},
            {"status_code", s.backend.status_code},
            {"status_text", s.backend.status_text}}},
          {"solver", WindowSolverName(kind)},
          {"kkt", a.kkt},
          {"start", a.start},
          {"horizon", a.horizon}};
}

MheWindow MakeCommandWindow(const Setup& setup, const SolveWindowArguments& a) {
  if (a.start < 0) throw OptionError("--start must be non-negative");
  MheWindow window(setup.truck.params, setup.estimated, a.horizon, setup.log.dt(), setup.sigma);
  window.SetMeasurements(ModelSamples(setup.log), static_cast<std::size_t>(a.start));
  window.SetArrival(ArrivalCost::OnParameters(ToWindowUnits(setup.estimated, setup.initial),
                                              setup.arrival_weight));
  return window;
}

void RunSolveWindow(const SolveWindowArguments& a) {
  CheckOutputs({{"--summary", a.summary}}, {a.data, a.truck});
  Setup setup = Resolve(a);
  const WindowSolverOptions options = ResolveBackends(a, a.kkt);
  const WindowSolverKind kind = ParseWindowSolver(a.solver);
  const MheWindow window = MakeCommandWindow(setup, a);
  const WindowResult result = SolveWindow(window, kind, options, a.repeat);
  Progress("solve-window", result.summary.BriefReport());
  if (!a.summary.empty()) WriteJson(a.summary, WindowObject(setup, a, kind, result));
  if (!result.summary.usable()) {
    CommitOutputs();  // the summary says why (docs/cli.md)
    throw std::runtime_error("the window could not be solved: " + result.summary.BriefReport());
  }
}

void RunCompare(const CompareArguments& a) {
  CheckOutputs({{"--summary", a.summary}}, {a.data, a.truck});
  Setup setup = Resolve(a);
  const WindowSolverOptions options = ResolveBackends(a, a.kkt);
  std::vector<WindowSolverKind> kinds;
  std::stringstream list(a.solvers);
  for (std::string name; std::getline(list, name, ',');) {
    const WindowSolverKind kind = ParseWindowSolver(name);
    if (std::find(kinds.begin(), kinds.end(), kind) != kinds.end()) {
      throw OptionError("--solvers names " + name + " twice");
    }
    kinds.push_back(kind);
  }
  if (kinds.empty()) throw OptionError("--solvers is empty");
  const MheWindow window = MakeCommandWindow(setup, a);

  nlohmann::json solvers = nlohmann::json::object();
  std::map<WindowSolverKind, WindowResult> results;
  std::string failures;
  for (WindowSolverKind kind : kinds) {
    Progress("compare", std::string("solving with ") + WindowSolverName(kind));
    results[kind] = SolveWindow(window, kind, options, a.repeat);
    const SolverSummary& summary = results[kind].summary;
    Progress("compare", summary.BriefReport());
    solvers[WindowSolverName(kind)] = WindowObject(setup, a, kind, results[kind]);
    if (!summary.usable()) {
      failures += std::string(failures.empty() ? "" : ", ") + WindowSolverName(kind) + " (" +
                  SolverStatusName(summary.status) + ")";
    }
  }
  // One RTI step (Section 3.3.1) on the same window from the same initial guess.
  SqpSolver rti(a.horizon, window.num_parameters(), options.sqp);
  std::vector<double> times;
  SolverSummary step;
  for (int r = 0; r < a.rti_repeat; ++r) {
    MheVariables z = window.InitialGuess();
    step = rti.Iterate(window, &z, 1);
    times.push_back(step.time_us);
    if (r == 0) {
      CheckPlannedTime(a.rti_repeat, 1e-6 * step.time_us, "--rti-repeat",
                       "ask for fewer repetitions");
    }
  }
  const double rti_time = Median(times);
  nlohmann::json summary = {{"solvers", solvers},
                            {"rti_step_time_us", rti_time},
                            {"rti_step_repetitions", a.rti_repeat},
                            {"rti_step_status", SolverStatusName(step.status)},
                            {"kkt", a.kkt},
                            {"start", a.start},
                            {"horizon", a.horizon},
                            {"estimate", a.estimate},
                            {"data", a.data}};
  // Each solver's time in RTI steps, and its agreement with the SQP (the reference).
  nlohmann::json ratios = nlohmann::json::object();
  for (WindowSolverKind kind : kinds) {
    ratios[WindowSolverName(kind)] = results[kind].median_time_us / rti_time;
  }
  summary["time_in_rti_steps"] = ratios;
  if (results.count(WindowSolverKind::kSqp) > 0 &&
      results[WindowSolverKind::kSqp].summary.usable()) {
    const WindowResult& reference = results[WindowSolverKind::kSqp];
    nlohmann::json agreement = nlohmann::json::object();
    for (WindowSolverKind kind : kinds) {
      if (kind == WindowSolverKind::kSqp) continue;
      const WindowResult& r = results[kind];
      const double estimates = ((r.solution.rho - reference.solution.rho).cwiseAbs().array() /
                                reference.solution.rho.cwiseAbs().array())
                                   .maxCoeff();
      const double objective = std::abs(r.summary.final_cost - reference.summary.final_cost) /
                               std::abs(reference.summary.final_cost);
      agreement[WindowSolverName(kind)] = {
          {"estimates_max_relative_difference", JsonNumber(estimates)},
          {"objective_relative_difference", JsonNumber(objective)}};
    }
    summary["agreement_with_sqp"] = agreement;
  }
  if (!a.summary.empty()) WriteJson(a.summary, summary);
  Progress("compare", "one RTI step: " + FormatNumber(rti_time, 4) + " us (median of " +
                          std::to_string(a.rti_repeat) + ")");
  if (!failures.empty()) {
    CommitOutputs();  // the summary names the failed solvers (docs/cli.md)
    throw std::runtime_error("the window could not be solved by " + failures);
  }
}

// `longhaul estimate`: the mhe options plus the method and the baselines' own.
struct EstimateArguments : MheArguments {
  std::string method = "mhe";
  double ukf_alpha = 1.0;
  double ukf_beta = 2.0;
  double ukf_kappa = 0.0;
  int rls_window = 50;
  std::string forgetting;
};

// Per-parameter values NAME=VAL of `list` in the order of `estimated`; `fallback` where unnamed.
ParameterVector PerParameter(const std::string& list, const std::vector<TruckParameter>& estimated,
                             double fallback, const std::string& option) {
  const std::vector<std::string> names = Names(estimated);
  ParameterVector values = ParameterVector::Constant(static_cast<int>(estimated.size()), fallback);
  for (const auto& [name, value] : ParseNamedValues(list, names, option)) {
    for (std::size_t j = 0; j < names.size(); ++j) {
      if (names[j] == name) values(static_cast<int>(j)) = value;
    }
  }
  return values;
}

void RunEstimateCommand(const EstimateArguments& a, const CLI::App& command) {
  const EstimatorMethod method = ParseEstimatorMethod(a.method);
  // Options that would do nothing with this method are usage errors.
  auto reject = [&](const char* option, bool applies) {
    if (command.count(option) > 0 && !applies) {
      throw OptionError(std::string(option) + " does not apply to --method " + a.method);
    }
  };
  const bool kalman = method == EstimatorMethod::kEkf || method == EstimatorMethod::kUkf;
  const bool mhe = method == EstimatorMethod::kMhe;
  const bool batch = method == EstimatorMethod::kBatch;
  reject("--iterations", mhe);
  reject("--arrival", mhe);
  reject("--horizon", mhe);
  reject("--solver", mhe || batch);
  reject("--kkt", mhe || batch);
  reject("--process-noise", mhe || batch);
  reject("--ipopt-hessian", mhe || batch);
  reject("--random-walk", kalman || mhe);
  reject("--ukf-alpha", method == EstimatorMethod::kUkf);
  reject("--ukf-beta", method == EstimatorMethod::kUkf);
  reject("--ukf-kappa", method == EstimatorMethod::kUkf);
  reject("--rls-window", method == EstimatorMethod::kRls);
  reject("--forgetting", method == EstimatorMethod::kRls);
  if (batch && command.count("--solver") > 0 && a.solver == "rti") {
    throw OptionError(
        "--solver rti does not apply to --method batch (sqp, ceres, ceres-ms, ipopt)");
  }
  CheckOutputs({{"--out", a.out}, {"--summary", a.summary}, {"--truck-out", a.truck_out}},
               {a.data, a.truck});
  if (mhe) {
    RunMheCommand(a);
    return;
  }
  Setup setup = Resolve(a);
  EstimatorConfig config;
  config.method = method;
  config.SetCommon(setup.estimated, setup.initial, setup.arrival_weight, setup.sigma);
  config.kalman.random_walk = PerParameter(a.random_walk, setup.estimated, 0.0, "--random-walk");
  config.kalman.alpha = a.ukf_alpha;
  config.kalman.beta = a.ukf_beta;
  config.kalman.kappa = a.ukf_kappa;
  config.rls.window = a.rls_window;
  config.rls.forgetting = PerParameter(a.forgetting, setup.estimated, 1.0, "--forgetting");
  const std::string solver = command.count("--solver") > 0 ? a.solver : "sqp";
  if (method == EstimatorMethod::kBatch) {
    config.batch.solver = ParseWindowSolver(solver);
    config.batch.solver_options = ResolveBackends(a, a.kkt);
  }
  std::string why;
  const bool valid = kalman                            ? config.kalman.IsValid(&why)
                     : method == EstimatorMethod::kRls ? config.rls.IsValid(&why)
                                                       : config.batch.IsValid(&why);
  if (!valid) throw OptionError("--method " + a.method + ": " + why);
  Progress("estimate", "estimating " + a.estimate + " over " + std::to_string(setup.log.rows()) +
                           " samples of " + a.data + " (" + a.method + ")");
  const MheResult result = RunEstimator(config, setup.log, setup.truck.params);
  nlohmann::json keys = {{"method", a.method}, {"data", a.data}};
  std::string provenance =
      "longhaul estimate --method " + a.method + " --data " + a.data + " --estimate " + a.estimate;
  if (method == EstimatorMethod::kBatch) {
    keys["solver"] = solver;
    keys["kkt"] = a.kkt;
    keys["horizon"] = setup.log.rows() - 1;
    provenance += " --solver " + solver;
  }
  if (method == EstimatorMethod::kUkf) {
    keys["ukf"] = {{"alpha", a.ukf_alpha}, {"beta", a.ukf_beta}, {"kappa", a.ukf_kappa}};
  }
  if (method == EstimatorMethod::kRls) {
    keys["rls_window"] = a.rls_window;
    keys["forgetting"] = NamedValues(setup.estimated, config.rls.forgetting);
  }
  if (kalman) keys["random_walk"] = NamedValues(setup.estimated, config.kalman.random_walk);
  WriteEstimateOutputs("estimate", setup, result, a.out, a.summary, provenance, keys, a.truck_out);
  if (result.failed_steps > 0) {
    Progress("estimate",
             std::to_string(result.failed_steps) +
                 " steps failed and kept the last good estimate; first: " + result.first_failure);
  }
}

}  // namespace

void AddMheCommand(CLI::App& app) {
  auto a = std::make_shared<MheArguments>();
  a->solver = "rti";
  CLI::App* command = app.add_subcommand(
      "mhe",
      "Moving horizon estimation (3.17) of C_roll, CdAf and/or W over a whole log, by RTI or SQP\n"
      "with a dense, sparse or Riccati KKT solver, or by Ceres or Ipopt; writes the estimates\n"
      "and their deviations.");
  AddWindowOptions(command, a.get());
  command
      ->add_option("--solver", a->solver,
                   "rti: --iterations steps per sample; sqp, ceres, ceres-ms, ipopt: each "
                   "window to convergence")
      ->check(CLI::IsMember({"rti", "sqp", "ceres", "ceres-ms", "ipopt"}))
      ->capture_default_str();
  command->add_option("--iterations", a->iterations, "Gauss-Newton steps per sample (rti)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  command
      ->add_option("--arrival", a->arrival,
                   "fixed: the thesis form; updated: carry the information forward")
      ->check(CLI::IsMember({"fixed", "updated"}))
      ->capture_default_str();
  command->add_option("--kkt", a->kkt, "KKT solver of (3.11) (and of the covariance)")
      ->check(CLI::IsMember({"dense", "sparse", "riccati"}))
      ->capture_default_str();
  command->add_option("--out", a->out, "CSV of t, each estimate and std_<name>");
  command->add_option("--truck-out", a->truck_out,
                      "the truck file with the final estimates in place (JSON, for any --truck)");
  command->add_option("--random-walk", a->random_walk,
                      "random-walk deviations of the parameters NAME=VAL,... per sqrt(s) on the "
                      "updated arrival (default 0: constant)");
  command->callback([a] { RunMheCommand(*a); });
}

void AddSolveWindowCommand(CLI::App& app) {
  auto a = std::make_shared<SolveWindowArguments>();
  a->solver = "sqp";
  CLI::App* command = app.add_subcommand(
      "solve-window", "One MHE window (samples K..K+N) solved to convergence (3.17).");
  AddWindowOptions(command, a.get());
  command->add_option("--start", a->start, "K, the window's first sample")->capture_default_str();
  command
      ->add_option("--solver", a->solver,
                   "sqp: Gauss-Newton SQP; ceres: single shooting; ceres-ms: multiple "
                   "shooting with process noise; ipopt: the full NLP")
      ->check(CLI::IsMember({"sqp", "ceres", "ceres-ms", "ipopt"}))
      ->capture_default_str();
  command->add_option("--kkt", a->kkt, "KKT solver of (3.11) (sqp, and the covariance)")
      ->check(CLI::IsMember({"dense", "sparse", "riccati"}))
      ->capture_default_str();
  command->add_option("--repeat", a->repeat, "solve this many times; time_us is the median")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  command->callback([a] { RunSolveWindow(*a); });
}

void AddCompareCommand(CLI::App& app) {
  auto a = std::make_shared<CompareArguments>();
  a->solver = "sqp";
  CLI::App* command = app.add_subcommand(
      "compare",
      "One MHE window (samples K..K+N) solved to convergence by every back end (SQP, Ceres\n"
      "single and multiple shooting, Ipopt), and one RTI step timed on it.");
  AddWindowOptions(command, a.get());
  command->add_option("--start", a->start, "K, the window's first sample")->capture_default_str();
  command->add_option("--solvers", a->solvers, "the back ends, comma separated")
      ->capture_default_str();
  command->add_option("--kkt", a->kkt, "KKT solver of (3.11) (sqp, RTI, covariance)")
      ->check(CLI::IsMember({"dense", "sparse", "riccati"}))
      ->capture_default_str();
  command->add_option("--repeat", a->repeat, "solves per back end; time_us is the median")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  command
      ->add_option("--rti-repeat", a->rti_repeat, "RTI steps timed; rti_step_time_us is the median")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  command->callback([a] { RunCompare(*a); });
}

void AddEstimateCommand(CLI::App& app) {
  auto a = std::make_shared<EstimateArguments>();
  a->solver = "rti";
  CLI::App* command = app.add_subcommand(
      "estimate",
      "One estimator over a whole log: the MHE (as `mhe`) or a baseline: EKF, UKF, RLS with\n"
      "forgetting, or the batch (full-information) MAP estimate; writes the estimates and their\n"
      "deviations in the columns of `mhe`.");
  AddWindowOptions(command, a.get());
  command->add_option("--method", a->method, "mhe, ekf, ukf, rls or batch")
      ->check(CLI::IsMember({"mhe", "ekf", "ukf", "rls", "batch"}))
      ->capture_default_str();
  command
      ->add_option("--solver", a->solver,
                   "mhe: rti, sqp, ceres, ceres-ms, ipopt (default rti); batch: sqp, ceres, "
                   "ceres-ms, ipopt (default sqp)")
      ->check(CLI::IsMember({"rti", "sqp", "ceres", "ceres-ms", "ipopt"}));
  command->add_option("--iterations", a->iterations, "mhe: Gauss-Newton steps per sample (rti)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  command->add_option("--arrival", a->arrival, "mhe: fixed or updated")
      ->check(CLI::IsMember({"fixed", "updated"}))
      ->capture_default_str();
  command->add_option("--kkt", a->kkt, "mhe, batch: KKT solver of (3.11) and the covariance")
      ->check(CLI::IsMember({"dense", "sparse", "riccati"}))
      ->capture_default_str();
  command->add_option("--random-walk", a->random_walk,
                      "ekf, ukf, mhe: random-walk deviations of the parameters NAME=VAL,... per "
                      "sqrt(s) (default 0: constant; mhe: on the updated arrival)");
  command->add_option("--ukf-alpha", a->ukf_alpha, "ukf: sigma-point spread alpha in (0, 1]")
      ->capture_default_str();
  command->add_option("--ukf-beta", a->ukf_beta, "ukf: beta (2: Gaussian)")->capture_default_str();
  command->add_option("--ukf-kappa", a->ukf_kappa, "ukf: kappa")->capture_default_str();
  command->add_option("--rls-window", a->rls_window, "rls: samples L per regression row")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  command->add_option("--forgetting", a->forgetting,
                      "rls: forgetting factors NAME=VAL,... in (0, 1] (default 1)");
  command->add_option("--out", a->out, "CSV of t, each estimate and std_<name>");
  command->add_option("--truck-out", a->truck_out,
                      "the truck file with the final estimates in place (JSON, for any --truck)");
  command->callback([a, command] { RunEstimateCommand(*a, *command); });
}

}  // namespace longhaul::apps
