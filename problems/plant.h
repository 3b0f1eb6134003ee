// The reference plant: a long-haul truck with engine, 12-speed AMT and cruise control driving a
// road, simulated in time, written as a measurement log. Of higher fidelity than the thesis's
// models, so that their mismatch is real: gear shifts with traction interruptions (the torque
// dips of Fig. 4.1), full-load torque that depends on gear and engine speed (no constant p_max),
// engine drag, brakes and stops. docs/method.md, "Reference plant", maps each equation to code.
//
// Motion (time domain, fixed log step dt, RK4 substeps with the commands held):
//   ṡ = v,  m_eq v̇ = τ_c/r − F_b − (F_r + F_a + m g sin θ)                            (R1)
//   with F_r, F_a of (2.1), m_eq of (P5) (the engine's inertia only while coupled), τ_c the
//   wheel torque of the clutch torque (P4) (0 while the clutch is open), F_b ≥ 0 the brakes.
//   The wheel torque the log reports satisfies (2.4) exactly with m + J_wheel/r²:
//   τ = τ_c − r (m_eq − m − J_wheel/r²) v̇ − r F_b                                       (R2)
//   θ(s) is the slope of the road segment under the truck, atan(Δalt/Δs).
// Driver and cruise controller (once per log step):
//   v_set(s) = the road's speed limit (a stop point's 0 is replaced by the next limit)
//   v_brake(s) = the braking curve: the highest speed from which the deceleration table
//     reaches every lower limit ahead (and the next stop) in time, D(v) ≤ D(v_c) + s_c − s,
//     D(v) = ∫_0^v u/a_dec(u) du                                                        (R3)
//   e = min(v_set, v_brake) − v,  τ_pi = K_p e + I,  τ_req = clamp(τ_pi, τ_drag, τ_max)
//   İ = K_i e + (τ_req − τ_pi)/K_b  (frozen while the clutch is open)                  (R4)
//   τ_max = min(full-load wheel torque of the gear, r (m_eq a_acc(v) + F_r + F_a + m g sin θ))
//   coasting (τ_req = τ_drag) when v is above the look-ahead curve (R3 with a constant
//   lookahead deceleration) and above its minimum speed;
//   brakes: F_b = clamp(m_eq (a_nat − a_des), 0, m a_brake,max), a_des = a_lim + (v_lim − v)/T_b,
//   v_lim = min(v_brake, v_set + overspeed)                                             (R5)
// Gears: VECTO's AMT strategy (powertrain_file.h, ShiftStrategy): polygons (P6), skip gears and
// early upshifts with the torque reserve, minimum time between shifts and VECTO 3.x's delays
// between up- and downshifts, traction interruption (gear 0 in the log), a starting gear and
// clutch slip at launch (engine at launch speed).
// Stops: the braking curve ends at the stop; the truck stands there for the stop time.
//
// Throws OptionError for invalid options, InputError (naming the road and the position) for a
// gradient steeper than the truck can climb in its lowest gear, or a truck that stalls.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "formats/measurement_log.h"
#include "formats/powertrain_file.h"
#include "formats/road.h"
#include "problems/measurement_noise.h"

namespace longhaul {

struct PlantOptions {
  double dt = 0.1;           // log step and controller period [s], 0.01 ≤ dt ≤ 0.5
  int substeps = 4;          // RK4 steps per dt (1–100)
  bool add_noise = true;     // false: the measured columns equal the truth
  NoiseDeviations noise;     // Table 6.3 deviations
  std::uint64_t seed = 1;    // seed of the noise; same seed, same log, bit for bit
  double initial_speed = 0;  // [m/s] at the road's start; 0: from standstill
  double max_time = 0;       // cap on the simulated time [s]; 0: automatic (generous)
  // Called with the share of the road covered, about every 10 %; may be empty.
  std::function<void(double)> progress;

  // False, with the reason in *why, if a field is out of range.
  bool IsValid(std::string* why) const;
};

// Energies over the drive [J], integrated by the plant (trapezoid on its RK4 substeps).
struct PlantEnergies {
  double wheel_positive = 0;     // ∫ max(τ v/r, 0) dt, τ of (R2): VECTO's positive Pwheel
  double wheel_negative = 0;     // ∫ min(τ v/r, 0) dt (≤ 0)
  double drive = 0;              // ∫ τ_drive v/r dt, the driveline's net work at the wheels
  double brake = 0;              // ∫ F_b v dt (≥ 0), service brake and retarder
  double retarder = 0;           // its retarder share
  double roll = 0;               // ∫ F_r v dt
  double air = 0;                // ∫ F_a v dt
  double grade = 0;              // ∫ m g sin θ v dt
  double kinetic = 0;            // ½ (m + J_wheel/r²)(v_end² − v_0²)
  double engine_positive = 0;    // ∫ max(T_e ω_e, 0) dt at the flywheel
  double auxiliary = 0;          // ∫ P_aux dt while the engine runs
  double transmission_loss = 0;  // gearbox and axle losses
  // drive − brake − (roll + air + grade + kinetic): zero but for integration error.
  double residual = 0;
};

struct PlantSummary {
  double duration = 0;            // simulated time [s]
  double distance = 0;            // travelled [m]
  int shifts = 0;                 // gear changes
  double moving_time = 0;         // time with v > 0 [s]
  std::vector<double> gear_time;  // moving time in gear g [s]; [0] = clutch open (shifting)
  int stops = 0;                  // stops made
  PlantEnergies energy;
  double wall_time = 0;  // measured [s]
};

struct PlantResult {
  MeasurementLog log;
  PlantSummary summary;
};

// The columns of the plant's log, in order:
//   t,s,v,tau,theta (measured: truth + Table 6.3 noise), p (= tau·v/r_wheel, measured),
//   vref (the cruise set speed v_set [m/s], 0 while standing at a stop),
//   s_true,v_true,tau_true,theta_true,p_true (truth; tau of (R2), p = tau v/r),
//   gear (0: clutch open: shifting or standing), engine_speed [rad/s], engine_torque [Nm] (at
//   the flywheel, auxiliaries included), tau_drive_true, tau_brake_true [Nm] (tau_true =
//   tau_drive_true − tau_brake_true), clutch_slip (1 while the clutch slips at launch),
//   vtarget (the speed the PI tracks, min(v_set, v_brake) [m/s]).
extern const std::vector<std::string> kPlantColumns;

// Drives `truck` along `road` from its start to its end (or its final stop).
PlantResult SimulatePlant(const Road& road, const PlantTruck& truck, const PlantOptions& options);

// Throws InputError if a road segment is steeper than the truck can climb in its lowest gear
// at full load (naming the road, the position and both forces). SimulatePlant calls it first.
void CheckClimbable(const Road& road, const PlantTruck& truck);

}  // namespace longhaul
