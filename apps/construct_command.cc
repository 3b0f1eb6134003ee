// `longhaul construct`: constructed data of Section 6.1.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/size_limits.h"
#include "formats/errors.h"
#include "formats/truck_file.h"
#include "problems/constructed.h"
#include "problems/driver_data.h"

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
  double speed_noise = -1.0;  // driver kinds; < 0: the kind's default
  std::string saturation;     // driver kinds; empty: the kind's default
  int stops = 0;
  double stop_duration = 30.0;
  std::string sampling = "v=instant, s=instant";
  // The truck's mass [kg] for the constructed data, a payload that differs from the truck file's
  // m (issue 21); not given: the truck file's.
  double mass = std::numeric_limits<double>::quiet_NaN();
  bool mass_given = false;  // --mass was named (its value may be anything, NaN included)
};

std::vector<std::string> DescribeRun(const ConstructArguments& a, const TruckFile& truck) {
  const models::TruckParams& p = truck.params;
  return {
      "longhaul construct --kind " + a.kind + " --duration " + FormatNumber(a.duration) + " --dt " +
          FormatNumber(a.dt) + " --seed " + std::to_string(a.seed) + " --noise " + a.noise +
          (a.truck.empty() ? "" : " --truck " + a.truck) +
          (a.speed_noise >= 0.0 ? " --speed-noise " + FormatNumber(a.speed_noise) : "") +
          (a.saturation.empty() ? "" : " --saturation " + a.saturation) +
          (a.stops > 0 ? " --stops " + std::to_string(a.stops) + " --stop-duration " +
                             FormatNumber(a.stop_duration)
                       : "") +
          (a.sampling != "v=instant, s=instant" ? " --sampling '" + a.sampling + "'" : "") +
          (a.mass_given ? " --mass " + FormatNumber(a.mass) : ""),
      std::string(a.stops > 0 ? "truth: truck model (2.4s) with stops"
                              : "truth: truck model (2.4)") +
          (a.sampling != "v=instant, s=instant"
               ? ", forward Euler (2.5) sub-steps written as step means"
               : ", forward Euler (2.5)") +
          "; m=" + FormatNumber(p.m) + " J_wheel=" + FormatNumber(p.J_wheel) +
          " r_wheel=" + FormatNumber(p.r_wheel) + " CdAf=" + FormatNumber(p.CdAf) +
          " C_roll=" + FormatNumber(p.C_roll) + " rho_a=" + FormatNumber(p.rho_a) +
          " g=" + FormatNumber(p.g) + " W=" + FormatNumber(p.W),
  };
}

// The fastest true speed a constructed log may hold [m/s] (360 km/h, as predict's --v0).
constexpr double kMaxConstructedSpeed = 100.0;

// The constructed inputs (Section 6.1, the driver kinds' set speeds) are made for a truck; a truck
// file far from one (m = 1e-9 kg) turns them into NaN rows or a drive at 506 m/s. Such a log is a
// wrong answer, not data: refused (exit 1) before anything is written.
void RequireATrucksDrive(const MeasurementLog& log, const TruckFile& truck,
                         const ConstructArguments& a) {
  RequireFiniteLog(log, "the constructed data diverged");
  const std::vector<double>& v = log.Column("v_true");
  for (std::size_t row = 0; row < v.size(); ++row) {
    if (std::abs(v[row]) <= kMaxConstructedSpeed) continue;
    throw std::runtime_error(
        "the constructed truck's speed reached " + FormatNumber(v[row], 4) + " m/s at t = " +
        FormatNumber(log.Column("t")[row]) + " s (more than " + FormatNumber(kMaxConstructedSpeed) +
        " m/s): the inputs of --kind " + a.kind + " are a truck's, and the truck " +
        (a.truck.empty() ? "(default)" : a.truck) + " with m = " + FormatNumber(truck.params.m) +
        " kg cannot follow them; give a truck's parameters; nothing was written");
  }
}

