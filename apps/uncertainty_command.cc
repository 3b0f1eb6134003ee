// `longhaul uncertainty`: the spread of a prediction (Section 5.4) by Monte Carlo (5.4.1) or by
// first-order propagation (5.4.2), from the same options as `longhaul predict`. Writes a JSON
// summary (final speed and torque: mean, σ and, for the Monte Carlo, the normality statistics)
// and optionally the bands along the horizon.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/prediction_options.h"
#include "apps/size_limits.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "prediction/monte_carlo3.h"
#include "prediction/uncertainty.h"

namespace longhaul::apps {
namespace {

struct UncertaintyArguments {
  PredictionArguments prediction;
  std::string method = "mc";
  std::size_t samples = 10000;
  std::uint64_t seed = 1;
  int threads = 0;
  std::string saturation;  // empty: hard for mc, smooth for linear
  std::string summary;
  std::string out;
  std::string finals;
};

nlohmann::json Moments(const prediction::DistributionSummary& d) {
  return {{"mean", d.mean},
          {"std", d.std},
          {"skewness", d.skewness},
          {"excess_kurtosis", d.excess_kurtosis},
          {"jarque_bera", d.jarque_bera},
          {"jarque_bera_p", d.jarque_bera_p}};
}

[[noreturn]] void Failed(const char* method, prediction::UncertaintyStatus status,
                         const std::string& message) {
  throw std::runtime_error(std::string("the ") + method + " failed (" +
                           prediction::ToString(status) + "): " + message +
                           "; no output was written");
}

// --out (the bands on the plan's grid) and --finals (every sample's final v and tau), where given.
void WriteBandsAndFinals(const UncertaintyArguments& a, const PredictionSetup& setup,
                         const std::string& saturation, const prediction::UncertaintyBands& bands,
                         const std::vector<double>& saturated_fraction,
                         const std::vector<double>& final_v, const std::vector<double>& final_tau) {
  const bool linear = a.method == "linear";
  const bool three = setup.driver == 3;
  if (!a.out.empty()) {
    MeasurementLog log;
    log.AddColumn("s", bands.s);
    log.AddColumn("v_mean", bands.v_mean);
    log.AddColumn("v_std", bands.v_std);
    log.AddColumn("tau_mean", bands.tau_mean);
    log.AddColumn("tau_std", bands.tau_std);
    if (!linear) {
      log.AddColumn(three ? "shifting_fraction" : "saturated_fraction", saturated_fraction);
    }
    WriteLog(a.out, log,
             {"longhaul uncertainty " + PredictionCommandLine(a.prediction, setup) + " --method " +
                  a.method + (three ? "" : " --saturation " + saturation) +
                  (linear ? ""
                          : " --samples " + std::to_string(a.samples) + " --seed " +
                                std::to_string(a.seed)),
              "perturbations: Table 5.1 (CdAf 1.29 m2, C_roll 0.0012, W 1.25 m/s, v0 0.47 m/s, "
              "I0 0.30 (x Ki for driver #2), theta 5e-4 rad at every grid step); " +
                  DescribeTruck(setup.truck.params),
              "road plan: " + setup.plan.Describe(),
              std::string("columns: s [m], v_mean, v_std [m/s], tau_mean, tau_std [Nm]") +
                  (linear  ? " (first order: mean = the nominal prediction)"
                   : three ? ", shifting_fraction (samples inside a shift's traction "
                             "interruption at the row)"
                           : ", saturated_fraction (samples with |p| >= pmax at the row)")});
  }
  if (!a.finals.empty()) {
    std::vector<double> sample(final_v.size());
    for (std::size_t k = 0; k < sample.size(); ++k) sample[k] = static_cast<double>(k);
    MeasurementLog log;
    log.AddColumn("sample", sample);
    log.AddColumn("v", final_v);
    log.AddColumn("tau", final_tau);
    WriteLog(a.finals, log,
             {"longhaul uncertainty: the final speed [m/s] and torque [Nm] of every Monte Carlo "
              "sample (the histograms of Figs. 5.3-5.4), seed " +
              std::to_string(a.seed)});
  }
}

void Run(const UncertaintyArguments& a) {
  CheckOutputs({{"--summary", a.summary}, {"--out", a.out}, {"--finals", a.finals}},
               PredictionInputs(a.prediction));
  const bool linear = a.method == "linear";
  const std::string saturation = a.saturation.empty() ? (linear ? "smooth" : "hard") : a.saturation;
  if (linear && saturation == "hard") {
    throw OptionError(
        "--method linear linearizes the smooth saturation (4.17), as Section 5.4.2; drop "
        "--saturation hard (or use --method mc)");
  }
  if (linear && !a.finals.empty()) {
    throw OptionError("--finals writes the Monte Carlo's samples; --method linear has none");
  }
  if (!linear && a.samples < 2) {
    throw OptionError("--samples " + std::to_string(a.samples) + " must be at least 2");
  }
  if (!linear) {
    CheckMemory(static_cast<double>(a.samples) * kBytesPerSample,
                "--samples " + std::to_string(a.samples), "use fewer samples");
  }
  // The closed loop as resolved: --driver, or the driver file's `driver` where only that is given.
  const PredictionSetup setup = SetUpPrediction(a.prediction, "uncertainty");
  if (setup.driver == 3 && linear) {
    throw OptionError(
        "--method linear does not apply to closed loop #3: its gear is discrete, so the "
        "prediction is not differentiable at a shift; use --method mc");
  }
  if (setup.driver == 3 && !a.saturation.empty()) {
    throw OptionError(
        "--saturation is an option of closed loops #1 and #2; #3 is bounded by its gear's "
        "tractive limits (models/closed_loop3.h); drop --saturation");
  }
  if (linear && setup.driver != 2) {
    throw OptionError(
        "--method linear propagates closed loop #2 (5.6), as Section 5.4.2; add --driver 2 (or "
        "use --method mc)");
  }
  const bool three = setup.driver == 3;
  prediction::MonteCarloOptions options;
  if (!linear) {
    options.samples = a.samples;
    options.seed = a.seed;
    options.threads = a.threads;
    options.saturation =
        saturation == "smooth" ? models::Saturation::kSmooth : models::Saturation::kHard;
    options.speed_floor = a.prediction.speed_floor;
    // The state of the worker threads, as the run will build it (uncertainty.h).
    const prediction::MonteCarloFootprint footprint =
        three ? prediction::MonteCarloDriver3Footprint(setup.plan, setup.loop3, options)
              : prediction::MonteCarloRunFootprint(setup.plan, options);
    CheckMemory(footprint.bytes,
                "--threads " + std::to_string(a.threads) + " (" +
                    std::to_string(footprint.threads) + " workers) over " +
                    FormatNumber(static_cast<double>(setup.plan.steps()), 3) + " plan steps",
                "use fewer threads or a larger --ds");
  }
  const prediction::UncertaintyDeviations deviations;  // Table 5.1

  nlohmann::json summary = {{"method", a.method},
                            {"saturation", three ? "gear limits" : saturation},
                            {"driver", setup.driver},
                            {"rows", setup.plan.s.size()},
                            {"s_end", setup.plan.end()}};
  prediction::UncertaintyBands bands;
  std::vector<double> saturated_fraction;
  std::vector<double> final_v, final_tau;
  if (linear) {
    prediction::FirstOrderOptions options;
    options.speed_floor = a.prediction.speed_floor;
    prediction::FirstOrderResult r =
        prediction::PropagateFirstOrder(setup.plan, setup.loop, setup.start, deviations, options);
    if (!r.ok()) Failed("first-order propagation", r.status, r.message);
    Progress("uncertainty", "first order over " + std::to_string(setup.plan.steps()) +
                                " steps in " + FormatNumber(r.seconds * 1e3, 3) + " ms");
    summary["final_v"] = {{"mean", r.bands.v_mean.back()}, {"std", r.bands.v_std.back()}};
    summary["final_tau"] = {{"mean", r.bands.tau_mean.back()}, {"std", r.bands.tau_std.back()}};
    summary["time_s"] = r.seconds;
    bands = std::move(r.bands);
  } else {
    options.progress = [](std::size_t done, std::size_t total) {
      Progress("uncertainty", "Monte Carlo: " + std::to_string(done) + " of " +
                                  std::to_string(total) + " predictions");
    };
    Progress("uncertainty", "Monte Carlo: " + std::to_string(a.samples) + " predictions of " +
                                std::to_string(setup.plan.steps()) + " steps");
    prediction::MonteCarloResult r =
        three ? prediction::RunMonteCarloDriver3(setup.plan, setup.loop3, setup.start,
                                                 a.prediction.gear, deviations, options)
              : prediction::RunMonteCarlo(setup.plan, setup.loop, setup.start, deviations, options);
    if (!r.ok()) Failed("Monte Carlo", r.status, r.message);
    Progress("uncertainty", "done in " + FormatNumber(r.seconds, 3) + " s on " +
                                std::to_string(r.threads) + " threads");
    summary["final_v"] = Moments(prediction::Summarize(r.final_v));
    summary["final_tau"] = Moments(prediction::Summarize(r.final_tau));
    summary["time_s"] = r.seconds;
    summary["samples"] = r.samples;
    summary["seed"] = a.seed;
    summary["threads"] = r.threads;
    bands = std::move(r.bands);
    saturated_fraction = std::move(r.saturated_fraction);
    final_v = std::move(r.final_v);
    final_tau = std::move(r.final_tau);
  }

  WriteBandsAndFinals(a, setup, saturation, bands, saturated_fraction, final_v, final_tau);
  WriteFileAtomically(a.summary, [&](std::ostream& out) { out << summary.dump(2) << "\n"; });
}

}  // namespace

void AddUncertaintyCommand(CLI::App& app) {
  auto a = std::make_shared<UncertaintyArguments>();
  CLI::App* command = app.add_subcommand(
      "uncertainty",
      "The spread of a prediction (Section 5.4) under the Table 5.1 perturbations: Monte Carlo\n"
      "(--method mc: N predictions by Function 1, seeded; closed loop #3 by its integrator) or\n"
      "first-order propagation (--method linear: (5.10)-(5.18), closed loop #2 with the smooth\n"
      "saturation (4.17)).");
  AddPredictionOptions(command, &a->prediction);
  command->add_option("--method", a->method, "mc: Monte Carlo; linear: first order")
      ->check(CLI::IsMember({"mc", "linear"}))
      ->capture_default_str();
  command->add_option("--samples", a->samples, "Monte Carlo predictions")->capture_default_str();
  command->add_option("--seed", a->seed, "seed of the Monte Carlo's draws")->capture_default_str();
  command
      ->add_option("--threads", a->threads,
                   "worker threads (0: one per core); the result does not depend on it")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command
      ->add_option("--saturation", a->saturation,
                   "hard (4.5) or smooth (4.17); default: hard for mc, smooth for linear")
      ->check(CLI::IsMember({"hard", "smooth"}));
  command
      ->add_option("--summary", a->summary,
                   "JSON summary (keys final_v, final_tau {mean, std, ...}, time_s)")
      ->required();
  command->add_option("--out", a->out,
                      "bands along the horizon (CSV s,v_mean,v_std,tau_mean,tau_std[,"
                      "saturated_fraction])");
  command->add_option("--finals", a->finals,
                      "the final speed and torque of every Monte Carlo sample (CSV sample,v,tau)");
  command->callback([a] { Run(*a); });
}

}  // namespace longhaul::apps
