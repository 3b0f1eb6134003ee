// Physics checks of a reference-plant log, computed here from the log, the road and the figures
// of the truck file, independently of the plant's code:
//  - the energy balance at the wheels: ∫ τ_drive v/r dt = ∫ F_b v dt + E_roll + E_air + E_grade
//    + ΔE_kin, where E_roll = C_roll m g ∫ cos θ ds and E_grade = m g ∫ sin θ ds are path
//    integrals over the road's own segments (θ = atan(Δalt/Δs)) between the first and the last
//    position, E_air and the wheel and brake work are trapezoid sums over the log, and
//    ΔE_kin = ½ (m + J_wheel/r²)(v_end² − v_0²);
//  - the engine-speed window: with a gear engaged (gear > 0) the engine speed lies between idle
//    and the highest speed, and with the clutch closed (clutch_slip = 0) it is v i_g i_a / r.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "models/truck.h"

namespace longhaul::testing {

struct LogEnergies {
  double drive = 0;  // [J]
  double brake = 0;
  double roll = 0;
  double air = 0;
  double grade = 0;
  double kinetic = 0;
  double wheel_positive = 0;  // ∫ max(p_true, 0) dt
  double wheel_negative = 0;  // ∫ min(p_true, 0) dt
  // drive − brake − (roll + air + grade + kinetic), and relative to wheel_positive.
  double residual = 0;
  double relative_residual = 0;
};

// ∫ f(θ(s)) ds over [from, to] on the road's segments (the last segment continues beyond the
// road's end, as the plant reads it).
template <typename F>
double PathIntegral(const Road& road, double from, double to, F f) {
  double sum = 0.0;
  const std::size_t n = road.size();
  for (std::size_t j = 0; j + 1 < n; ++j) {
    const double low = std::max(from, road.s[j]);
    const double high = j + 2 == n ? to : std::min(to, road.s[j + 1]);
    if (!(high > low)) continue;
    const double theta = std::atan((road.alt[j + 1] - road.alt[j]) / (road.s[j + 1] - road.s[j]));
    sum += (high - low) * f(theta);
  }
  return sum;
}

inline LogEnergies EnergiesFromLog(const MeasurementLog& log, const Road& road,
                                   const models::TruckParams& p) {
  const std::vector<double>& t = log.Column("t");
  const std::vector<double>& s = log.Column("s_true");
  const std::vector<double>& v = log.Column("v_true");
  const std::vector<double>& drive = log.Column("tau_drive_true");
  const std::vector<double>& brake = log.Column("tau_brake_true");
  const std::vector<double>& power = log.Column("p_true");
  LogEnergies e;
  for (std::size_t k = 0; k + 1 < t.size(); ++k) {
    const double h = t[k + 1] - t[k];
    const auto trapezoid = [h](double a, double b) { return 0.5 * h * (a + b); };
    e.drive += trapezoid(drive[k] * v[k], drive[k + 1] * v[k + 1]) / p.r_wheel;
    e.brake += trapezoid(brake[k] * v[k], brake[k + 1] * v[k + 1]) / p.r_wheel;
    const auto air = [&p](double speed) {
      return 0.5 * p.rho_a * p.CdAf * (speed - p.W) * (speed - p.W) * speed;
    };
    e.air += trapezoid(air(v[k]), air(v[k + 1]));
    e.wheel_positive += trapezoid(std::max(power[k], 0.0), std::max(power[k + 1], 0.0));
    e.wheel_negative += trapezoid(std::min(power[k], 0.0), std::min(power[k + 1], 0.0));
  }
  const auto cosine = [](double theta) { return std::cos(theta); };
  const auto sine = [](double theta) { return std::sin(theta); };
  e.roll = p.C_roll * p.m * p.g * PathIntegral(road, s.front(), s.back(), cosine);
  e.grade = p.m * p.g * PathIntegral(road, s.front(), s.back(), sine);
  const double mass = p.m + p.J_wheel / (p.r_wheel * p.r_wheel);
  e.kinetic = 0.5 * mass * (v.back() * v.back() - v.front() * v.front());
  e.residual = e.drive - e.brake - (e.roll + e.air + e.grade + e.kinetic);
  e.relative_residual = e.residual / e.wheel_positive;
  return e;
}

// The driveline figures of a truck file, read from its JSON directly.
struct DrivelineFigures {
  std::vector<double> ratios;
  double axle = 0;
  double idle_rpm = 0;
  double max_rpm = 0;
  double r_wheel = 0;
};

inline DrivelineFigures ReadDrivelineFigures(const std::filesystem::path& truck_file) {
  const nlohmann::json truck = nlohmann::json::parse(ReadWholeFile(truck_file));
  const nlohmann::json& pt = truck.at("powertrain");
  DrivelineFigures d;
  d.ratios = pt.at("gearbox").at("ratios").get<std::vector<double>>();
  d.axle = pt.at("axle").at("ratio").get<double>();
  d.idle_rpm = pt.at("engine").at("idle_speed_rpm").get<double>();
  d.max_rpm = pt.at("engine").at("max_speed_rpm").get<double>();
  d.r_wheel = truck.at("r_wheel").get<double>();
  return d;
}

struct WindowCheck {
  int engaged_rows = 0;     // rows with gear > 0
  int closed_rows = 0;      // ... and the clutch closed
  double lowest_rpm = 1e9;  // over engaged rows
  double highest_rpm = 0;
  double worst_kinematic = 0;  // max |engine speed − v i_g i_a / r| / (that speed) [-]
  int outside = 0;             // engaged rows outside [idle, max]
};

inline WindowCheck CheckEngineSpeedWindow(const MeasurementLog& log, const DrivelineFigures& d) {
  constexpr double kRpm = std::numbers::pi / 30.0;
  const std::vector<double>& v = log.Column("v_true");
  const std::vector<double>& gear = log.Column("gear");
  const std::vector<double>& speed = log.Column("engine_speed");
  const std::vector<double>& slip = log.Column("clutch_slip");
  WindowCheck c;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const int g = static_cast<int>(gear[k]);
    if (g <= 0) continue;
    ++c.engaged_rows;
    const double rpm = speed[k] / kRpm;
    c.lowest_rpm = std::min(c.lowest_rpm, rpm);
    c.highest_rpm = std::max(c.highest_rpm, rpm);
    // 1e-9 relative: the window's edges themselves are allowed, up to rounding.
    if (rpm < d.idle_rpm * (1 - 1e-9) || rpm > d.max_rpm * (1 + 1e-9)) ++c.outside;
    if (slip[k] == 0.0) {
      ++c.closed_rows;
      const double kinematic =
          v[k] * d.ratios[static_cast<std::size_t>(g - 1)] * d.axle / d.r_wheel;
      c.worst_kinematic = std::max(c.worst_kinematic, std::abs(speed[k] - kinematic) / kinematic);
    }
  }
  return c;
}

}  // namespace longhaul::testing