void Run(const ConstructArguments& a) {
  CheckOutputs({{"--out", a.out}}, {a.truck});
  if (a.dt > 0.0 && std::isfinite(a.duration)) {  // otherwise the options' own check says why
    CheckMemory((a.duration / a.dt + 1.0) * kBytesPerLogRow,
                "--duration " + FormatNumber(a.duration) + " s at --dt " + FormatNumber(a.dt) +
                    " s (" + FormatNumber(a.duration / a.dt + 1.0, 3) + " rows)",
                "use a larger --dt or a shorter --duration");
  }
  if (a.mass_given && !(a.mass > 0.0 && std::isfinite(a.mass))) {
    throw OptionError("--mass must be a positive, finite mass in kg, not " + FormatNumber(a.mass));
  }
  TruckFile truck = a.truck.empty() ? DefaultTruck() : ReadTruck(a.truck);
  std::string payload;
  if (a.mass_given) {
    payload = "payload: m=" + FormatNumber(a.mass) +
              " kg, not the truck file's m=" + FormatNumber(truck.params.m) +
              " kg (the truth line above has the mass used)";
    truck.params.m = a.mass;
  }
  if (a.kind == "driver1" || a.kind == "driver2") {
    if (a.stops > 0 || a.sampling != "v=instant, s=instant") {
      throw OptionError("--stops and --sampling apply to --kind rich and poor");
    }
    const bool second = a.kind == "driver2";
    // Driver #2 is the Fig. 6.19 setup: the MHE's own model, speed noise 0.05 m/s.
    DriverDataOptions driver_options = second ? Fig619DataOptions() : DriverDataOptions{};
    driver_options.duration = a.duration;
    driver_options.dt = a.dt;
    driver_options.seed = a.seed;
    if (a.speed_noise >= 0.0) driver_options.speed_noise = a.speed_noise;
    if (a.noise == "none") driver_options.power_noise = driver_options.speed_noise = 0.0;
    if (!a.saturation.empty()) {
      driver_options.saturation =
          a.saturation == "hard" ? models::Saturation::kHard : models::Saturation::kSmooth;
    }
    const models::DriverParams driver;
    const std::string limit =
        driver_options.saturation == models::Saturation::kSmooth
            ? "the smooth saturation (4.17), a=" + FormatNumber(driver.smoothness)
            : std::string("the hard power limit");
    const std::string loop =
        second ? "closed loop #2 in time (4.18): (4.2) with driver #2 (4.15)-(4.16) and " + limit +
                     ", Kb=" + FormatNumber(driver.Kb)
               : "closed loop #1 in time: (4.2) with driver #1 (4.3)-(4.5) and " + limit;
    const MeasurementLog log = ConstructDriverData(truck.params, driver, driver_options);
    RequireATrucksDrive(log, truck, a);
    WriteLog(a.out, log,
             {DescribeRun(a, truck)[0],
              loop + ", Kp=" + FormatNumber(driver.Kp) + " Ki=" + FormatNumber(driver.Ki) +
                  " pmax=" + FormatNumber(driver.pmax) + ", power noise " +
                  FormatNumber(driver_options.power_noise) + " W, speed noise " +
                  FormatNumber(driver_options.speed_noise) + " m/s"});
    return;
  }
  ConstructOptions options;
  options.kind = a.kind == "poor" ? ConstructedKind::kPoor : ConstructedKind::kRich;
  options.duration = a.duration;
  options.dt = a.dt;
  options.seed = a.seed;
  options.add_noise = a.noise == "table63";
  options.stops = a.stops;
  options.stop_duration = a.stop_duration;
  try {
    options.sampling = ParseSampling(a.sampling, "--sampling", 0, 1);
  } catch (const InputError& error) {
    throw OptionError("--sampling: " + error.message());
  }
  const MeasurementLog log = ConstructData(truck.params, options);
  RequireATrucksDrive(log, truck, a);
  std::vector<std::string> description = DescribeRun(a, truck);
  if (!payload.empty()) description.push_back(payload);
  WriteLog(a.out, log, description);
}

}  // namespace

void AddConstructCommand(CLI::App& app) {
  auto arguments = std::make_shared<ConstructArguments>();
  CLI::App* command = app.add_subcommand(
      "construct",
      "Constructed data (Section 6.1): the truck model (2.4) driven by rich or poor inputs, with\n"
      "Table 6.3 sensor noise; writes a measurement log with the truth columns.");
  command
      ->add_option("--kind", arguments->kind,
                   "rich: fluctuating torque and slope; poor: constant; driver1: closed loop #1 "
                   "with stepwise limits and hills (for fit-driver); driver2: closed loop #2 with "
                   "the smooth "
                   "saturation (for driver-mhe, Fig. 6.19)")
      ->check(CLI::IsMember({"rich", "poor", "driver1", "driver2"}))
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
  command
      ->add_option("--speed-noise", arguments->speed_noise,
                   "driver kinds: speed noise [m/s] (default: 0 for driver1, 0.05 for driver2)")
      ->check(CLI::Range(0.0, 10.0));
  command
      ->add_option("--saturation", arguments->saturation,
                   "driver kinds: hard (a real limit) or smooth ((4.17), a = 5e-6 1/W: the "
                   "MHE's own model) (default: hard for driver1, smooth for driver2, Fig. 6.19)")
      ->check(CLI::IsMember({"hard", "smooth"}));
  command
      ->add_option("--stops", arguments->stops,
                   "rich, poor: stops in the log (brake to 0, stand, launch; issue 21)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  command->add_option("--stop-duration", arguments->stop_duration, "how long each stop stands [s]")
      ->check(CLI::Range(1e-3, 1e5))
      ->capture_default_str();
  command
      ->add_option("--sampling", arguments->sampling,
                   "rich, poor: how the log samples the drive, as its '# sampling:' line "
                   "(docs/formats.md): 'v=instant, s=instant' or VECTO's 'v=step_mean, "
                   "s=step_end'")
      ->capture_default_str();
  CLI::Option* mass = command->add_option(
      "--mass", arguments->mass,
      "the truck's mass for the data [kg]: a payload other than the truck file's "
      "m (the log's truth line records it)");
  command->add_option("--out", arguments->out, "the measurement log to write (CSV)")->required();
  command->callback([arguments, mass] {
    arguments->mass_given = mass->count() > 0;
    Run(*arguments);
  });
}

}  // namespace longhaul::apps
