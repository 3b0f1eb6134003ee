// The options of the prediction commands; see prediction_options.h.
#include "apps/prediction_options.h"

#include <algorithm>
#include <cmath>

#include "apps/commands.h"
#include "apps/size_limits.h"
#include "problems/errors.h"
#include "problems/road.h"

namespace longhaul::apps {
namespace {

void RequireFinite(const char* name, double value) {
  if (!std::isfinite(value)) {
    throw OptionError(std::string(name) + " must be a finite number, not " + FormatNumber(value));
  }
}

}  // namespace

void AddPredictionOptions(CLI::App* command, PredictionArguments* a) {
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
  command
      ->add_option("--speed-floor", a->speed_floor,
                   "integration stops (exit 1) if the speed falls below this [m/s]")
      ->capture_default_str();
}

PredictionSetup SetUpPrediction(const PredictionArguments& a, const std::string& command) {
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

  PredictionSetup setup;
  prediction::ClosedLoop& loop = setup.loop;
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

  const Road road = ReadRoad(a.road);   // InputError (exit 1) for a bad file
  if (a.ds > 0.0 && a.horizon > 0.0) {  // otherwise the plan's own check says what is wrong
    // The steps the plan will hold: the horizon's, or fewer where the road (its end) cuts it.
    const double s0 = a.s0.value_or(road.s.front());
    const double requested = std::round(a.horizon / a.ds);
    const double reachable = std::floor((road.s.back() - s0) / a.ds) + 1.0;
    const double steps = std::min(requested, std::max(reachable, 1.0));
    CheckMemory(steps * kBytesPerPlanStep,
                "--horizon " + FormatNumber(a.horizon) + " m over --ds " + FormatNumber(a.ds) +
                    " m (" + FormatNumber(steps, 3) + " steps on " + a.road + ")",
                "use a larger --ds or a shorter --horizon");
  }
  setup.truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  loop.truck = setup.truck.params;
  setup.plan = prediction::MakeRoadPlan(road, {a.s0.value_or(road.s.front()), a.horizon, a.ds});
  if (setup.plan.cut != prediction::HorizonCut::kNone) Progress(command, setup.plan.Describe());

  setup.start.v = a.v0;
  setup.start.I = a.I0.value_or(0.0);
  if (a.p0) {
    setup.start.I = prediction::IntegratorFromPower(loop, *a.p0, setup.plan.vlim.front() - a.v0);
  }
  return setup;
}

std::string PredictionCommandLine(const PredictionArguments& a, const PredictionSetup& setup) {
  const models::DriverParams& d = setup.loop.driver;
  std::string line =
      "--road " + a.road + " --s0 " + FormatNumber(setup.plan.s0) + " --v0 " + FormatNumber(a.v0);
  line += a.p0 ? " --p0 " + FormatNumber(*a.p0) : " --I0 " + FormatNumber(setup.start.I);
  line += " --horizon " + FormatNumber(a.horizon) + " --ds " + FormatNumber(a.ds) + " --driver " +
          std::to_string(a.driver) + " --Kp " + FormatNumber(d.Kp) + " --Ki " + FormatNumber(d.Ki) +
          " --Kb " + FormatNumber(d.Kb) + " --pmax " + FormatNumber(d.pmax);
  if (!a.truck.empty()) line += " --truck " + a.truck;
  return line;
}

std::string DescribeTruck(const models::TruckParams& p) {
  return "truck m=" + FormatNumber(p.m) + " J_wheel=" + FormatNumber(p.J_wheel) +
         " r_wheel=" + FormatNumber(p.r_wheel) + " CdAf=" + FormatNumber(p.CdAf) +
         " C_roll=" + FormatNumber(p.C_roll) + " rho_a=" + FormatNumber(p.rho_a) +
         " g=" + FormatNumber(p.g) + " W=" + FormatNumber(p.W);
}

}  // namespace longhaul::apps
