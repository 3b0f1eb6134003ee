// The options every prediction command shares (`predict`, `uncertainty`): the road, the truck,
// the start, the horizon and grid, the closed loop; and what they turn into: the road plan
// (5.2.1), the closed loop and the initial state (I0 given, or from --p0 by (5.9)).
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "formats/driver_file.h"
#include "formats/truck_file.h"
#include "models/driver.h"
#include "prediction/driver3_integrator.h"
#include "prediction/prediction.h"
#include "prediction/road_plan.h"

namespace longhaul::apps {

struct PredictionArguments {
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
  double speed_floor = prediction::kDefaultSpeedFloor;
  // Closed loop #3 (--driver 3): its parameters, the start gear (0: the shift strategy's).
  models::Driver3Params driver3;
  int gear = 0;
  // A driver file (--driver-file): its driver and parameters, under the explicit options.
  std::string driver_file;
  std::set<std::string> given;  // driver-file keys (and "driver") set by explicit options
};

// Adds --road --truck --s0 --v0 --I0 --p0 --horizon --ds --driver --Kp --Ki --Kb --pmax
// --speed-floor to `command`, writing into `a` (which must outlive the parse).
void AddPredictionOptions(CLI::App* command, PredictionArguments* a);

// Adds the driver options alone (--driver --driver-file --Kp --Ki --Kb --pmax, closed loop #3's
// --overspeed ... and --gear), for commands with their own road and start (evaluate,
// fit-predictor).
void AddDriverOptions(CLI::App* command, PredictionArguments* a);

// The driver file (if any) under the explicit options: the driver and its parameters. Checks
// every value (OptionError for an option, InputError for the file).
prediction::DriverFile ResolveDriver(const PredictionArguments& a);

// Closed loop #3 of `truck` (its powertrain, or the default VECTO 40 t one) and `driver`.
prediction::Driver3Loop MakeDriver3Loop(const TruckFile& truck,
                                        const models::Driver3Params& driver);

struct PredictionSetup {
  TruckFile truck;
  int driver = 1;                 // 1, 2 or 3 (the option or the driver file)
  prediction::Driver3Loop loop3;  // closed loop #3 (driver 3)
  prediction::ClosedLoop loop;
  prediction::RoadPlan plan;
  prediction::InitialState start;
};

// Checks the options (OptionError, exit 2), reads the road and the truck (InputError, exit 1),
// builds the plan (a progress line of `command` says where a horizon is cut) and the start.
PredictionSetup SetUpPrediction(const PredictionArguments& a, const std::string& command);

// `--road R --s0 .. --v0 .. (--p0|--I0) .. --horizon .. --ds .. --driver .. --Kp .. --Ki ..
// --Kb .. --pmax ..` and `--truck F` when given: the options that reproduce the setup.
std::string PredictionCommandLine(const PredictionArguments& a, const PredictionSetup& setup);

// The files the options name (road, truck, driver file), for CheckOutputs (apps/outputs.h).
std::vector<std::string> PredictionInputs(const PredictionArguments& a);

// "truck m=.. J_wheel=.. ..." for file comments.
std::string DescribeTruck(const models::TruckParams& p);

}  // namespace longhaul::apps
