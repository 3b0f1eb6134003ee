// `longhaul predict`: the road plan (5.2.1) and a model integrator (Function 1 or the fast form)
// from an initial state; writes s,t,v,tau,p,I on the plan's grid.
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "prediction/fast_integrator.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"
#include "problems/errors.h"
#include "problems/measurement_log.h"
#include "problems/road.h"
#include "problems/truck_file.h"

namespace longhaul::apps {
namespace {

struct PredictArguments {
  std::string road;
  std::string truck;
  std::optional<double> s0;
  double v0 = 0.0;
  std::optional<double> I0;
  std::optional<double> p0;
  double horizon = 3000.0;
  double ds = 1.0;
  int driver = 1;
  models::DriverParams gains;
  std::string integrator = "thesis";
  double speed_floor = prediction::kDefaultSpeedFloor;
  std::string out;
};

void RequireFinite(const char* name, double value) {
  if (!std::isfinite(value)) {
    throw OptionError(std::string(name) + " must be a finite number, not " + FormatNumber(value));
  }
}

std::vector<std::string> DescribeRun(const PredictArguments& a, const TruckFile& truck,
                                     const prediction::ClosedLoop& loop,
                                     const prediction::RoadPlan& plan,
                                     const prediction::InitialState& start,
                                     const prediction::PredictionSummary& summary) {
  const models::TruckParams& p = truck.params;
  const models::DriverParams& d = loop.driver;
  std::string command = "longhaul predict --road " + a.road + " --s0 " + FormatNumber(plan.s0) +
                        " --v0 " + FormatNumber(a.v0);
  command += a.p0 ? " --p0 " + FormatNumber(*a.p0) : " --I0 " + FormatNumber(start.I);
  command += " --horizon " + FormatNumber(a.horizon) + " --ds " + FormatNumber(a.ds) +
             " --driver " + std::to_string(a.driver) + " --Kp " + FormatNumber(d.Kp) + " --Ki " +
             FormatNumber(d.Ki) + " --Kb " + FormatNumber(d.Kb) + " --pmax " +
             FormatNumber(d.pmax) + " --integrator " + a.integrator +
             (a.truck.empty() ? "" : " --truck " + a.truck);
  return {
      command,
      std::string("closed loop #") + std::to_string(a.driver) +
          (a.driver == 1 ? " (5.3)" : " (5.6)") + ", " +
          (a.integrator == "thesis" ? "thesis form (Function 1, forward Euler)"
                                    : "fast form (RK4 on the road's pieces)") +
          "; truck m=" + FormatNumber(p.m) + " J_wheel=" + FormatNumber(p.J_wheel) +
          " r_wheel=" + FormatNumber(p.r_wheel) + " CdAf=" + FormatNumber(p.CdAf) +
          " C_roll=" + FormatNumber(p.C_roll) + " rho_a=" + FormatNumber(p.rho_a) +
          " g=" + FormatNumber(p.g) + " W=" + FormatNumber(p.W),
      "initial state: v0 = " + FormatNumber(start.v) + " m/s, I0 = " + FormatNumber(start.I) +
          (a.p0 ? " (from p0 by (5.9))" : "") + "; road plan: " + plan.Describe(),
      "integration: " + std::to_string(summary.steps) + " steps, " +
          std::to_string(summary.evaluations) + " evaluations, " +
          std::to_string(summary.mode_switches) + " saturation switches located",
      "columns: s [m], t [s], v [m/s], tau [Nm] (wheel torque), p [W] (wheel power, saturated), "
      "I (integrator state: m for driver #1, W for driver #2)",
  };
}

void Run(const PredictArguments& a) {
  RequireFinite("--v0", a.v0);
  RequireFinite("--horizon", a.horizon);
  RequireFinite("--ds", a.ds);
  RequireFinite("--Kp", a.gains.Kp);
  RequireFinite("--Ki", a.gains.Ki);
  RequireFinite("--Kb", a.gains.Kb);
  RequireFinite("--pmax", a.gains.pmax);
  if (a.s0) RequireFinite("--s0", *a.s0);
  if (a.I0) RequireFinite("--I0", *a.I0);
  if (a.p0) RequireFinite("--p0", *a.p0);
  if (!(a.speed_floor > 0.0) || !std::isfinite(a.speed_floor)) {
    throw OptionError("--speed-floor " + FormatNumber(a.speed_floor) + " m/s must be positive");
  }

  prediction::ClosedLoop loop;
  loop.model = a.driver == 1 ? models::DriverModel::kModel1 : models::DriverModel::kModel2;
  loop.driver.Kp = a.gains.Kp;
  loop.driver.Ki = a.gains.Ki;
  loop.driver.Kb = a.gains.Kb;
  loop.driver.pmax = a.gains.pmax;
  std::string why;
  if (!loop.IsValid(&why)) throw OptionError(why);
  if (a.p0 && a.driver == 1 && loop.driver.Ki == 0.0) {
    throw OptionError("--p0 needs Ki > 0 for driver #1 ((5.9) divides by Ki); give --I0 instead");
  }
  if (a.v0 < a.speed_floor) {
    throw OptionError("--v0 " + FormatNumber(a.v0) + " m/s is below the speed floor " +
                      FormatNumber(a.speed_floor) +
                      " m/s (the space-domain model divides by v; lower --speed-floor or start "
                      "faster)");
  }

  const Road road = ReadRoad(a.road);  // InputError (exit 1) for a bad file
  const TruckFile truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  loop.truck = truck.params;
  const prediction::RoadPlan plan =
      prediction::MakeRoadPlan(road, {a.s0.value_or(road.s.front()), a.horizon, a.ds});
  if (plan.cut != prediction::HorizonCut::kNone) Progress("predict", plan.Describe());

  prediction::InitialState start;
  start.v = a.v0;
  start.I = a.I0.value_or(0.0);
  if (a.p0) start.I = prediction::IntegratorFromPower(loop, *a.p0, plan.vlim.front() - a.v0);

  prediction::Prediction out;
  if (a.integrator == "thesis") {
    prediction::ThesisIntegratorOptions options;
    options.speed_floor = a.speed_floor;
    prediction::PredictThesisForm(plan, loop, start, &out, options);
  } else {
    prediction::FastIntegratorOptions options;
    options.speed_floor = a.speed_floor;
    prediction::FastIntegrator(options).Predict(plan, loop, start, &out);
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
  WriteLog(a.out, log, DescribeRun(a, truck, loop, plan, start, out.summary));
}

}  // namespace

void AddPredictCommand(CLI::App& app) {
  auto a = std::make_shared<PredictArguments>();
  CLI::App* command = app.add_subcommand(
      "predict",
      "Predict speed, wheel torque and power over the road ahead (Chapter 5): the road plan\n"
      "(5.2.1) and closed loop #1 (5.3) or #2 (5.6), by the thesis's Function 1 (forward Euler\n"
      "in space) or the fast form (RK4 on the road's pieces, same rows). Writes s,t,v,tau,p,I.");
  command->add_option("--road", a->road, "road file: CSV s,vlim,alt, Road_Matrix or VECTO .vdri")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--truck", a->truck, "truck JSON (default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->add_option("--s0", a->s0, "start position [m] (default: the road's first point)");
  command->add_option("--v0", a->v0, "initial speed [m/s]")->required();
  CLI::Option* I0 =
      command->add_option("--I0", a->I0, "initial integrator state (default 0; m or W)");
  command->add_option("--p0", a->p0, "initial wheel power [W]: I0 from it by (5.9)")->excludes(I0);
  command->add_option("--horizon", a->horizon, "how far ahead [m]")->capture_default_str();
  command->add_option("--ds", a->ds, "grid step [m]")->capture_default_str();
  command->add_option("--driver", a->driver, "1: closed loop #1 (5.3); 2: #2 (5.6)")
      ->check(CLI::IsMember({1, 2}))
      ->capture_default_str();
  command->add_option("--Kp", a->gains.Kp, "proportional gain [W s/m]")->capture_default_str();
  command->add_option("--Ki", a->gains.Ki, "integral gain")->capture_default_str();
  command->add_option("--Kb", a->gains.Kb, "back-calculation time constant of driver #2 [s]")
      ->capture_default_str();
  command->add_option("--pmax", a->gains.pmax, "power limit [W]")->capture_default_str();
  command->add_option("--integrator", a->integrator, "thesis: Function 1; fast: RK4 form")
      ->check(CLI::IsMember({"thesis", "fast"}))
      ->capture_default_str();
  command
      ->add_option("--speed-floor", a->speed_floor,
                   "integration stops (exit 1) if the speed falls below this [m/s]")
      ->capture_default_str();
  command->add_option("--out", a->out, "the prediction to write (CSV s,t,v,tau,p,I)")->required();
  command->callback([a] { Run(*a); });
}

}  // namespace longhaul::apps
