// The reference plant's truck: the truck file (formats/truck_file.h) plus its `powertrain`
// object, parsed and validated here (docs/formats.md, "The powertrain object").
//
// A truck file without `powertrain` gets DefaultPowertrain(): the generic VECTO 40 t long-haul
// powertrain (325 kW engine, 12-speed AMT, axle 2.59, VECTO's AMT shift polygons and its
// declaration-mode driver). Inside `powertrain`, `engine.full_load`, `gearbox.ratios`,
// `axle.ratio` and `shift.polygon` are required; every other key has a default. Keys ending in
// `_rpm` are engine speeds in revolutions per minute and keys ending in `_kmh` vehicle speeds in
// km/h, as data sheets and VECTO give them; every other number is SI. Unknown keys are errors.
// Errors are InputError naming the file, line and character column of the offending key or
// array element, and the key's path (e.g. `powertrain.gearbox.ratios[3]`).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "formats/truck_file.h"
#include "models/powertrain.h"
#include "models/shift_strategy.h"

namespace longhaul {

// How the automated manual transmission shifts (VECTO's AMT strategy, its docs/Shift.md):
// shift polygons, gear skipping and early upshifts with a torque reserve, a minimum time between
// shifts, a traction interruption during each shift, and the choice of the starting gear.
struct ShiftStrategy {
  models::ShiftPolygon polygon;          // (P6), engine speeds in rad/s
  double min_time_between_shifts = 2.0;  // [s]; ignored when the engine speed leaves its window
  // VECTO 3.x's further AMT rules (its GearShift_AMT.md; 10 s, 10 s, 0.1 m/s² in declaration
  // mode): no polygon downshift sooner than this after an upshift, no upshift sooner than this
  // after a downshift, and an upshift while accelerating only into a gear that can still
  // accelerate by min(this, the wanted acceleration) at full load. Upshifts also wait while the
  // truck decelerates.
  double downshift_after_upshift_delay = 10.0;  // [s]
  double upshift_after_downshift_delay = 10.0;  // [s]
  double upshift_min_acceleration = 0.1;        // [m/s²]
  double traction_interruption = 1.0;           // [s] with no torque at the wheels during a shift
  double torque_reserve = 0.2;  // [-] the target gear must keep this share of its full load free
  bool skip_gears = true;       // a shift may jump several gears (if the reserve allows)
  bool early_upshift = true;    // shift up inside the polygon when the higher gear has the reserve
  double start_acceleration = 0.6;    // [m/s²] the starting gear must give this ...
  double start_torque_reserve = 0.2;  // [-] ... with this reserve
  double launch_speed = 600.0 * 3.14159265358979323846 / 30.0;  // [rad/s] while the clutch slips
};

// The cruise controller and the driver around it (the plant's own, not the thesis's (4.3)):
// set speed = the road's speed limit; PI on the speed error to a wheel-torque request with
// back-calculation anti-windup (the form of (4.13)–(4.15), in torque); the request is limited by
// the gear's full-load and drag torque and by an acceleration limit; brakes keep the speed under
// the set speed plus an overspeed margin (on descents) and under a braking curve before lower
// limits and stops; look-ahead coasting (engine drag, no brakes) before lower limits.
struct CruiseControl {
  double kp = 20000.0;  // K_p [Nm per m/s]
  double ki = 4000.0;   // K_i [Nm per m] (İ = K_i e + ...)
  double kb = 1.0;      // back-calculation time constant K_b [s]
  // Acceleration limit against speed (VECTO's Truck.vacc), speeds [m/s], limits [m/s²] > 0.
  std::vector<double> acceleration_speed = {0.0, 25.0 / 3.6, 50.0 / 3.6, 60.0 / 3.6, 120.0 / 3.6};
  std::vector<double> acceleration_limit = {1.0, 1.0, 0.642857143, 0.5, 0.5};
  // Braking deceleration against speed [m/s], [m/s²] > 0 (the magnitude).
  std::vector<double> deceleration_speed = {0.0, 25.0 / 3.6, 50.0 / 3.6, 60.0 / 3.6, 120.0 / 3.6};
  std::vector<double> deceleration_limit = {1.0, 1.0, 1.0, 0.5, 0.5};
  double overspeed = 5.0 / 3.6;             // [m/s] allowed above the set speed on descents ...
  double overspeed_min_speed = 50.0 / 3.6;  // [m/s] ... where the set speed is at least this
  double lookahead_deceleration = 0.5;      // [m/s²] of the coasting start; 0: no coasting
  double lookahead_min_speed = 50.0 / 3.6;  // [m/s] no coasting below this speed
  double brake_time_constant = 1.0;         // [s] of the brake controller's speed correction
  double max_brake_deceleration = 5.0;      // [m/s²] service brake capacity (force / mass)
  double retarder_max_torque = 0.0;         // [Nm] at the wheels, used before the service brake
};

struct Powertrain {
  models::PowertrainParams params;  // engine, gears, axle
  ShiftStrategy shift;
  CruiseControl cruise;
};

// A truck as the plant sees it.
struct PlantTruck {
  TruckFile truck;        // the truck model's parameters (m, r_wheel, CdAf, C_roll, ...)
  Powertrain powertrain;  // from truck.powertrain, or DefaultPowertrain() if it has none
  bool default_powertrain = true;
};

// The rules of models/shift_strategy.h that `strategy` sets (the plant and closed loop #3 share
// them).
models::ShiftRules ShiftRulesOf(const ShiftStrategy& strategy);

// The generic VECTO 40 t long-haul powertrain (data/trucks/vecto-40t-reference.json).
Powertrain DefaultPowertrain();

// Parses a `powertrain` object. `text` is the truck file's text (to locate errors; may be
// empty, then errors name only the file).
Powertrain ParsePowertrain(const nlohmann::json& object, const std::string& source,
                           std::string_view text = {});

// The truck file and its powertrain.
PlantTruck ParsePlantTruck(std::string_view text, const std::string& source);
PlantTruck ReadPlantTruck(const std::filesystem::path& path);
// From a truck already read (errors in its powertrain then name only truck.source).
PlantTruck MakePlantTruck(const TruckFile& truck);

// The powertrain as a JSON object in the format ParsePowertrain reads (engine speeds in rpm).
nlohmann::ordered_json FormatPowertrain(const Powertrain& powertrain);

}  // namespace longhaul
