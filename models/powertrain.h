// The reference plant's powertrain: engine, gearbox and axle, and the gear-shift polygons.
// Higher fidelity than the thesis's models (which see only the wheel torque, (2.4), or a wheel
// power with a constant limit, (4.2)/(4.5)); the thesis names these effects as what its driver
// model misses: gear shifts and torque levels that change with the gear (Fig. 4.1, Sec. 6.4).
//
// Engine (as VECTO's .vfld full-load curve):
//   T_full(ω), T_drag(ω)        full-load and motoring (drag) torque, linear between the points
//                               of the curve and held beyond its ends [Nm]; T_drag ≤ 0
//   T_aux(ω) = P_aux / ω         torque taken by the auxiliaries (fan, compressor, ...) [Nm]
//   T_c ∈ [T_drag − T_aux, T_full − T_aux]   the engine's torque less the auxiliaries', into
//                               the driveline; the engine's inertia is not subtracted here but
//                               lumped into the equivalent mass (P5), so the engine makes
//                               T_e = T_c + T_aux ≤ T_full
// Transmission loss (VECTO's .vtlm: loss maps that are linear in speed and torque):
//   L(ω_in, T_in) = c_0 + c_1 ω_in + c_2 |T_in|,     T_out = (T_in − L) i          (P1)
//   for both directions of the power flow (driving: T_in > 0; motoring: T_in < 0), so the
//   output torque is continuous and strictly increasing in T_in when c_2 < 1; its inverse is
//   T_in = x/(1 − c_2) if x ≥ 0 else x/(1 + c_2), with x = T_out/i + c_0 + c_1 ω_in.   (P2)
// Driveline, gear g with ratio i_g and the axle (final drive) ratio i_a:
//   ω_e = v i_g i_a / r_wheel                 engine speed with the clutch closed   (P3)
//   τ_drive = axle(gear(T_c))                 wheel torque from the clutch torque    (P4)
//     gear: (P1) with ω_in = ω_e, ratio i_g; axle: (P1) with ω_in = ω_e/i_g, ratio i_a
//   m_eq = m + J_wheel/r_wheel² + J_engine (i_g i_a / r_wheel)²                     (P5)
//     the rotating inertias lumped into an equivalent mass (the engine's only while coupled)
// Shift polygons (VECTO's .vgbs): down- and up-shift engine speeds against the engine torque,
//   ω_down(T_e), ω_up(T_e), linear between the points and held beyond the ends.      (P6)
//
// Units: SI. Engine speeds ω in rad/s (files may give rpm; problems/plant converts), torques in
// Nm, powers in W, inertias in kg m², v in m/s. Gears are numbered 1 (lowest) to gears.size().
// Templated on the scalar like the other models (double, ceres::Jet); tables are std::vector of
// the scalar, their abscissae strictly increasing (the plant's parser checks that).
#pragma once

#include <cstddef>
#include <vector>

#include "models/truck.h"

namespace longhaul::models {

// Linear interpolation in a table (x strictly increasing, at least one point), held constant
// beyond its first and last points.
template <typename T>
T InterpolateTable(const std::vector<T>& x, const std::vector<T>& y, const T& at) {
  if (x.size() == 1 || !(at > x.front())) return y.front();
  if (!(at < x.back())) return y.back();
  std::size_t hi = 1;
  while (!(at < x[hi])) ++hi;  // x[hi − 1] ≤ at < x[hi]
  const std::size_t lo = hi - 1;
  const T weight = (at - x[lo]) / (x[hi] - x[lo]);
  return y[lo] + weight * (y[hi] - y[lo]);
}

// (P1): a transmission's torque loss, linear in input speed and |input torque|.
template <typename T>
struct BasicTransmissionLoss {
  T constant = T(0.0);   // c_0 [Nm]
  T per_speed = T(0.0);  // c_1 [Nm s/rad] (per rad/s of input speed)
  T fraction = T(0.0);   // c_2 [-], 0 ≤ c_2 < 1
};

// (P1): T_out = (T_in − c_0 − c_1 ω_in − c_2 |T_in|) i.
template <typename T>
T TransmissionOutputTorque(const BasicTransmissionLoss<T>& loss, const T& ratio,
                           const T& input_speed, const T& input_torque) {
  const T magnitude = input_torque < T(0.0) ? -input_torque : input_torque;
  return (input_torque - loss.constant - loss.per_speed * input_speed - loss.fraction * magnitude) *
         ratio;
}

// (P2): the input torque that gives `output_torque`, the inverse of (P1).
template <typename T>
T TransmissionInputTorque(const BasicTransmissionLoss<T>& loss, const T& ratio,
                          const T& input_speed, const T& output_torque) {
  const T x = output_torque / ratio + loss.constant + loss.per_speed * input_speed;
  return x < T(0.0) ? x / (T(1.0) + loss.fraction) : x / (T(1.0) - loss.fraction);
}

template <typename T>
struct BasicEngineParams {
  std::vector<T> speed;        // full-load curve: engine speeds ω [rad/s], strictly increasing
  std::vector<T> full_torque;  // full-load torque at those speeds [Nm], > 0
  std::vector<T> drag_torque;  // motoring (drag) torque at those speeds [Nm], ≤ 0
  T idle_speed = T(0.0);       // idle speed [rad/s]: the lowest speed with the clutch closed
  T max_speed = T(0.0);        // highest engine speed [rad/s]
  T inertia = T(0.0);          // rotating inertia of the engine (flywheel included) [kg m²]
  T auxiliary_power = T(0.0);  // power taken by the auxiliaries [W]
};

template <typename T>
T FullLoadTorque(const BasicEngineParams<T>& engine, const T& speed) {
  return InterpolateTable(engine.speed, engine.full_torque, speed);
}

template <typename T>
T DragTorque(const BasicEngineParams<T>& engine, const T& speed) {
  return InterpolateTable(engine.speed, engine.drag_torque, speed);
}

// T_aux = P_aux / ω, with ω kept at or above idle (the engine never runs slower).
template <typename T>
T AuxiliaryTorque(const BasicEngineParams<T>& engine, const T& speed) {
  const T running = speed < engine.idle_speed ? engine.idle_speed : speed;
  return engine.auxiliary_power / running;
}

// The clutch-torque range of the engine at speed ω: [T_drag − T_aux, T_full − T_aux] [Nm].
template <typename T>
T MaxClutchTorque(const BasicEngineParams<T>& engine, const T& speed) {
  return FullLoadTorque(engine, speed) - AuxiliaryTorque(engine, speed);
}
template <typename T>
T MinClutchTorque(const BasicEngineParams<T>& engine, const T& speed) {
  return DragTorque(engine, speed) - AuxiliaryTorque(engine, speed);
}

template <typename T>
struct BasicGear {
  T ratio = T(1.0);               // i_g [-]
  BasicTransmissionLoss<T> loss;  // at the gearbox input (engine side)
};

template <typename T>
struct BasicPowertrainParams {
  BasicEngineParams<T> engine;
  std::vector<BasicGear<T>> gears;     // gear 1 (highest ratio) to the top gear
  T axle_ratio = T(1.0);               // i_a [-]
  BasicTransmissionLoss<T> axle_loss;  // at the axle input (gearbox output side)

