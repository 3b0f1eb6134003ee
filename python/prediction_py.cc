// Bindings of prediction/: the road plan and the model integrators (`predict`), the uncertainty
// of a prediction (`uncertainty`: Monte Carlo or first order), and predictors against a measured
// drive (`evaluate`, `fit_predictor`). The options are those of the commands, by keyword.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>

#include "formats/errors.h"
#include "formats/powertrain_file.h"
#include "prediction/drive_evaluation.h"
#include "prediction/driver3_integrator.h"
#include "prediction/fast_integrator.h"
#include "prediction/monte_carlo3.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"
#include "prediction/uncertainty.h"
#include "python/common.h"

namespace longhaul::python {
namespace {

using namespace pybind11::literals;
using prediction::DriverFile;

// The memory a prediction may plan to use: a grid of more steps than this, or more Monte Carlo
// samples, is refused before anything is allocated (at ~400 bytes per step and sample, 2.5 GB).
constexpr double kMaxPlanSteps = 5e7;
constexpr double kMaxSamples = 1e8;
// evaluate/fit_predictor: prediction steps in all (starts × horizon/ds × evaluations), as the CLI.
constexpr double kMaxDriveSteps = 5e9;

double Finite(const py::handle& value, const std::string& what) {
  const double x = value.cast<double>();
  if (!std::isfinite(x)) throw OptionError(what + " must be a finite number");
  return x;
}

// The driver: the driver file (if any), `driver` where given, then each keyword parameter.
DriverFile ResolveDriver(const py::object& driver, const py::object& driver_file,
                         const py::dict& parameters) {
  const int number = driver.is_none() ? 1 : driver.cast<int>();
  if (number < 1 || number > 3) throw OptionError("driver must be 1, 2 or 3");
  DriverFile file = AsDriverFile(driver_file, number);
  if (!driver.is_none()) file.driver = number;
  for (const auto& [key, value] : parameters) {
    const std::string name = py::str(key);
    if (!prediction::SetDriverParameter(&file, name, Finite(value, name))) {
      throw OptionError("unknown driver parameter '" + name +
                        "' (Kp, Ki, Kb, pmax; driver #3 also overspeed, overspeed_min_speed, "
                        "preview_distance, coast_deceleration, brake_deceleration, "
                        "acceleration_limit, brake_time_constant, max_brake_deceleration)");
    }
  }
  std::string why;
  if (file.driver == 3 && !file.three.IsValid(&why)) throw OptionError("driver #3: " + why);
  return file;
}

prediction::Driver3Loop MakeDriver3Loop(const TruckFile& truck, const models::Driver3Params& d) {
  const PlantTruck plant = MakePlantTruck(truck);
  prediction::Driver3Loop loop;
  loop.truck = truck.params;
  loop.driver = d;
  loop.has_powertrain = true;
  loop.powertrain = plant.powertrain.params;
  loop.shift = ShiftRulesOf(plant.powertrain.shift);
  return loop;
}

struct Setup {
  TruckFile truck;
  DriverFile driver;
  prediction::ClosedLoop loop;
  prediction::Driver3Loop loop3;
  prediction::RoadPlan plan;
  prediction::InitialState start;
};

Setup SetUp(const py::object& road_argument, double v0, const py::object& s0, const py::object& I0,
            const py::object& p0, double horizon, double ds, const py::object& driver,
            const py::object& driver_file, const py::object& truck, double speed_floor, int gear,
            const py::dict& parameters) {
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"v0", v0}, {"horizon", horizon}, {"ds", ds}}) {
    if (!std::isfinite(value)) throw OptionError(std::string(name) + " must be a finite number");
  }
  if (!(speed_floor > 0.0) || !std::isfinite(speed_floor)) {
    throw OptionError("speed_floor must be positive");
  }
  if (!I0.is_none() && !p0.is_none()) throw OptionError("give I0 or p0, not both");
  Setup setup;
  setup.driver = ResolveDriver(driver, driver_file, parameters);
  prediction::ClosedLoop& loop = setup.loop;
  loop.model =
      setup.driver.driver == 1 ? models::DriverModel::kModel1 : models::DriverModel::kModel2;
  loop.driver = setup.driver.basic;
  std::string why;
  if (!loop.IsValid(&why)) throw OptionError(why);
  if (gear < 0 || gear > 30) throw OptionError("gear " + std::to_string(gear) + " is not a gear");
  if (gear != 0 && setup.driver.driver != 3) throw OptionError("gear is an option of driver 3");
  if (v0 < speed_floor) throw OptionError("v0 is below the speed floor (the model divides by v)");
  const Road road = AsRoad(road_argument);
  if (ds > 0.0 && horizon / ds > kMaxPlanSteps) {
    throw OptionError("horizon/ds asks for more than 5e7 grid steps; use a larger ds");
  }
  setup.truck = AsTruck(truck);
  loop.truck = setup.truck.params;
  if (setup.driver.driver == 3) {
    setup.loop3 = MakeDriver3Loop(setup.truck, setup.driver.three);
    if (gear > setup.loop3.powertrain.gear_count()) {
      throw OptionError("gear " + std::to_string(gear) + ": the truck has " +
                        std::to_string(setup.loop3.powertrain.gear_count()) + " gears");
    }
  }
  const double start = s0.is_none() ? road.s.front() : Finite(s0, "s0");
  setup.plan = prediction::MakeRoadPlan(road, {start, horizon, ds});
  setup.start.v = v0;
  setup.start.I = I0.is_none() ? 0.0 : Finite(I0, "I0");
  if (!p0.is_none()) {
    const double power = Finite(p0, "p0");
    if (setup.driver.driver == 1 && loop.driver.Ki == 0.0) {
      throw OptionError("p0 needs Ki > 0 for driver #1 ((5.9) divides by Ki); give I0 instead");
    }
    const double error = setup.plan.vlim.front() - v0;
    setup.start.I = setup.driver.driver == 3
                        ? prediction::Driver3IntegratorFromPower(setup.loop3.driver, power, error)
                        : prediction::IntegratorFromPower(loop, power, error);
  }
  return setup;
}

