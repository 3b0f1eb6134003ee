// `longhaul simulate`: the reference plant (problems/plant.h) drives a truck along a road and
// writes the measurement log; optionally a JSON summary (energies, shifts, times).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/size_limits.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "problems/default_road.h"
#include "problems/plant.h"

namespace longhaul::apps {
namespace {

struct SimulateArguments {
  std::string road;
  std::string truck;
  std::uint64_t seed = 1;
  double dt = 0.1;
  std::string noise = "table63";
  double initial_speed = 0.0;
  std::string out;
  std::string summary;
};

std::vector<std::string> DescribeRun(const SimulateArguments& a, const PlantTruck& truck,
                                     const PlantSummary& s) {
  const models::TruckParams& p = truck.truck.params;
  const models::PowertrainParams& pt = truck.powertrain.params;
  return {
      "longhaul simulate --road " + (a.road.empty() ? std::string("(default road)") : a.road) +
          " --truck " + (a.truck.empty() ? std::string("(Table 6.1 truck)") : a.truck) +
          " --seed " + std::to_string(a.seed) + " --dt " + FormatNumber(a.dt) + " --noise " +
          a.noise,
      "reference plant (docs/method.md, Reference plant): m=" + FormatNumber(p.m) +
          " J_wheel=" + FormatNumber(p.J_wheel) + " r_wheel=" + FormatNumber(p.r_wheel) +
          " CdAf=" + FormatNumber(p.CdAf) + " C_roll=" + FormatNumber(p.C_roll) + " rho_a=" +
          FormatNumber(p.rho_a) + " g=" + FormatNumber(p.g) + " W=" + FormatNumber(p.W) + "; " +
          std::to_string(pt.gear_count()) + " gears, axle " + FormatNumber(pt.axle_ratio) +
          (truck.default_powertrain ? " (default VECTO 40 t powertrain)" : ""),
      "drive: " + FormatNumber(s.duration, 7) + " s, " + FormatNumber(s.distance, 7) + " m, " +
          std::to_string(s.shifts) + " shifts, " + std::to_string(s.stops) + " stops",
      "units: t s, s m, v m/s, tau Nm, theta rad, p W, vref m/s, engine_speed rad/s, "
      "engine_torque Nm; gear 0 = clutch open",
  };
}

nlohmann::ordered_json SummaryJson(const PlantResult& result, const SimulateArguments& a) {
  const PlantSummary& s = result.summary;
  const PlantEnergies& e = s.energy;
  const double kWh = 3.6e6;
  nlohmann::ordered_json out;
  out["duration_s"] = s.duration;
  out["distance_m"] = s.distance;
  out["rows"] = result.log.rows();
  out["dt_s"] = a.dt;
  out["seed"] = a.seed;
  out["noise"] = a.noise;
  out["shifts"] = s.shifts;
  out["stops"] = s.stops;
  out["moving_time_s"] = s.moving_time;
  nlohmann::ordered_json shares = nlohmann::ordered_json::object();
  for (std::size_t g = 0; g < s.gear_time.size(); ++g) {
    shares[g == 0 ? std::string("open") : std::to_string(g)] =
        s.moving_time > 0 ? s.gear_time[g] / s.moving_time : 0.0;
  }
  out["gear_share_of_moving_time"] = shares;
  out["energy_kWh"] = {
      {"wheel_positive", e.wheel_positive / kWh},
      {"wheel_negative", e.wheel_negative / kWh},
      {"drive", e.drive / kWh},
      {"brake", e.brake / kWh},
      {"retarder", e.retarder / kWh},
      {"roll", e.roll / kWh},
      {"air", e.air / kWh},
      {"grade", e.grade / kWh},
      {"kinetic", e.kinetic / kWh},
      {"engine_positive", e.engine_positive / kWh},
      {"auxiliary", e.auxiliary / kWh},
      {"transmission_loss", e.transmission_loss / kWh},
      {"residual", e.residual / kWh},
  };
  out["wall_time_s"] = s.wall_time;
  return out;
}

void Run(const SimulateArguments& a) {
  CheckOutputs({{"--out", a.out}, {"--summary", a.summary}}, {a.road, a.truck});
  PlantOptions options;
  options.dt = a.dt;
  options.seed = a.seed;
  options.add_noise = a.noise == "table63";
  options.initial_speed = a.initial_speed;
  std::string why;
  if (!options.IsValid(&why)) throw OptionError("--dt/--initial-speed: " + why);
  const Road road = a.road.empty() ? DefaultRoad() : ReadRoad(a.road);
  const PlantTruck truck =
      a.truck.empty() ? MakePlantTruck(DefaultTruck()) : ReadPlantTruck(a.truck);
  {
    // A lower bound of the drive's rows: the road at its highest speed limit, plus its stops.
    double fastest = 0.0;
    double stopped = 0.0;
    for (std::size_t j = 0; j < road.size(); ++j) {
      fastest = std::max(fastest, road.vlim[j]);
      if (j < road.stop.size()) stopped += road.stop[j];
    }
    const double rows = (road.length() / fastest + stopped) / a.dt;
    CheckMemory(rows * kBytesPerLogRow,
                "driving " + road.source + " (" + FormatNumber(road.length(), 3) +
                    " m at no more than " + FormatNumber(fastest, 3) + " m/s) at --dt " +
                    FormatNumber(a.dt) + " s",
                "use a larger --dt or a shorter road");
  }
  options.progress = [&road](double fraction) {
    Progress("simulate", FormatNumber(std::round(100 * fraction), 3) + " % of " + road.source);
  };
  Progress("simulate", "driving " + FormatNumber(road.length() / 1000.0, 6) + " km of " +
                           road.source + " at dt = " + FormatNumber(a.dt) + " s");
  const PlantResult result = SimulatePlant(road, truck, options);
  WriteLog(a.out, result.log, DescribeRun(a, truck, result.summary));
  if (!a.summary.empty()) {
    const std::string text = SummaryJson(result, a).dump(2) + "\n";
    WriteFileAtomically(a.summary, [&text](std::ostream& out) { out << text; });
  }
  Progress("simulate", "wrote " + a.out + " (" + std::to_string(result.log.rows()) + " rows, " +
                           FormatNumber(result.summary.duration, 7) + " s simulated in " +
                           FormatNumber(result.summary.wall_time, 3) + " s)");
}

}  // namespace

void AddSimulateCommand(CLI::App& app) {
  auto arguments = std::make_shared<SimulateArguments>();
  CLI::App* command = app.add_subcommand(
      "simulate",
      "Reference plant: a truck with engine, 12-speed AMT and cruise control drives a road;\n"
      "writes a measurement log with Table 6.3 noise, the truth, gear and engine speed.");
  command
      ->add_option("--road", arguments->road,
                   "road: CSV s,vlim,alt, Road_Matrix or VECTO .vdri (default: the embedded "
                   "default road, data/roads/default.csv)")
      ->check(CLI::ExistingFile);
  command
      ->add_option("--truck", arguments->truck,
                   "truck JSON, with or without 'powertrain' (default: the Table 6.1 truck "
                   "with the default VECTO 40 t powertrain)")
      ->check(CLI::ExistingFile);
  command->add_option("--seed", arguments->seed, "seed of the noise (same seed, same bytes)")
      ->capture_default_str();
  command->add_option("--dt", arguments->dt, "log step and controller period [s], 0.01 to 0.5")
      ->capture_default_str();
  command->add_option("--noise", arguments->noise, "table63: Table 6.3 deviations; none: no noise")
      ->check(CLI::IsMember({"table63", "none"}))
      ->capture_default_str();
  command
      ->add_option("--initial-speed", arguments->initial_speed,
                   "speed at the road's start [m/s]; 0: from standstill")
      ->capture_default_str();
  command->add_option("--out", arguments->out, "the measurement log to write (CSV)")->required();
  command->add_option("--summary", arguments->summary,
                      "JSON summary to write (energies in kWh, shifts, stops, gear shares)");
  command->callback([arguments] { Run(*arguments); });
}

}  // namespace longhaul::apps
