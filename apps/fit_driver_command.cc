// `longhaul fit-driver`: the open-loop fit of driver model #1 (4.11) on a log with t, v, p, vref.
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "estimation/driver_fit.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "problems/driver_data.h"

namespace longhaul::apps {
namespace {

struct FitDriverArguments {
  std::string data;
  std::optional<double> from;  // not given: from the log's start
  std::optional<double> to;    // not given: to the log's end
  double pmax = 3.5e5;
  double margin = 6000.0;
  std::string huber = "auto";
  bool single_offset = false;
  double speed_noise = 0.0;
  std::string summary;
};

void Run(const FitDriverArguments& a) {
  CheckOutputs({{"--summary", a.summary}}, {a.data});
  if (a.from && a.to && !(*a.from < *a.to)) {
    throw OptionError("--from " + FormatNumber(*a.from) + " s must be before --to " +
                      FormatNumber(*a.to) + " s");
  }
  const MeasurementLog log = ReadLog(a.data, {"t", "v", "p", "vref"});
  // The range must hold samples of the log: a range beside it fitted nothing (or, before issue
  // 25, silently the whole log).
  const std::vector<double>& t = log.Column("t");
  const double from = a.from.value_or(-std::numeric_limits<double>::infinity());
  const double to = a.to.value_or(std::numeric_limits<double>::infinity());
  if (from > t.back() || to < t.front()) {
    throw InputError(a.data, 0, 0,
                     "the fit range --from/--to " + FormatNumber(from) + " to " + FormatNumber(to) +
                         " s holds no sample of the log, which runs from " +
                         FormatNumber(t.front()) + " to " + FormatNumber(t.back()) + " s");
  }
  const DriverFitData data = PrepareDriverFit(log, a.pmax, a.margin, from, to);
  DriverFitOptions options;
  options.single_offset = a.single_offset;
  if (a.huber == "none") {
    options.robust = false;
  } else if (a.huber != "auto") {
    char* end = nullptr;
    options.huber_scale = std::strtod(a.huber.c_str(), &end);
    if (*end != '\0' || !(options.huber_scale > 0.0)) {
      throw OptionError("--huber: '" + a.huber +
                        "' is not a positive scale in W, 'auto' or 'none'");
    }
  }
  if (a.speed_noise > 0.0) {
    if (options.robust) {
      throw OptionError("--speed-noise corrects the least-squares fit: add --huber none");
    }
    options.speed_noise = a.speed_noise;
  }
  for (const std::string& warning : PowerLimitWarnings(data, a.pmax, a.margin)) {
    Progress("fit-driver", "warning: " + warning);
  }
  const DriverFitResult fit = FitDriver(data, options);
  Progress("fit-driver", fit.summary.BriefReport() + "; Kp " + FormatNumber(fit.Kp, 6) + ", Ki " +
                             FormatNumber(fit.Ki, 6) + ", I0 " + FormatNumber(fit.I0, 6));
  if (!a.summary.empty()) {
    const nlohmann::json summary = {
        {"Kp", fit.Kp},
        {"Ki", fit.Ki},
        {"I0", fit.I0},
        {"cost", fit.cost},
        {"rms_W", fit.rms},
        {"huber_scale_W", fit.huber_scale},
        {"fitted_samples", fit.fitted_samples},
        {"saturated_samples", fit.saturated_samples},
        {"integrator_offsets", fit.offsets},
        {"status", SolverStatusName(fit.summary.status)},
        {"converged", fit.summary.converged()},
        {"time_us", fit.summary.time_us},
        {"from", data.first_time},
        {"data", a.data},
    };
    WriteFileAtomically(a.summary, [&](std::ostream& out) { out << summary.dump(2) << "\n"; });
  }
  if (!fit.summary.usable()) {
    CommitOutputs();  // the summary's status says why
    throw std::runtime_error("the driver fit failed: " + fit.summary.BriefReport());
  }
}

}  // namespace

void AddFitDriverCommand(CLI::App& app) {
  auto a = std::make_shared<FitDriverArguments>();
  CLI::App* command = app.add_subcommand(
      "fit-driver",
      "Open-loop fit (4.11) of driver model #1: K_p, K_i and I_0 from the measured wheel power,\n"
      "with the Huber penalty (4.12), the saturated samples masked (4.8), (4.10).");
  command->add_option("--data", a->data, "log with t, v, p, vref")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--from", a->from,
                      "first time of the fit range [s] (default: the whole log)");
  command->add_option("--to", a->to, "last time of the fit range [s]");
  command->add_option("--pmax", a->pmax, "power limit p_max [W]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command
      ->add_option("--margin", a->margin,
                   "a sample is saturated where |p| ≥ pmax − margin [W] (3 × the power noise)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command
      ->add_option("--huber", a->huber,
                   "Huber scale a [W], 'auto' (1.345 × the robust residual spread) or 'none'")
      ->capture_default_str();
  command->add_flag("--single-offset", a->single_offset,
                    "one I_0 for the whole range (the thesis form) instead of one per segment");
  command
      ->add_option("--speed-noise", a->speed_noise,
                   "σ of the speed noise [m/s] to correct the least-squares fit for")
      ->check(CLI::NonNegativeNumber);
  command->add_option("--summary", a->summary, "JSON summary (keys Kp, Ki, I0, cost)");
  command->callback([a] { Run(*a); });
}

}  // namespace longhaul::apps