py::dict PlanDict(const prediction::RoadPlan& plan) {
  return py::dict("s0"_a = plan.s0, "end"_a = plan.end(), "steps"_a = plan.steps(),
                  "description"_a = plan.Describe(),
                  "cut"_a = plan.cut == prediction::HorizonCut::kNone      ? "none"
                            : plan.cut == prediction::HorizonCut::kRoadEnd ? "road end"
                                                                           : "stop");
}

py::dict Predict(const py::object& road, double v0, const py::object& s0, const py::object& I0,
                 const py::object& p0, double horizon, double ds, const py::object& driver,
                 const py::object& driver_file, const py::object& truck,
                 const std::string& integrator, double speed_floor, int gear,
                 const py::kwargs& parameters) {
  if (integrator != "thesis" && integrator != "fast") {
    throw OptionError("integrator must be thesis or fast, not '" + integrator + "'");
  }
  const Setup setup = SetUp(road, v0, s0, I0, p0, horizon, ds, driver, driver_file, truck,
                            speed_floor, gear, parameters);
  if (setup.driver.driver == 3 && integrator != "thesis") {
    throw OptionError("closed loop #3 has the thesis form only; use integrator='thesis'");
  }
  prediction::Prediction out;
  prediction::Driver3Trace trace;
  {
    py::gil_scoped_release release;
    if (setup.driver.driver == 3) {
      prediction::Driver3Options options;
      options.speed_floor = speed_floor;
      options.gear = gear;
      prediction::Driver3Integrator(options).Predict(setup.plan, setup.loop3, setup.start, &out,
                                                     &trace);
    } else if (integrator == "thesis") {
      prediction::ThesisIntegratorOptions options;
      options.speed_floor = speed_floor;
      prediction::PredictThesisForm(setup.plan, setup.loop, setup.start, &out, options);
    } else {
      prediction::FastIntegratorOptions options;
      options.speed_floor = speed_floor;
      prediction::FastIntegrator(options).Predict(setup.plan, setup.loop, setup.start, &out);
    }
  }
  if (!out.summary.ok()) {
    throw std::runtime_error("the prediction failed (" +
                             std::string(prediction::ToString(out.summary.status)) +
                             "): " + out.summary.message);
  }
  py::dict result("s"_a = Copy(out.s), "t"_a = Copy(out.t), "v"_a = Copy(out.v),
                  "tau"_a = Copy(out.tau), "p"_a = Copy(out.p), "I"_a = Copy(out.I));
  if (setup.driver.driver == 3) {
    result["gear"] = Copy(trace.gear);
    result["brake_power"] = Copy(trace.brake_power);
  }
  result["summary"] = py::dict("driver"_a = setup.driver.driver, "steps"_a = out.summary.steps,
                               "evaluations"_a = out.summary.evaluations,
                               "mode_switches"_a = out.summary.mode_switches,
                               "I0"_a = setup.start.I, "plan"_a = PlanDict(setup.plan));
  return result;
}

