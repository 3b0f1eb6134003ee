// `longhaul predict`: the road plan (5.2.1) and a model integrator (Function 1 or the fast form)
// from an initial state; writes s,t,v,tau,p,I on the plan's grid.
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/prediction_options.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "prediction/driver3_integrator.h"
#include "prediction/fast_integrator.h"
#include "prediction/thesis_integrator.h"

namespace longhaul::apps {
namespace {

struct PredictArguments {
  PredictionArguments prediction;
  std::string integrator = "thesis";
  std::string out;
};

std::vector<std::string> DescribeRun(const PredictArguments& a, const PredictionSetup& setup,
                                     const prediction::PredictionSummary& summary) {
  const PredictionArguments& p = a.prediction;
  return {
      "longhaul predict " + PredictionCommandLine(p, setup) + " --integrator " + a.integrator,
      std::string("closed loop #") + std::to_string(setup.driver) +
          (setup.driver == 1 ? " (5.3)"
           : setup.driver == 2
               ? " (5.6)"
               : " (models/closed_loop3.h: powertrain, shifts, preview; gear 0 = shifting)") +
          ", " +
          (a.integrator == "thesis" || setup.driver == 3 ? "thesis form (Function 1, forward Euler)"
                                                         : "fast form (RK4 on the road's pieces)") +
          "; " + DescribeTruck(setup.truck.params),
      "initial state: v0 = " + FormatNumber(setup.start.v) +
          " m/s, I0 = " + FormatNumber(setup.start.I) + (p.p0 ? " (from p0 by (5.9))" : "") +
          "; road plan: " + setup.plan.Describe(),
      "integration: " + std::to_string(summary.steps) + " steps, " +
          std::to_string(summary.evaluations) + " evaluations, " +
          std::to_string(summary.mode_switches) +
          (setup.driver == 3 ? " gear shifts" : " saturation switches located"),
      "columns: s [m], t [s], v [m/s], tau [Nm] (wheel torque), p [W] (wheel power, saturated), "
      "I (integrator state: m for driver #1, W for drivers #2 and #3)" +
          std::string(setup.driver == 3 ? "; gear (of the step from the row), brake_power [W]"
                                        : ""),
  };
}

void Run(const PredictArguments& a) {
  CheckOutputs({{"--out", a.out}}, PredictionInputs(a.prediction));
  const PredictionSetup setup = SetUpPrediction(a.prediction, "predict");
  prediction::Prediction out;
  prediction::Driver3Trace trace;
  std::string stops;  // #3: the stops it made, for the file's comments
  if (setup.driver == 3) {
    if (a.integrator != "thesis") {
      throw OptionError("closed loop #3 has the thesis form only; drop --integrator fast");
    }
    prediction::Driver3Options options;
    options.speed_floor = a.prediction.speed_floor;
    options.gear = a.prediction.gear;
    prediction::Driver3Integrator integrator(options);
    integrator.Predict(setup.plan, setup.loop3, setup.start, &out, &trace);
    for (const prediction::Driver3Stop& stop : integrator.stops()) {
      stops += (stops.empty() ? "stops made: at " : "; at ") + FormatNumber(stop.position) +
               " m, at rest at t = " + FormatNumber(stop.arrival, 5) + " s, " +
               (stop.launched ? "launched" : "to launch") +
               " at t = " + FormatNumber(stop.departure, 5) + " s";
    }
  } else if (a.integrator == "thesis") {
    prediction::ThesisIntegratorOptions options;
    options.speed_floor = a.prediction.speed_floor;
    prediction::PredictThesisForm(setup.plan, setup.loop, setup.start, &out, options);
  } else {
    prediction::FastIntegratorOptions options;
    options.speed_floor = a.prediction.speed_floor;
    prediction::FastIntegrator(options).Predict(setup.plan, setup.loop, setup.start, &out);
  }
  if (!out.summary.ok()) {
    // A numerical failure is a failed computation (exit 1); nothing is written.
    throw std::runtime_error("the prediction failed (" +
                             std::string(prediction::ToString(out.summary.status)) +
                             "): " + out.summary.message + "; no output was written");
  }

  MeasurementLog log;
  log.AddColumn("s", out.s);
  log.AddColumn("t", out.t);
  log.AddColumn("v", out.v);
  log.AddColumn("tau", out.tau);
  log.AddColumn("p", out.p);
  log.AddColumn("I", out.I);
  if (setup.driver == 3) {
    log.AddColumn("gear", trace.gear);
    log.AddColumn("brake_power", trace.brake_power);
  }
  std::vector<std::string> comments = DescribeRun(a, setup, out.summary);
  if (!stops.empty()) comments.push_back(stops);
  WriteLog(a.out, log, comments);
}

}  // namespace

void AddPredictCommand(CLI::App& app) {
  auto a = std::make_shared<PredictArguments>();
  CLI::App* command = app.add_subcommand(
      "predict",
      "Predict speed, wheel torque and power over the road ahead (Chapter 5): the road plan\n"
      "(5.2.1) and closed loop #1 (5.3) or #2 (5.6), by the thesis's Function 1 (forward Euler\n"
      "in space) or the fast form (RK4 on the road's pieces, same rows). Writes s,t,v,tau,p,I.");
  AddPredictionOptions(command, &a->prediction);
  command->add_option("--integrator", a->integrator, "thesis: Function 1; fast: RK4 form")
      ->check(CLI::IsMember({"thesis", "fast"}))
      ->capture_default_str();
  command->add_option("--out", a->out, "the prediction to write (CSV s,t,v,tau,p,I)")->required();
  command->callback([a] { Run(*a); });
}

}  // namespace longhaul::apps
