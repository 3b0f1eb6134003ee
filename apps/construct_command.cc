// `longhaul construct`: constructed data of Section 6.1.
#include <cstdint>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "problems/constructed.h"
#include "problems/driver_data.h"
#include "problems/errors.h"
#include "problems/truck_file.h"

namespace longhaul::apps {
namespace {

struct ConstructArguments {
  std::string kind = "rich";
  double duration = 600.0;
  double dt = 0.1;
  std::uint64_t seed = 1;
  std::string truck;
  std::string noise = "table63";
  std::string out;
};

std::vector<std::string> DescribeRun(const ConstructArguments& a, const TruckFile& truck) {
  const models::TruckParams& p = truck.params;
  return {
      "longhaul construct --kind " + a.kind + " --duration " + FormatNumber(a.duration) +
          " --dt " + FormatNumber(a.dt) + " --seed " + std::to_string(a.seed) + " --noise " +
          a.noise + (a.truck.empty() ? "" : " --truck " + a.truck),
      "truth: truck model (2.4), forward Euler (2.5); m=" + FormatNumber(p.m) +
          " J_wheel=" + FormatNumber(p.J_wheel) + " r_wheel=" + FormatNumber(p.r_wheel) +
          " CdAf=" + FormatNumber(p.CdAf) + " C_roll=" + FormatNumber(p.C_roll) +
          " rho_a=" + FormatNumber(p.rho_a) + " g=" + FormatNumber(p.g) +
          " W=" + FormatNumber(p.W),
  };
}

void Run(const ConstructArguments& a) {
  const TruckFile truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  if (a.kind == "driver1") {
    DriverDataOptions driver_options;
    driver_options.duration = a.duration;
    driver_options.dt = a.dt;
    driver_options.seed = a.seed;
    if (a.noise == "none") driver_options.power_noise = 0.0;
    const models::DriverParams driver;
    WriteLog(a.out, ConstructDriverData(truck.params, driver, driver_options),
             {DescribeRun(a, truck)[0],
              "closed loop #1 in time: (4.2) with driver #1 (4.3)-(4.5), Kp=" +
                  FormatNumber(driver.Kp) + " Ki=" + FormatNumber(driver.Ki) +
                  " pmax=" + FormatNumber(driver.pmax) + ", 2 kW power noise"});
    return;
  }
  ConstructOptions options;
  options.kind = a.kind == "poor" ? ConstructedKind::kPoor : ConstructedKind::kRich;
  options.duration = a.duration;
  options.dt = a.dt;
  options.seed = a.seed;
  options.add_noise = a.noise == "table63";
  const MeasurementLog log = ConstructData(truck.params, options);
  WriteLog(a.out, log, DescribeRun(a, truck));
}

}  // namespace

void AddConstructCommand(CLI::App& app) {
  auto arguments = std::make_shared<ConstructArguments>();
  CLI::App* command = app.add_subcommand(
      "construct",
      "Constructed data (Section 6.1): the truck model (2.4) driven by rich or poor inputs, with\n"
      "Table 6.3 sensor noise; writes a measurement log with the truth columns.");
  command->add_option("--kind", arguments->kind,
                      "rich: fluctuating torque and slope; poor: constant; driver1: closed loop #1 "
                      "with stepwise limits and hills (for fit-driver)")
      ->check(CLI::IsMember({"rich", "poor", "driver1"}))
      ->capture_default_str();
  command->add_option("--duration", arguments->duration, "length of the log [s]")
      ->check(CLI::Range(1e-3, 1e6))
      ->capture_default_str();
  command->add_option("--dt", arguments->dt, "sample step [s]")
      ->check(CLI::Range(1e-4, 10.0))
      ->capture_default_str();
  command->add_option("--seed", arguments->seed, "seed of the noise (same seed, same bytes)")
      ->capture_default_str();
  command->add_option("--truck", arguments->truck, "truck JSON (default: the Table 6.1 truck)")
      ->check(CLI::ExistingFile);
  command->add_option("--noise", arguments->noise, "table63: Table 6.3 deviations; none: no noise")
      ->check(CLI::IsMember({"table63", "none"}))
      ->capture_default_str();
  command->add_option("--out", arguments->out, "the measurement log to write (CSV)")->required();
  command->callback([arguments] { Run(*arguments); });
}

}  // namespace longhaul::apps
