// `longhaul mhe` (moving horizon estimation over a whole log) and `longhaul solve-window` (one
// window solved to convergence): parse, call estimation/, write the outputs.
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "estimation/mhe_runner.h"
#include "estimation/sqp.h"
#include "problems/atomic_file.h"
#include "problems/errors.h"
#include "problems/measurement_log.h"
#include "problems/truck_file.h"
#include "problems/truck_parameters.h"

namespace longhaul::apps {
namespace {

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
};

struct MheArguments : WindowArguments {
  int iterations = 1;
  std::string arrival = "updated";
  std::string kkt = "riccati";
  std::string out;
};

struct SolveWindowArguments : WindowArguments {
  long start = 0;
  std::string kkt = "riccati";
};

void AddWindowOptions(CLI::App* command, WindowArguments* a) {
  command->add_option("--data", a->data, "measurement log (CSV with t,s,v,tau,theta)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--estimate", a->estimate, "parameters to estimate, any subset of C_roll,CdAf,W")
      ->capture_default_str();
  command->add_option("--truck", a->truck, "truck JSON (default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->add_option("--init", a->init,
                      "initial values and arrival means NAME=VAL,... (default: the truck's)");
  command->add_option("--arrival-weight", a->arrival_weight,
                      "q_A: one number for all, or NAME=VAL,... (Table 6.2: 0.5)")
      ->capture_default_str();
  command->add_option("--sigma", a->sigma,
                      "noise deviations s=,v=,tau=,theta= (default Table 6.3: 7, 0.5, 40, 1.7e-3)");
  command->add_option("--horizon", a->horizon, "N, samples in the window after its first")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  command->add_option("--summary", a->summary, "JSON summary to write");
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
  std::vector<std::string> all = {"C_roll", "CdAf", "W"};
  const auto init = ParseNamedValues(a.init, all, "--init");
  setup.initial.resize(np);
  for (int j = 0; j < np; ++j) {
    setup.initial(j) = ParameterField(setup.truck.params, setup.estimated[j]);
  }
  for (const auto& [name, value] : init) {
    bool found = false;
    for (int j = 0; j < np; ++j) {
      if (names[j] == name) {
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
    for (const auto& [name, value] : ParseNamedValues(a.arrival_weight, names, "--arrival-weight")) {
      if (value < 0.0) throw OptionError("--arrival-weight: " + name + " must be non-negative");
      for (int j = 0; j < np; ++j) {
        if (names[j] == name) setup.arrival_weight(j) = value;
      }
    }
  }
  for (const auto& [name, value] : ParseNamedValues(a.sigma, {"s", "v", "tau", "theta"}, "--sigma")) {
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
  nlohmann::json object = nlohmann::json::object();
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    const double value = v(static_cast<int>(j));
    object[ParameterName(estimated[j])] =
        std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
  }
  return object;
}

void WriteJson(const std::string& path, const nlohmann::json& object) {
  WriteFileAtomically(path, [&](std::ostream& out) { out << object.dump(2) << "\n"; });
}

void RunMheCommand(const MheArguments& a) {
  Setup setup = Resolve(a);
  MheOptions options;
  options.estimated = setup.estimated;
  options.horizon = a.horizon;
  options.iterations = a.iterations;
  options.converge = a.solver == "sqp";
  options.arrival = ParseArrivalMode(a.arrival);
  options.arrival_weight = setup.arrival_weight;
  options.initial = setup.initial;
  options.sigma = setup.sigma;
  options.kkt = ParseKktBackend(a.kkt);
  Progress("mhe", "estimating " + a.estimate + " over " + std::to_string(setup.log.rows()) +
                      " samples of " + a.data + " (" + a.solver + ", " + a.kkt + ", N = " +
                      std::to_string(a.horizon) + ")");
  const MheResult result =
      RunMhe(setup.log, setup.truck.params, options, [](std::size_t done, std::size_t all) {
        Progress("mhe", std::to_string(done) + "/" + std::to_string(all) + " windows");
      });
  if (!a.out.empty()) {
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
    std::vector<double> status;
    for (const MheSample& sample : result.samples) status.push_back(sample.status == SolverStatus::kConverged || sample.status == SolverStatus::kMaxIterations ? 0.0 : 1.0);
    table.AddColumn("failed", status);
    WriteLog(a.out, table,
             {"longhaul mhe --data " + a.data + " --estimate " + a.estimate + " --solver " +
                  a.solver + " --kkt " + a.kkt + " --horizon " + std::to_string(a.horizon) +
                  " --arrival " + a.arrival,
              "std_<name> = -1 where the covariance could not be computed; failed = 1 where the "
              "step failed and the last good estimate was kept"});
  }
  if (!a.summary.empty()) {
    const MheSample& last = result.samples.back();
    const TimeStatistics times = StepTimeStatistics(result);
    nlohmann::json summary = {
        {"estimates", NamedValues(setup.estimated, last.estimate)},
        {"std", NamedValues(setup.estimated, last.deviation)},
        {"solver", a.solver},
        {"kkt", a.kkt},
        {"horizon", a.horizon},
        {"iterations", a.iterations},
        {"arrival", a.arrival},
        {"steps", result.samples.size()},
        {"failed_steps", result.failed_steps},
        {"failed_arrival_updates", result.failed_arrival},
        {"step_time_us", {{"median", times.median}, {"p90", times.p90}, {"max", times.max}}},
        {"data", a.data},
    };
    if (!result.first_failure.empty()) summary["first_failure"] = result.first_failure;
    WriteJson(a.summary, summary);
  }
  if (result.failed_steps > 0) {
    Progress("mhe", std::to_string(result.failed_steps) +
                        " windows failed and kept the last good estimate; first: " +
                        result.first_failure);
  }
}

void RunSolveWindow(const SolveWindowArguments& a) {
  Setup setup = Resolve(a);
  if (a.start < 0) throw OptionError("--start must be non-negative");
  MheWindow window(setup.truck.params, setup.estimated, a.horizon, setup.log.dt(), setup.sigma);
  window.SetMeasurements(setup.log, static_cast<std::size_t>(a.start));
  window.SetArrival(ArrivalCost::OnParameters(setup.initial, setup.arrival_weight));
  SqpOptions options;
  options.kkt = ParseKktBackend(a.kkt);
  SqpSolver solver(a.horizon, window.num_parameters(), options);
  MheVariables z = window.InitialGuess();
  const SolverSummary summary = solver.Solve(window, &z);
  ParameterMatrix covariance;
  ParameterVector deviation =
      ParameterVector::Constant(window.num_parameters(), std::numeric_limits<double>::quiet_NaN());
  if (summary.usable() && solver.Covariance(window, z, &covariance) == KktStatus::kOk) {
    deviation = covariance.diagonal().cwiseSqrt();
  }
  Progress("solve-window", summary.BriefReport());
  if (!a.summary.empty()) {
    WriteJson(a.summary, {{"estimates", NamedValues(setup.estimated, z.rho)},
                          {"std", NamedValues(setup.estimated, deviation)},
                          {"objective", summary.final_cost},
                          {"iterations", summary.iterations},
                          {"time_us", summary.time_us},
                          {"converged", summary.converged()},
                          {"status", SolverStatusName(summary.status)},
                          {"max_defect", summary.max_defect},
                          {"solver", a.solver},
                          {"kkt", a.kkt},
                          {"start", a.start},
                          {"horizon", a.horizon}});
  }
  if (!summary.usable()) {
    throw std::runtime_error("the window could not be solved: " + summary.BriefReport());
  }
}

}  // namespace

void AddMheCommand(CLI::App& app) {
  auto a = std::make_shared<MheArguments>();
  a->solver = "rti";
  CLI::App* command = app.add_subcommand(
      "mhe",
      "Moving horizon estimation (3.17) of C_roll, CdAf and/or W over a whole log, by RTI or SQP\n"
      "with a dense, sparse or Riccati KKT solver; writes the estimates and their deviations.");
  AddWindowOptions(command, a.get());
  command->add_option("--solver", a->solver, "rti: --iterations steps per sample; sqp: converge")
      ->check(CLI::IsMember({"rti", "sqp"}))
      ->capture_default_str();
  command->add_option("--iterations", a->iterations, "Gauss-Newton steps per sample (rti)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  command->add_option("--arrival", a->arrival,
                      "fixed: the thesis form; updated: carry the information forward")
      ->check(CLI::IsMember({"fixed", "updated"}))
      ->capture_default_str();
  command->add_option("--kkt", a->kkt, "KKT solver of (3.11)")
      ->check(CLI::IsMember({"dense", "sparse", "riccati"}))
      ->capture_default_str();
  command->add_option("--out", a->out, "CSV of t, each estimate and std_<name>");
  command->callback([a] { RunMheCommand(*a); });
}

void AddSolveWindowCommand(CLI::App& app) {
  auto a = std::make_shared<SolveWindowArguments>();
  a->solver = "sqp";
  CLI::App* command = app.add_subcommand(
      "solve-window", "One MHE window (samples K..K+N) solved to convergence (3.17).");
  AddWindowOptions(command, a.get());
  command->add_option("--start", a->start, "K, the window's first sample")->capture_default_str();
  command->add_option("--solver", a->solver, "sqp: Gauss-Newton SQP with line search")
      ->check(CLI::IsMember({"sqp"}))
      ->capture_default_str();
  command->add_option("--kkt", a->kkt, "KKT solver of (3.11)")
      ->check(CLI::IsMember({"dense", "sparse", "riccati"}))
      ->capture_default_str();
  command->callback([a] { RunSolveWindow(*a); });
}

}  // namespace longhaul::apps
