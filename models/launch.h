// Launch, brakes and stops: the pieces of the reference plant's driver (problems/plant.cc) that
// closed loop #3 (models/closed_loop3.h, prediction/driver3_integrator.h) shares, written once
// here and called by both.
//
// The clutch is open (standing, rolling in neutral, in a shift's traction interruption),
// slipping (a launch: the engine held at the launch speed ω_L) or closed (P3).
// Starting gear at rest on slope θ (m_v = m + J_wheel/r², no engine inertia):
//   g_start = the highest g with (1 − ρ_start) τ_L(g)/r ≥ m_v a_start + C_roll m g cos θ
//             + ½ CdAf ρ_a W² + m g sin θ,   τ_L(g) = (P4) in g at ω_L of T_c,max(ω_L);
//   gear 1 if none                                                                       (L1)
// While the clutch slips in gear g at speed v:
//   τ_slip = max(0, (P4) in g at the input speed ω_g(v) of T_c,max(ω_L)),  m_eq = m_v      (L2)
//   the wheel torque is clamp(τ_wish, 0, τ_slip); the clutch closes once ω_g(v) ≥ ω_L      (L3)
// With the clutch open and no shift under way, for the driver's wheel-torque wish τ_w (the PI
// under the acceleration limit, with m_v):
//   g = EngageGear(v, coasting ? −∞ : τ_w) (S2); if g > 0 and (traction is wanted or the
//   driver coasts): closed in g; else if traction is wanted: g_start (L1), slipping unless
//   ω_g(v) ≥ ω_L already (closed); a start from rest counts as an upshift for the delays (L4)
//   slipping without traction wanted: open.
// Brakes keep v under v_lim = min(v_set + δ, v_brake) (δ where v_set ≥ v_δ,min):
//   a_des = ȧ_lim + (v_lim − v)/T_b,  ȧ_lim = −a_curve min(v/v_brake, 2) while
//   v_brake < v_set + δ (−a_curve for v_brake ≤ 1e-6), else 0,
//   F_b = clamp(m_eq (a_nat − a_des), 0, F_b,max)   (a_nat: the acceleration without brakes) (B1)
// Braking curve with a deceleration table a(u): v_brake(s) = D⁻¹(D(v_c) + s_c − s),
//   D(v) = ∫_0^v u/a(u) du (BrakingDistance)                                            (B3)
// Stops: the truck is at the stop when it reaches the stop's position, or when it is slower
// than v_stop = 0.3 m/s within d_stop = 3 m before it; it then stands (held by the brakes,
// clutch open, the PI's integrator reset) for the stop's time                           (B2)
//
// Units: SI; engine speeds rad/s, torques Nm, forces N.
#pragma once

#include <algorithm>
#include <limits>
#include <vector>

#include "models/powertrain.h"
#include "models/shift_strategy.h"
#include "models/truck.h"