py::dict Moments(const std::vector<double>& values) {
  const prediction::DistributionSummary d = prediction::Summarize(values);
  return py::dict("mean"_a = d.mean, "std"_a = d.std, "skewness"_a = d.skewness,
                  "excess_kurtosis"_a = d.excess_kurtosis, "jarque_bera"_a = d.jarque_bera,
                  "jarque_bera_p"_a = d.jarque_bera_p);
}

py::dict Bands(const prediction::UncertaintyBands& b) {
  return py::dict("s"_a = Copy(b.s), "v_mean"_a = Copy(b.v_mean), "v_std"_a = Copy(b.v_std),
                  "tau_mean"_a = Copy(b.tau_mean), "tau_std"_a = Copy(b.tau_std));
}

py::dict Uncertainty(const py::object& road, double v0, const py::object& s0, const py::object& I0,
                     const py::object& p0, double horizon, double ds, const py::object& driver,
                     const py::object& driver_file, const py::object& truck,
                     const std::string& method, std::size_t samples, std::uint64_t seed,
                     int threads, const py::object& saturation_argument, double speed_floor,
                     int gear, const py::kwargs& parameters) {
  if (method != "mc" && method != "linear") throw OptionError("method must be mc or linear");
  const bool linear = method == "linear";
  const std::string saturation = saturation_argument.is_none()
                                     ? (linear ? "smooth" : "hard")
                                     : saturation_argument.cast<std::string>();
  if (saturation != "hard" && saturation != "smooth") {
    throw OptionError("saturation must be hard or smooth");
  }
  if (linear && saturation == "hard") {
    throw OptionError("method 'linear' linearizes the smooth saturation (4.17); drop saturation");
  }
  if (!linear && samples < 2) throw OptionError("samples must be at least 2");
  if (static_cast<double>(samples) > kMaxSamples) throw OptionError("samples: more than 1e8");
  if (threads < 0) throw OptionError("threads must not be negative");
  const Setup setup = SetUp(road, v0, s0, I0, p0, horizon, ds, driver, driver_file, truck,
                            speed_floor, gear, parameters);
  const bool three = setup.driver.driver == 3;
  if (three && linear) {
    throw OptionError("method 'linear' does not apply to closed loop #3 (its gear is discrete)");
  }
  if (three && !saturation_argument.is_none()) {
    throw OptionError("saturation is an option of closed loops #1 and #2");
  }
  if (linear && setup.driver.driver != 2) {
    throw OptionError("method 'linear' propagates closed loop #2 (5.6); use driver=2");
  }
  const prediction::UncertaintyDeviations deviations;  // Table 5.1
  py::dict out("method"_a = method, "driver"_a = setup.driver.driver,
               "saturation"_a = three ? "gear limits" : saturation,
               "plan"_a = PlanDict(setup.plan));
  if (linear) {
    prediction::FirstOrderOptions options;
    options.speed_floor = speed_floor;
    prediction::FirstOrderResult r;
    {
      py::gil_scoped_release release;
      r = prediction::PropagateFirstOrder(setup.plan, setup.loop, setup.start, deviations, options);
    }
    if (!r.ok()) throw std::runtime_error("the first-order propagation failed: " + r.message);
    out["final_v"] = py::dict("mean"_a = r.bands.v_mean.back(), "std"_a = r.bands.v_std.back());
    out["final_tau"] =
        py::dict("mean"_a = r.bands.tau_mean.back(), "std"_a = r.bands.tau_std.back());
    out["time_s"] = r.seconds;
    out["bands"] = Bands(r.bands);
    return out;
  }
  prediction::MonteCarloOptions options;
  options.samples = samples;
  options.seed = seed;
  options.threads = threads;
  options.saturation =
      saturation == "smooth" ? models::Saturation::kSmooth : models::Saturation::kHard;
  options.speed_floor = speed_floor;
  const prediction::MonteCarloFootprint footprint =
      three ? prediction::MonteCarloDriver3Footprint(setup.plan, setup.loop3, options)
            : prediction::MonteCarloRunFootprint(setup.plan, options);
  if (!(footprint.bytes < 4e9)) {
    throw OptionError(
        "the Monte Carlo's workers need more than 4 GB; use fewer threads or a larger ds");
  }
  prediction::MonteCarloResult r;
  {
    py::gil_scoped_release release;
    r = three ? prediction::RunMonteCarloDriver3(setup.plan, setup.loop3, setup.start, gear,
                                                 deviations, options)
              : prediction::RunMonteCarlo(setup.plan, setup.loop, setup.start, deviations, options);
  }
  if (!r.ok()) throw std::runtime_error("the Monte Carlo failed: " + r.message);
  out["final_v"] = Moments(r.final_v);
  out["final_tau"] = Moments(r.final_tau);
  out["time_s"] = r.seconds;
  out["samples"] = r.samples;
  out["seed"] = seed;
  out["threads"] = r.threads;
  out["bands"] = Bands(r.bands);
  out[three ? "shifting_fraction" : "saturated_fraction"] = Copy(r.saturated_fraction);
  out["final_v_samples"] = Copy(r.final_v);
  out["final_tau_samples"] = Copy(r.final_tau);
  return out;
}

