// `longhaul driver-mhe`: closed-loop identification of driver model #2 (Section 4.2.2) by moving
// horizon estimation over a whole log, the thesis method or the augmented one.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "estimation/driver_mhe.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "formats/truck_file.h"
#include "problems/truck_parameters.h"

namespace longhaul::apps {
namespace {

struct DriverMheArguments {
  std::string data;
  std::string truck;
  std::string method = "augmented";
  std::string init;
  // Fixed values of the gains not named in --init (defaults: models/driver.h, Fig. 6.20).
  double Kp = models::DriverParams{}.Kp;
  double Ki = models::DriverParams{}.Ki;
  double Kb = 1.0;
  bool Kp_given = false, Ki_given = false, Kb_given = false;
  double pmax = 3.5e5;
  // a of (4.17): 2e-4 1/W leaves the loop's gain within 0.1 % of the hard limit's wherever the
  // power is 30 kW or more inside p_max (1 − slope ≈ (2/3π)/(a·d)³ at a distance d from a
  // limit), as a real, hard limit is. The thesis's 5e-6 (Fig. 4.6) lowers it by 6 % even at
  // p = 0 with p_max = 350 kW; the Fig. 6.19 data are made with it (construct --kind driver2).
  double smoothness = 2e-4;
  int horizon = 50;
  int iterations = 1;
  std::string solver = "rti";
  std::string arrival;  // default: by method
  std::string sigma;
  double prior_std = 0.2;
  double drift = 0.0;
  double speed_floor = 1.0;
  std::string out;
  std::string summary;
};

nlohmann::json Named(const std::vector<DriverParameter>& estimated, const ParameterVector& v) {
  return NamedNumbers(estimated, v, [](DriverParameter p) { return DriverParameterName(p); });
}

// The run's full command line, for the output's provenance.
std::string CommandLine(const DriverMheArguments& a) {
  std::string line = "longhaul driver-mhe --data " + a.data;
  if (!a.truck.empty()) line += " --truck " + a.truck;
  line += " --method " + a.method + " --init " + a.init + " --Kp " + FormatNumber(a.Kp) + " --Ki " +
          FormatNumber(a.Ki) + " --Kb " + FormatNumber(a.Kb) + " --pmax " + FormatNumber(a.pmax) +
          " --smoothness " + FormatNumber(a.smoothness) + " --horizon " +
          std::to_string(a.horizon) + " --iterations " + std::to_string(a.iterations) +
          " --solver " + a.solver;
  if (!a.arrival.empty()) line += " --arrival " + a.arrival;
  if (!a.sigma.empty()) line += " --sigma " + a.sigma;
  line += " --prior-std " + FormatNumber(a.prior_std) + " --drift " + FormatNumber(a.drift) +
          " --speed-floor " + FormatNumber(a.speed_floor);
  return line;
}

DriverMheOptions Resolve(const DriverMheArguments& a) {
  DriverMheOptions options;
  options.method = ParseDriverMheMethod(a.method);
  options.initial.Kp = a.Kp;
  options.initial.Ki = a.Ki;
  options.initial.Kb = a.Kb;
  options.initial.pmax = a.pmax;
  options.initial.smoothness = a.smoothness;
  options.estimated.clear();
  const auto init = ParseNamedValues(a.init, {"Kp", "Ki", "Kb"}, "--init");
  if (init.empty()) {
    throw OptionError(
        "--init: name the parameters to estimate with their initial values, e.g. "
        "Kp=6.8e5,Ki=2.3e5");
  }
  for (const char* name : {"Kp", "Ki", "Kb"}) {  // estimated in this order
    const auto found = init.find(name);
    if (found == init.end()) continue;
    const double value = found->second;
    if (!(value > 0.0)) throw OptionError(std::string("--init: ") + name + " must be positive");
    const DriverParameter parameter = ParseDriverParameter(name);
    const bool fixed_too = (parameter == DriverParameter::kKp && a.Kp_given) ||
                           (parameter == DriverParameter::kKi && a.Ki_given) ||
                           (parameter == DriverParameter::kKb && a.Kb_given);
    if (fixed_too) {
      throw OptionError(std::string("--init names ") + name + ", so it is estimated: drop --" +
                        name + " (the fixed value)");
    }
    options.estimated.push_back(parameter);
    DriverParameterField(options.initial, parameter) = value;
  }
  for (const auto& [name, value] :
       ParseNamedValues(a.sigma, {"s", "v", "p", "vref", "theta", "I"}, "--sigma")) {
    if (!(value > 0.0)) throw OptionError("--sigma: " + name + " must be positive");
    double* field = name == "s"       ? &options.sigma.s
                    : name == "v"     ? &options.sigma.v
                    : name == "p"     ? &options.sigma.p
                    : name == "vref"  ? &options.sigma.vref
                    : name == "theta" ? &options.sigma.theta
                                      : &options.sigma.I;
    *field = value;
  }
  options.horizon = a.horizon;
  options.iterations = a.iterations;
  options.converge = a.solver == "sqp";
  if (!a.arrival.empty()) {
    options.arrival_given = true;
    options.arrival =
        a.arrival == "fixed" ? DriverArrivalMode::kFixed : DriverArrivalMode::kUpdated;
  }
  options.prior_relative_std = a.prior_std;
  options.parameter_drift = a.drift;
  options.speed_floor = a.speed_floor;
  return options;
}

// A run in which no window was solved has no estimate: exit 1 with the reason, nothing written
// (it exited 0 with the initial values as "estimates").
void RequireASolvedWindow(const DriverMheResult& result, const DriverMheArguments& a) {
  const int windows = static_cast<int>(result.samples.size());
  if (windows == 0 || result.skipped_windows + result.failed_steps < windows) return;
  if (result.skipped_windows == windows) {
    throw std::runtime_error("every one of the " + std::to_string(windows) +
                             " windows was skipped: the measured speed of " + a.data +
                             " stays below --speed-floor " + FormatNumber(a.speed_floor) +
                             " m/s; no estimate, nothing was written");
  }
  throw std::runtime_error("no window was solved (" + std::to_string(result.failed_steps) +
                           " failed, " + std::to_string(result.skipped_windows) +
                           " skipped; first failure: " + result.first_failure +
                           "); no estimate, nothing was written");
}

void Run(const DriverMheArguments& a) {
  CheckOutputs({{"--out", a.out}, {"--summary", a.summary}}, {a.data, a.truck});
  const DriverMheOptions options = Resolve(a);
  if (a.solver == "sqp" && a.iterations != 1) {
    throw OptionError(
        "--iterations is the RTI's steps per sample; --solver sqp iterates to "
        "convergence: drop one of them");
  }
  if (a.drift > 0.0 && (a.arrival == "fixed" || (a.arrival.empty() && a.method == "thesis"))) {
    throw OptionError("--drift acts on the updated arrival only; add --arrival updated");
  }
  const TruckFile truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  const MeasurementLog log = ReadLog(a.data, {"t", "s", "v", "p", "vref", "theta"});
  std::string names;
  for (DriverParameter p : options.estimated) {
    names += (names.empty() ? "" : ",") + std::string(DriverParameterName(p));
  }
  Progress("driver-mhe", "estimating " + names + " over " + std::to_string(log.rows()) +
                             " samples of " + a.data + " (" + a.method + ", " + a.solver +
                             ", N = " + std::to_string(a.horizon) + ")");
  const DriverMheResult result =
      RunDriverMhe(log, truck.params, options, [](std::size_t done, std::size_t all) {
        Progress("driver-mhe", std::to_string(done) + "/" + std::to_string(all) + " windows");
      });
  RequireASolvedWindow(result, a);
  const int np = static_cast<int>(options.estimated.size());
  if (!a.out.empty()) {
    MeasurementLog table;
    std::vector<double> t, integrator, failed, skipped;
    for (const DriverMheSample& sample : result.samples) {
      t.push_back(sample.t);
      integrator.push_back(std::isfinite(sample.integrator) ? sample.integrator : 0.0);
      skipped.push_back(sample.skipped ? 1.0 : 0.0);
      const bool usable = sample.status == SolverStatus::kConverged ||
                          sample.status == SolverStatus::kMaxIterations;
      failed.push_back(!sample.skipped && !usable ? 1.0 : 0.0);
    }
    table.AddColumn("t", t);
    for (int j = 0; j < np; ++j) {
      std::vector<double> estimate, deviation;
      for (const DriverMheSample& sample : result.samples) {
        estimate.push_back(sample.estimate(j));
        deviation.push_back(std::isfinite(sample.deviation(j)) ? sample.deviation(j) : -1.0);
      }
      const std::string name = DriverParameterName(options.estimated[j]);
      table.AddColumn(name, estimate);
      table.AddColumn("std_" + name, deviation);
    }
    table.AddColumn("I", integrator);
    table.AddColumn("failed", failed);
    table.AddColumn("skipped", skipped);
    WriteLog(
        a.out, table,
        {CommandLine(a),
         "I = the integrator state at the window's end [W]; std_<name> = -1 where the "
         "covariance could not be computed; failed = 1 where the step failed and the last "
         "good estimate was kept; skipped = 1 where the measured speed fell below --speed-floor"});
  }
  const DriverMheSample& last = result.samples.back();
  if (!a.summary.empty()) {
    const TimeStatistics times = result.StepTimes();
    nlohmann::json summary = {
        {"estimates", Named(options.estimated, last.estimate)},
        {"std", Named(options.estimated, last.deviation)},
        {"converged", result.converged},
        {"method", a.method},
        {"solver", a.solver},
        {"horizon", a.horizon},
        {"steps", result.samples.size()},
        {"failed_steps", result.failed_steps},
        {"failed_arrival_updates", result.failed_arrival},
        {"skipped_windows", result.skipped_windows},
        {"final_integrator_W", last.integrator},
        {"step_time_us", {{"median", times.median}, {"p90", times.p90}, {"max", times.max}}},
        {"data", a.data},
        {"command", CommandLine(a)},
    };
    // The fit's whitened residuals per channel (near 1 where the stated σ fits the data).
    nlohmann::json residuals = nlohmann::json::object();
    const auto channels = DriverMheResidualNames(options.method);
    for (std::size_t c = 0; c < channels.size(); ++c) {
      residuals[channels[c]] = result.residual_rms[c];
    }
    summary["residual_rms_over_sigma"] = residuals;
    if (!result.first_failure.empty()) summary["first_failure"] = result.first_failure;
    WriteFileAtomically(a.summary, [&](std::ostream& out) { out << summary.dump(2) << "\n"; });
  }
  std::string final_line;
  for (int j = 0; j < np; ++j) {
    final_line += std::string(j == 0 ? "" : ", ") + DriverParameterName(options.estimated[j]) +
                  " " + FormatNumber(last.estimate(j), 6) + " ± " +
                  FormatNumber(last.deviation(j), 2);
  }
  Progress("driver-mhe", final_line + (result.converged ? " (settled)" : " (not settled)"));
  if (result.skipped_windows > 0) {
    Progress("driver-mhe", std::to_string(result.skipped_windows) +
                               " windows came below the speed floor and were skipped");
  }
  for (const std::string& warning : DriverMheResidualWarnings(result, options)) {
    Progress("driver-mhe", "warning: " + warning);
  }
  if (result.failed_steps > 0) {
    Progress("driver-mhe",
             std::to_string(result.failed_steps) +
                 " windows failed and kept the last good estimate; first: " + result.first_failure);
  }
}

}  // namespace

void AddDriverMheCommand(CLI::App& app) {
  auto a = std::make_shared<DriverMheArguments>();
  CLI::App* command = app.add_subcommand(
      "driver-mhe",
      "Closed-loop identification of driver model #2 (4.18) by moving horizon estimation:\n"
      "--method thesis, the thesis's constructed integrator measurement (4.19)-(4.23), or\n"
      "augmented, the integrator an unmeasured state and the wheel power measured (Section 7.4).");
  command->add_option("--data", a->data, "log with t, s, v, p, vref, theta")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--truck", a->truck, "truck JSON (default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->add_option("--method", a->method, "thesis or augmented")
      ->check(CLI::IsMember({"thesis", "augmented"}))
      ->capture_default_str();
  command
      ->add_option("--init", a->init,
                   "the parameters to estimate and their initial values, NAME=VAL,... of "
                   "Kp, Ki, Kb")
      ->required();
  command->add_option("--Kp", a->Kp, "proportional gain K_p [W s/m] when it is not estimated")
      ->check(CLI::PositiveNumber)
      ->each([a](const std::string&) { a->Kp_given = true; })
      ->capture_default_str();
  command->add_option("--Ki", a->Ki, "integral gain K_i [W/m per s] when it is not estimated")
      ->check(CLI::PositiveNumber)
      ->each([a](const std::string&) { a->Ki_given = true; })
      ->capture_default_str();
  command->add_option("--Kb", a->Kb, "back-calculation gain K_b [s] when it is not estimated")
      ->check(CLI::PositiveNumber)
      ->each([a](const std::string&) { a->Kb_given = true; })
      ->capture_default_str();
  command->add_option("--pmax", a->pmax, "power limit p_max [W]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command
      ->add_option("--smoothness", a->smoothness,
                   "a of the smooth saturation (4.17) [1/W]; the default is near a hard limit "
                   "(the loop's gain within 0.1 % of it 30 kW or more inside p_max); the "
                   "thesis's 5e-6 (Fig. 4.6, the data of construct --kind driver2) changes the "
                   "gain by 6 % even at p = 0")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command->add_option("--horizon", a->horizon, "N, samples in the window after its first")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  command->add_option("--iterations", a->iterations, "rti: Gauss-Newton steps per sample")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  command->add_option("--solver", a->solver, "rti (one step per sample) or sqp (to convergence)")
      ->check(CLI::IsMember({"rti", "sqp"}))
      ->capture_default_str();
  command
      ->add_option("--arrival", a->arrival,
                   "updated or fixed (default: updated for augmented, fixed for thesis)")
      ->check(CLI::IsMember({"updated", "fixed"}));
  command->add_option("--sigma", a->sigma,
                      "measurement deviations s=,v=,p=,vref=,theta=,I= (defaults 7 m, 0.5 m/s, "
                      "2000 W, 0.01 m/s, 1.7e-3 rad, 2000 W)");
  command
      ->add_option("--prior-std", a->prior_std,
                   "σ of the first prior on each parameter, relative to its initial value")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command
      ->add_option("--drift", a->drift,
                   "random walk of the parameters per sample, relative (updated arrival)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command
      ->add_option("--speed-floor", a->speed_floor,
                   "windows with a measured speed below this are skipped [m/s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command->add_option("--out", a->out, "estimates over time (CSV: t, each name, std_<name>, I)");
  command->add_option("--summary", a->summary, "JSON summary (keys estimates, converged)");
  command->callback([a] { Run(*a); });
}

}  // namespace longhaul::apps