namespace longhaul::models {

enum class Clutch {
  kOpen,      // standing, rolling in neutral or shifting: no torque at the wheels
  kSlipping,  // launch: engine at the launch speed, torque through a slipping clutch
  kClosed,    // engaged: engine speed from the vehicle speed (P3)
};

// (B2): a truck this slow this close before a stop has made it.
inline constexpr double kStopTolerance = 3.0;  // d_stop [m]
inline constexpr double kStopSpeed = 0.3;      // v_stop [m/s]

// (B2): true if a truck at `position` with speed v has reached the stop at `stop_position`.
template <typename T>
bool ReachesStop(const T& v, const T& position, const T& stop_position) {
  return (v <= T(kStopSpeed) && stop_position - position <= T(kStopTolerance)) ||
         position >= stop_position;
}

// (L1): the starting gear at rest on slope θ.
template <typename T>
int StartingGear(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p,
                 const BasicShiftRules<T>& rules, const T& theta) {
  using std::cos;
  using std::sin;
  const T needed = EquivalentMass(truck) * rules.start_acceleration +
                   truck.C_roll * truck.m * truck.g * cos(theta) +
                   T(0.5) * truck.CdAf * truck.rho_a * truck.W * truck.W +
                   truck.m * truck.g * sin(theta);
  for (int g = p.gear_count(); g >= 1; --g) {
    const T force = WheelTorqueFromClutch(p, g, rules.launch_speed,
                                          MaxClutchTorque(p.engine, rules.launch_speed)) /
                    truck.r_wheel;
    if ((T(1.0) - rules.start_torque_reserve) * force >= needed) return g;
  }
  return 1;
}

// (L2): the most wheel torque of a clutch slipping in gear g at speed v [Nm] (≥ 0).
template <typename T>
T SlipWheelTorque(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p, int gear,
                  const T& v, const T& launch_speed) {
  const T w = EngineSpeed(p, gear, v, truck.r_wheel);
  return std::max(T(0.0),
                  WheelTorqueFromClutch(p, gear, w, MaxClutchTorque(p.engine, launch_speed)));
}

// (L3): the slipping clutch can close in gear g at speed v.
template <typename T>
bool ClutchCanClose(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p, int gear,
                    const T& v, const T& launch_speed) {
  return EngineSpeed(p, gear, v, truck.r_wheel) >= launch_speed;
}

// What (L4) decides for an open or slipping clutch.
struct ClutchDecision {
  Clutch clutch = Clutch::kOpen;
  int gear = 0;
  bool started = false;  // a start in the starting gear (counts as an upshift for the delays)
};

// (L4) with the clutch open (no shift under way) in gear `gear` (0: neutral).
template <typename T>
ClutchDecision DecideOpenClutch(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p,
                                const BasicShiftRules<T>& rules, int gear, const T& v,
                                const T& theta, const T& wish, bool coasting, bool wants_traction) {
  const T wheel = coasting ? T(-std::numeric_limits<double>::infinity()) : wish;
  const int g = EngageGear(truck, p, rules, v, wheel);
  if (g > 0 && (wants_traction || coasting)) return {Clutch::kClosed, g, false};
  if (wants_traction) {
    const int start = StartingGear(truck, p, rules, theta);
    const bool closes = ClutchCanClose(truck, p, start, v, rules.launch_speed);
    return {closes ? Clutch::kClosed : Clutch::kSlipping, start, true};
  }
  return {Clutch::kOpen, gear, false};
}

// (L3)–(L4) with the clutch slipping in gear `gear`.
template <typename T>
ClutchDecision DecideSlippingClutch(const BasicTruckParams<T>& truck,
                                    const BasicPowertrainParams<T>& p,
                                    const BasicShiftRules<T>& rules, int gear, const T& v,
                                    bool wants_traction) {
  if (!wants_traction) return {Clutch::kOpen, 0, false};
  if (ClutchCanClose(truck, p, gear, v, rules.launch_speed)) return {Clutch::kClosed, gear, false};
  return {Clutch::kSlipping, gear, false};
}

// (B1): the brake force [N] that keeps v under min(v_set + δ, v_brake). `overspeed` is δ where
// it applies (0 otherwise), `curve_deceleration` a_curve of the braking curve at v_brake,
// `natural` the acceleration without brakes [m/s²], `mass` m_eq.
template <typename T>
T BrakeForce(const T& mass, const T& natural, const T& v, const T& v_set, const T& overspeed,
             const T& v_brake, const T& curve_deceleration, const T& time_constant,
             const T& max_force) {
  T limit = v_set + overspeed;
  T limit_rate = T(0.0);
  if (v_brake < limit) {
    limit = v_brake;
    limit_rate =
        -curve_deceleration * (v_brake > T(1e-6) ? std::min(T(v / v_brake), T(2.0)) : T(1.0));
  }
  const T desired = limit_rate + (limit - v) / time_constant;
  return std::clamp(T(mass * (natural - desired)), T(0.0), max_force);
}

// (R3) of the plant, (D1) of closed loop #3 with a deceleration table: D(v) = ∫_0^v u/a(u) du for
// a deceleration table a(u) > 0, tabulated every 0.01 m/s up to 70 m/s (midpoint rule), with its
// inverse. D(v) is the distance needed to brake from v to standstill; the braking curve before a
// lower limit v_c at s_c is v_brake(s) = D⁻¹(D(v_c) + s_c − s).
class BrakingDistance {
 public:
  BrakingDistance(const std::vector<double>& speed, const std::vector<double>& limit) {
    distance_.push_back(0.0);
    for (int i = 0; i < kPoints; ++i) {
      const double middle = (i + 0.5) * kStep;
      distance_.push_back(distance_.back() +
                          kStep * middle / InterpolateTable(speed, limit, middle));
    }
  }
  double operator()(double v) const {
    const double x = std::clamp(v, 0.0, kPoints * kStep) / kStep;
    const int i = std::min(static_cast<int>(x), kPoints - 1);
    return distance_[i] + (x - i) * (distance_[i + 1] - distance_[i]);
  }
  double Inverse(double d) const {
    if (!(d > 0.0)) return 0.0;
    if (d >= distance_.back()) return kPoints * kStep;
    const auto hi = std::upper_bound(distance_.begin(), distance_.end(), d);
    const int i = static_cast<int>(hi - distance_.begin()) - 1;
    return (i + (d - distance_[i]) / (distance_[i + 1] - distance_[i])) * kStep;
  }

 private:
  static constexpr double kStep = 0.01;  // [m/s]
  static constexpr int kPoints = 7000;   // up to 70 m/s
  std::vector<double> distance_;
};

}  // namespace longhaul::models