  int gear_count() const { return static_cast<int>(gears.size()); }
  // Gear number g (1-based).
  const BasicGear<T>& gear(int g) const { return gears[static_cast<std::size_t>(g - 1)]; }
};
using PowertrainParams = BasicPowertrainParams<double>;
using EngineParams = BasicEngineParams<double>;
using TransmissionLoss = BasicTransmissionLoss<double>;
using Gear = BasicGear<double>;

// i_g i_a of gear g.
template <typename T>
T TotalRatio(const BasicPowertrainParams<T>& p, int gear) {
  return p.gear(gear).ratio * p.axle_ratio;
}

// (P3): engine speed with the clutch closed in gear g at vehicle speed v [rad/s].
template <typename T>
T EngineSpeed(const BasicPowertrainParams<T>& p, int gear, const T& v, const T& r_wheel) {
  return v * TotalRatio(p, gear) / r_wheel;
}

// (P4): wheel torque from clutch torque T_c in gear g at engine speed ω_e [Nm].
template <typename T>
T WheelTorqueFromClutch(const BasicPowertrainParams<T>& p, int gear, const T& engine_speed,
                        const T& clutch_torque) {
  const BasicGear<T>& g = p.gear(gear);
  const T gearbox_out = TransmissionOutputTorque(g.loss, g.ratio, engine_speed, clutch_torque);
  return TransmissionOutputTorque(p.axle_loss, p.axle_ratio, engine_speed / g.ratio, gearbox_out);
}

// The inverse of (P4): the clutch torque that gives wheel torque τ in gear g [Nm].
template <typename T>
T ClutchTorqueForWheel(const BasicPowertrainParams<T>& p, int gear, const T& engine_speed,
                       const T& wheel_torque) {
  const BasicGear<T>& g = p.gear(gear);
  const T gearbox_out =
      TransmissionInputTorque(p.axle_loss, p.axle_ratio, engine_speed / g.ratio, wheel_torque);
  return TransmissionInputTorque(g.loss, g.ratio, engine_speed, gearbox_out);
}

// (P5): m + J_wheel/r² + J_engine (i_g i_a/r)², the engine coupled in gear g [kg]. With
// gear = 0 (clutch open or slipping) the engine's inertia is not included.
template <typename T>
T CoupledEquivalentMass(const BasicTruckParams<T>& truck, const BasicPowertrainParams<T>& p,
                        int gear) {
  const T base = EquivalentMass(truck);
  if (gear <= 0) return base;
  const T ratio = TotalRatio(p, gear) / truck.r_wheel;
  return base + p.engine.inertia * ratio * ratio;
}

// (P6): shift polygons, engine speeds against engine torque.
template <typename T>
struct BasicShiftPolygon {
  std::vector<T> torque;      // engine torque [Nm], strictly increasing
  std::vector<T> down_speed;  // shift down below this engine speed [rad/s]
  std::vector<T> up_speed;    // shift up above this engine speed [rad/s]
};
using ShiftPolygon = BasicShiftPolygon<double>;

template <typename T>
T DownshiftSpeed(const BasicShiftPolygon<T>& polygon, const T& engine_torque) {
  return InterpolateTable(polygon.torque, polygon.down_speed, engine_torque);
}

template <typename T>
T UpshiftSpeed(const BasicShiftPolygon<T>& polygon, const T& engine_torque) {
  return InterpolateTable(polygon.torque, polygon.up_speed, engine_torque);
}

}  // namespace longhaul::models