struct Drive {
  Road road;
  prediction::MeasuredDrive drive;
  std::optional<prediction::MeasuredDrive> reference;
  prediction::Predictor predictor;
  std::vector<double> starts;
};

Drive SetUpDrive(const py::object& log, const py::object& road, const py::object& truck,
                 const py::object& driver, const py::object& driver_file, double every,
                 double horizon, double ds, const py::object& from_s, const py::object& to_s,
                 double start_window, const py::object& reference, double evaluations,
                 const py::dict& parameters) {
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"every", every}, {"horizon", horizon}, {"ds", ds}}) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      throw OptionError(std::string(name) + " must be positive");
    }
  }
  if (ds > horizon) throw OptionError("ds must not exceed horizon");
  if (!(start_window >= 0.0 && start_window <= 10000.0)) {
    throw OptionError("start_window must be between 0 and 10000 m");
  }
  const DriverFile file = ResolveDriver(driver, driver_file, parameters);
  Drive setup;
  setup.drive = prediction::MeasuredDrive::FromLog(AsLog(log, {"t", "s", "v", "p"}));
  if (!reference.is_none()) {
    setup.reference = prediction::MeasuredDrive::FromLog(AsLog(reference, {"t", "s", "v", "p"}));
  }
  setup.road = AsRoad(road);
  const double from = from_s.is_none() ? setup.drive.start() : Finite(from_s, "from_s");
  const double to = to_s.is_none() ? setup.drive.end() : Finite(to_s, "to_s");
  if (!(to > from)) throw OptionError("to_s must be above from_s");
  const double log_from = std::max(from, setup.drive.start());
  const double log_to = std::min(to, setup.drive.end());
  if (setup.road.s.front() > log_from + 1e-6 || setup.road.s.back() < log_to - 1e-6) {
    throw InputError(setup.road.source, 0, 0,
                     "the road does not cover the evaluated part of the log; give the road of "
                     "the drive (or limit it with from_s/to_s)");
  }
  const TruckFile t = AsTruck(truck);
  prediction::Predictor& p = setup.predictor;
  p.driver = file.driver;
  p.ds = ds;
  p.start_window = start_window;
  p.loop.truck = t.params;
  p.loop.model = file.driver == 1 ? models::DriverModel::kModel1 : models::DriverModel::kModel2;
  p.loop3 = MakeDriver3Loop(t, file.three);
  p.Apply(file);
  std::string why;
  if (!p.loop.IsValid(&why)) throw OptionError(why);
  if (file.driver == 3 && !p.loop3.IsValid(&why)) throw OptionError(why);
  setup.starts = prediction::StartPositions(setup.drive, from, to, every, horizon);
  if (setup.starts.empty()) throw OptionError("no start: the log is shorter than the horizon");
  if (static_cast<double>(setup.starts.size()) * (horizon / ds) * evaluations > kMaxDriveSteps) {
    throw OptionError("more than 5e9 prediction steps; raise every or ds, or shorten the range");
  }
  return setup;
}

