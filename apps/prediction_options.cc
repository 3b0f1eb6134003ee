// The options of the prediction commands; see prediction_options.h.
#include "apps/prediction_options.h"

#include <algorithm>
#include <cmath>

#include "apps/commands.h"
#include "apps/size_limits.h"
#include "formats/errors.h"
#include "formats/powertrain_file.h"
#include "formats/road.h"

namespace longhaul::apps {
namespace {

// The fastest start speed a prediction accepts [m/s] (360 km/h): beyond any road vehicle, so a
// larger --v0 is a typo (1e6 was accepted and integrated).
constexpr double kMaxStartSpeed = 100.0;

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
  AddDriverOptions(command, a);
  command
      ->add_option("--speed-floor", a->speed_floor,
                   "integration stops (exit 1) if the speed falls below this [m/s]")
      ->capture_default_str();
}

void AddDriverOptions(CLI::App* command, PredictionArguments* a) {
  // Each explicit option is recorded in a->given, so that it overrides a driver file.
  const auto given = [a](const char* key) {
    return [a, key](const std::string&) { a->given.insert(key); };
  };
  command
      ->add_option("--driver", a->driver,
                   "1: closed loop #1 (5.3); 2: #2 (5.6); 3: #3 (powertrain and preview)")
      ->check(CLI::IsMember({1, 2, 3}))
      ->each(given("driver"))
      ->capture_default_str();
  command
      ->add_option("--driver-file", a->driver_file,
                   "driver file (JSON, as fit-predictor writes it); explicit options override it")
      ->check(CLI::ExistingFile);
  command->add_option("--Kp", a->gains.Kp, "proportional gain [W s/m]")
      ->each(given("Kp"))
      ->capture_default_str();
  command->add_option("--Ki", a->gains.Ki, "integral gain")
      ->each(given("Ki"))
      ->capture_default_str();
  command->add_option("--Kb", a->gains.Kb, "back-calculation time constant of driver #2, #3 [s]")
      ->each(given("Kb"))
      ->capture_default_str();
  command->add_option("--pmax", a->gains.pmax, "power limit [W] (driver #3: without a powertrain)")
      ->each(given("pmax"))
      ->capture_default_str();
  models::Driver3Params& d = a->driver3;
  command->add_option("--overspeed", d.overspeed, "#3: tolerance above the set speed [m/s]")
      ->each(given("overspeed"))
      ->capture_default_str();
  command
      ->add_option("--overspeed-min-speed", d.overspeed_min_speed,
                   "#3: the tolerance applies where the set speed is at least this [m/s]")
      ->each(given("overspeed_min_speed"))
      ->capture_default_str();
  command
      ->add_option("--preview-distance", d.preview_distance,
                   "#3: lower limits this far ahead are seen [m] (0: no preview)")
      ->each(given("preview_distance"))
      ->capture_default_str();
  command
      ->add_option("--coast-deceleration", d.coast_deceleration,
                   "#3: deceleration of the coasting curve [m/s^2]")
      ->each(given("coast_deceleration"))
      ->capture_default_str();
  command
      ->add_option("--brake-deceleration", d.brake_deceleration,
                   "#3: deceleration of the braking curve [m/s^2]")
      ->each(given("brake_deceleration"))
      ->capture_default_str();
  command
      ->add_option("--acceleration-limit", d.acceleration_limit,
                   "#3: acceleration limit [m/s^2] (0: none)")
      ->each(given("acceleration_limit"))
      ->capture_default_str();
  command
      ->add_option("--brake-time-constant", d.brake_time_constant,
                   "#3: time constant of the brakes' speed correction [s]")
      ->each(given("brake_time_constant"))
      ->capture_default_str();
  command
      ->add_option("--max-brake-deceleration", d.max_brake_deceleration,
                   "#3: brake capacity [m/s^2] (0: no brakes)")
      ->each(given("max_brake_deceleration"))
      ->capture_default_str();
  command
      ->add_option("--gear", a->gear, "#3: the start gear (0: the truck's shift strategy chooses)")
      ->capture_default_str();
}

prediction::DriverFile ResolveDriver(const PredictionArguments& a) {
  prediction::DriverFile file;
  if (!a.driver_file.empty()) file = prediction::ReadDriverFile(a.driver_file);
  if (a.driver_file.empty() || a.given.count("driver") > 0) file.driver = a.driver;
  const models::Driver3Params& d = a.driver3;
  const std::pair<const char*, double> options[] = {
      {"Kp", a.gains.Kp},
      {"Ki", a.gains.Ki},
      {"Kb", a.gains.Kb},
      {"pmax", a.gains.pmax},
      {"overspeed", d.overspeed},
      {"overspeed_min_speed", d.overspeed_min_speed},
      {"preview_distance", d.preview_distance},
      {"coast_deceleration", d.coast_deceleration},
      {"brake_deceleration", d.brake_deceleration},
      {"acceleration_limit", d.acceleration_limit},
      {"brake_time_constant", d.brake_time_constant},
      {"max_brake_deceleration", d.max_brake_deceleration},
  };
  for (const auto& [key, value] : options) {
    if (a.driver_file.empty() || a.given.count(key) > 0) {
      RequireFinite((std::string("--") + key).c_str(), value);
      prediction::SetDriverParameter(&file, key, value);
    }
  }
  std::string why;
  if (file.driver == 3 && !file.three.IsValid(&why)) throw OptionError("driver #3: " + why);
  if (a.gear < 0 || a.gear > 30)
    throw OptionError("--gear " + std::to_string(a.gear) + " is not a gear");
  if (a.gear != 0 && file.driver != 3) {
    throw OptionError("--gear is an option of closed loop #3; add --driver 3");
  }
  return file;
}

prediction::Driver3Loop MakeDriver3Loop(const TruckFile& truck,
                                        const models::Driver3Params& driver) {
  const PlantTruck plant = MakePlantTruck(truck);
  prediction::Driver3Loop loop;
  loop.truck = truck.params;
  loop.driver = driver;
  loop.has_powertrain = true;
  loop.powertrain = plant.powertrain.params;
  loop.shift = ShiftRulesOf(plant.powertrain.shift);
  // The plant's acceleration table as the shape of #3's limit (a_acc its value at the top).
  const CruiseControl& cruise = plant.powertrain.cruise;
  if (!cruise.acceleration_limit.empty() && cruise.acceleration_limit.back() > 0.0) {
    loop.acceleration_speed = cruise.acceleration_speed;
    for (double a : cruise.acceleration_limit) {
      loop.acceleration_shape.push_back(a / cruise.acceleration_limit.back());
    }
  }
  if (!cruise.deceleration_limit.empty() && cruise.deceleration_limit.back() > 0.0) {
    std::vector<double> shape;
    for (double a : cruise.deceleration_limit)
      shape.push_back(a / cruise.deceleration_limit.back());
    loop.SetDecelerationTable(cruise.deceleration_speed, shape);
  }
  return loop;
}

PredictionSetup SetUpPrediction(const PredictionArguments& a, const std::string& command) {
  RequireFinite("--v0", a.v0);
  RequireFinite("--horizon", a.horizon);
  RequireFinite("--ds", a.ds);
  if (a.s0) RequireFinite("--s0", *a.s0);
  if (a.I0) RequireFinite("--I0", *a.I0);
  if (a.p0) RequireFinite("--p0", *a.p0);
  if (!(a.speed_floor > 0.0) || !std::isfinite(a.speed_floor)) {
    throw OptionError("--speed-floor " + FormatNumber(a.speed_floor) + " m/s must be positive");
  }

  PredictionSetup setup;
  const prediction::DriverFile driver = ResolveDriver(a);
  setup.driver = driver.driver;
  prediction::ClosedLoop& loop = setup.loop;
  loop.model = setup.driver == 1 ? models::DriverModel::kModel1 : models::DriverModel::kModel2;
  loop.driver.Kp = driver.basic.Kp;
  loop.driver.Ki = driver.basic.Ki;
  loop.driver.Kb = driver.basic.Kb;
  loop.driver.pmax = driver.basic.pmax;
  std::string why;
  if (!loop.IsValid(&why)) throw OptionError(why);
  if (a.p0 && setup.driver == 1 && loop.driver.Ki == 0.0) {
    throw OptionError("--p0 needs Ki > 0 for driver #1 ((5.9) divides by Ki); give --I0 instead");
  }
  if (a.v0 > kMaxStartSpeed) {
    throw OptionError("--v0 " + FormatNumber(a.v0) + " m/s is beyond any road speed (at most " +
                      FormatNumber(kMaxStartSpeed) + " m/s, 360 km/h); give the speed in m/s");
  }
  if (a.v0 < a.speed_floor && setup.driver != 3) {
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
  if (setup.driver == 3) {
    setup.loop3 = MakeDriver3Loop(setup.truck, driver.three);
    if (a.gear > setup.loop3.powertrain.gear_count()) {
      throw OptionError("--gear " + std::to_string(a.gear) + ": the truck has " +
                        std::to_string(setup.loop3.powertrain.gear_count()) + " gears");
    }
  }
  if (setup.driver == 3 && !(a.v0 >= 0.0)) throw OptionError("--v0 must not be negative");
  // Closed loop #3 brakes to standstill at a stop, stands and launches: its horizon goes on past
  // stops; #1 and #2 keep the thesis's cut.
  prediction::RoadPlanOptions plan_options{a.s0.value_or(road.s.front()), a.horizon, a.ds};
  if (setup.driver == 3) plan_options.stops = prediction::StopRule::kThrough;
  setup.plan = prediction::MakeRoadPlan(road, plan_options);
  if (setup.plan.cut != prediction::HorizonCut::kNone) Progress(command, setup.plan.Describe());

  setup.start.v = a.v0;
  setup.start.I = a.I0.value_or(0.0);
  if (a.p0) {
    const double error = setup.plan.vlim.front() - a.v0;
    setup.start.I = setup.driver == 3
                        ? prediction::Driver3IntegratorFromPower(setup.loop3.driver, *a.p0, error)
                        : prediction::IntegratorFromPower(loop, *a.p0, error);
  }
  return setup;
}

std::string PredictionCommandLine(const PredictionArguments& a, const PredictionSetup& setup) {
  const models::DriverParams& d = setup.loop.driver;
  std::string line =
      "--road " + a.road + " --s0 " + FormatNumber(setup.plan.s0) + " --v0 " + FormatNumber(a.v0);
  line += a.p0 ? " --p0 " + FormatNumber(*a.p0) : " --I0 " + FormatNumber(setup.start.I);
  line += " --horizon " + FormatNumber(a.horizon) + " --ds " + FormatNumber(a.ds) + " --driver " +
          std::to_string(setup.driver) + " --Kp " + FormatNumber(d.Kp) + " --Ki " +
          FormatNumber(d.Ki) + " --Kb " + FormatNumber(d.Kb) + " --pmax " + FormatNumber(d.pmax);
  if (setup.driver == 3) {
    const models::Driver3Params& e = setup.loop3.driver;
    line += " --overspeed " + FormatNumber(e.overspeed) + " --overspeed-min-speed " +
            FormatNumber(e.overspeed_min_speed) + " --preview-distance " +
            FormatNumber(e.preview_distance) + " --coast-deceleration " +
            FormatNumber(e.coast_deceleration) + " --brake-deceleration " +
            FormatNumber(e.brake_deceleration) + " --acceleration-limit " +
            FormatNumber(e.acceleration_limit) + " --brake-time-constant " +
            FormatNumber(e.brake_time_constant) + " --max-brake-deceleration " +
            FormatNumber(e.max_brake_deceleration) + " --gear " + std::to_string(a.gear);
  }
  if (!a.truck.empty()) line += " --truck " + a.truck;
  return line;
}

std::vector<std::string> PredictionInputs(const PredictionArguments& a) {
  return {a.road, a.truck, a.driver_file};
}

std::string DescribeTruck(const models::TruckParams& p) {
  return "truck m=" + FormatNumber(p.m) + " J_wheel=" + FormatNumber(p.J_wheel) +
         " r_wheel=" + FormatNumber(p.r_wheel) + " CdAf=" + FormatNumber(p.CdAf) +
         " C_roll=" + FormatNumber(p.C_roll) + " rho_a=" + FormatNumber(p.rho_a) +
         " g=" + FormatNumber(p.g) + " W=" + FormatNumber(p.W);
}

}  // namespace longhaul::apps