py::dict Figures(const prediction::HorizonFigures& f) {
  return py::dict("horizon"_a = f.horizon, "starts"_a = f.starts, "v_rmse"_a = f.v_rmse,
                  "tau_rmse"_a = f.tau_rmse, "tau100_rmse"_a = f.tau100_rmse,
                  "work_error_rms"_a = f.work_error_rms,
                  "yardsticks"_a = py::dict("v0"_a = f.v0_rmse, "vlim"_a = f.vlim_rmse));
}

py::dict EvaluationDict(const prediction::Evaluation& e) {
  py::dict out = Figures(e.overall);
  out["skipped_stop"] = e.skipped_stop;
  out["failed"] = e.failed;
  py::list at;
  for (const prediction::HorizonFigures& f : e.at) at.append(Figures(f));
  out["at"] = at;
  std::vector<double> s0, v, tau, tau100, w_log, w_pred, shifts;
  for (const prediction::StartFigures& f : e.per_start) {
    s0.push_back(f.s0);
    v.push_back(f.v_rmse);
    tau.push_back(f.tau_rmse);
    tau100.push_back(f.tau100_rmse);
    w_log.push_back(f.work_log);
    w_pred.push_back(f.work_predicted);
    shifts.push_back(static_cast<double>(f.shifts));
  }
  out["per_start"] = py::dict("s0"_a = Copy(s0), "v_rmse"_a = Copy(v), "tau_rmse"_a = Copy(tau),
                              "tau100_rmse"_a = Copy(tau100), "work_log"_a = Copy(w_log),
                              "work_predicted"_a = Copy(w_pred), "shifts"_a = Copy(shifts));
  return out;
}

py::dict Evaluate(const py::object& log, const py::object& road, const py::object& truck,
                  const py::object& driver, const py::object& driver_file, double every,
                  double horizon, double ds, const py::object& from_s, const py::object& to_s,
                  double start_window, const py::object& reference, const py::kwargs& parameters) {
  const Drive setup = SetUpDrive(log, road, truck, driver, driver_file, every, horizon, ds, from_s,
                                 to_s, start_window, reference, 1.0, parameters);
  prediction::Evaluation e;
  {
    py::gil_scoped_release release;
    e = prediction::EvaluatePredictor(setup.road, setup.predictor, setup.drive, setup.starts,
                                      horizon, setup.reference ? &*setup.reference : nullptr);
  }
  py::dict out = EvaluationDict(e);
  out["driver"] = setup.predictor.driver;
  out["every"] = every;
  return out;
}

py::dict FitPredictorBinding(const py::object& log, const py::object& road, const py::object& truck,
                             const py::object& driver, const py::object& driver_file, double every,
                             double horizon, double ds, const py::object& from_s,
                             const py::object& to_s, double start_window, int max_evaluations,
                             const std::vector<std::string>& keys, const py::kwargs& parameters) {
  if (max_evaluations < 1 || max_evaluations > 100000) {
    throw OptionError("max_evaluations must be between 1 and 100000");
  }
  const Drive setup = SetUpDrive(log, road, truck, driver, driver_file, every, horizon, ds, from_s,
                                 to_s, start_window, py::none(), max_evaluations, parameters);
  prediction::PredictorFit fit;
  {
    py::gil_scoped_release release;
    fit = prediction::FitPredictor(setup.road, setup.predictor, setup.drive, setup.starts, horizon,
                                   max_evaluations, keys);
  }
  DriverFile file = fit.predictor.AsDriverFile();
  file.description = "fitted by longhaul.fit_predictor";
  file.fit = nlohmann::ordered_json{{"cost", fit.cost},   {"evaluations", fit.evaluations},
                                    {"fitted", fit.keys}, {"held", fit.held},
                                    {"every", every},     {"horizon", horizon}};
  return py::dict("driver_file"_a = file, "cost"_a = fit.cost, "evaluations"_a = fit.evaluations,
                  "fitted"_a = fit.keys, "held"_a = fit.held,
                  "training"_a = EvaluationDict(fit.training));
}

}  // namespace

void BindPrediction(py::module_& m) {
  m.def("_predict", &Predict, py::arg("road"), py::arg("v0"), py::arg("s0") = py::none(),
        py::arg("I0") = py::none(), py::arg("p0") = py::none(), py::arg("horizon") = 3000.0,
        py::arg("ds") = 1.0, py::arg("driver") = py::none(), py::arg("driver_file") = py::none(),
        py::arg("truck") = py::none(), py::arg("integrator") = "thesis",
        py::arg("speed_floor") = prediction::kDefaultSpeedFloor, py::arg("gear") = 0);
  m.def("_uncertainty", &Uncertainty, py::arg("road"), py::arg("v0"), py::arg("s0") = py::none(),
        py::arg("I0") = py::none(), py::arg("p0") = py::none(), py::arg("horizon") = 3000.0,
        py::arg("ds") = 1.0, py::arg("driver") = py::none(), py::arg("driver_file") = py::none(),
        py::arg("truck") = py::none(), py::arg("method") = "mc", py::arg("samples") = 10000,
        py::arg("seed") = 1, py::arg("threads") = 0, py::arg("saturation") = py::none(),
        py::arg("speed_floor") = prediction::kDefaultSpeedFloor, py::arg("gear") = 0);
  m.def("_evaluate", &Evaluate, py::arg("log"), py::arg("road"), py::arg("truck") = py::none(),
        py::arg("driver") = py::none(), py::arg("driver_file") = py::none(),
        py::arg("every") = 1000.0, py::arg("horizon") = 3000.0, py::arg("ds") = 1.0,
        py::arg("from_s") = py::none(), py::arg("to_s") = py::none(), py::arg("start_window") = 0.0,
        py::arg("reference") = py::none());
  m.def("_fit_predictor", &FitPredictorBinding, py::arg("log"), py::arg("road"),
        py::arg("truck") = py::none(), py::arg("driver") = py::none(),
        py::arg("driver_file") = py::none(), py::arg("every") = 1000.0, py::arg("horizon") = 3000.0,
        py::arg("ds") = 1.0, py::arg("from_s") = py::none(), py::arg("to_s") = py::none(),
        py::arg("start_window") = 0.0, py::arg("max_evaluations") = 600,
        py::arg("keys") = std::vector<std::string>{});
}

}  // namespace longhaul::python
