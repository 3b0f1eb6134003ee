// The reference plant (problems/plant.h): the simulation loop, the cruise controller, the shift
// logic and the braking curves. Derivations only; the equations are in the header.
#include "problems/plant.h"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "formats/errors.h"
#include "models/integrators.h"
#include "models/launch.h"
#include "models/powertrain.h"
#include "models/shift_strategy.h"
#include "models/truck.h"
#include "problems/random.h"

namespace longhaul {

const std::vector<std::string> kPlantColumns = {"t",
                                                "s",
                                                "v",
                                                "tau",
                                                "theta",
                                                "p",
                                                "vref",
                                                "s_true",
                                                "v_true",
                                                "tau_true",
                                                "theta_true",
                                                "p_true",
                                                "gear",
                                                "engine_speed",
                                                "engine_torque",
                                                "tau_drive_true",
                                                "tau_brake_true",
                                                "clutch_slip",
                                                "vtarget"};

bool PlantOptions::IsValid(std::string* why) const {
  const auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (!(dt >= 0.01 && dt <= 0.5)) {
    return fail("dt = " + std::to_string(dt) +
                " s is out of range (0.01 <= dt <= 0.5 s; it is also the controller's period)");
  }
  if (substeps < 1 || substeps > 100) return fail("substeps must be between 1 and 100");
  if (!(initial_speed >= 0.0 && initial_speed <= 50.0)) {
    return fail("the initial speed must be between 0 and 50 m/s");
  }
  if (!(max_time >= 0.0) || !std::isfinite(max_time)) {
    return fail("max_time must be a finite number >= 0 (0: automatic)");
  }
  if (!(noise.s >= 0 && noise.v >= 0 && noise.tau >= 0 && noise.theta >= 0)) {
    return fail("noise deviations must not be negative");
  }
  return true;
}

namespace {

using models::PowertrainParams;
using models::TruckParams;

constexpr double kRpm = std::numbers::pi / 30.0;  // rad/s per rpm
constexpr double kStallTime = 120.0;              // [s] at rest away from a stop: stalled
constexpr double kInfinity = std::numeric_limits<double>::infinity();

std::string Format(double value, int digits = 6) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
  return buffer;
}

using models::BrakingDistance;  // (R3)'s D(v), models/launch.h

// The road as the plant reads it: slopes and set speeds per segment, the keys of the braking
// and coasting curves per point, and the stops.
struct RoadProfile {
  std::vector<double> s;          // points [m]
  std::vector<double> theta;      // segment j = [s_j, s_{j+1}) slope [rad]
  std::vector<double> vset;       // segment j set speed [m/s] (> 0)
  std::vector<double> brake_key;  // K_j = min over lower limits at i ≥ j of D_brake(vset_i) + s_i
  std::vector<double> coast_key;  // the same with D_coast
  std::vector<std::size_t> stops;  // points with a stop time

  std::size_t segments() const { return s.size() - 1; }
  // The segment holding s (the first for s below the road, the last beyond it), searched from
  // `hint` (positions change little between calls).
  std::size_t Segment(double position, std::size_t hint) const {
    std::size_t j = std::min(hint, segments() - 1);
    while (j + 1 < segments() && position >= s[j + 1]) ++j;
    while (j > 0 && position < s[j]) --j;
    return j;
  }
};

RoadProfile MakeProfile(const Road& road, const BrakingDistance& braking,
                        double lookahead_deceleration) {
  RoadProfile p;
  const std::size_t n = road.size();
  p.s = road.s;
  for (std::size_t j = 0; j + 1 < n; ++j) {
    p.theta.push_back(std::atan((road.alt[j + 1] - road.alt[j]) / (road.s[j + 1] - road.s[j])));
  }
  // A stop point's vlim 0 holds until the next point in a compressed cycle; the truck drives
  // there at the next limit (or the previous one at the road's end).
  p.vset.assign(n - 1, 0.0);
  double next_limit = 0.0;
  for (std::size_t j = n - 1; j-- > 0;) {
    if (road.vlim[j] > 0.0) next_limit = road.vlim[j];
    p.vset[j] = road.vlim[j] > 0.0 ? road.vlim[j] : next_limit;
  }
  double previous_limit = 0.0;
  for (std::size_t j = 0; j + 1 < n; ++j) {
    if (p.vset[j] > 0.0) previous_limit = p.vset[j];
    if (!(p.vset[j] > 0.0)) p.vset[j] = previous_limit;
  }
  for (std::size_t j = 0; j < n; ++j) {
    if (!road.stop.empty() && road.stop[j] > 0.0) p.stops.push_back(j);
  }
  const auto coast = [lookahead_deceleration](double v) {
    return lookahead_deceleration > 0.0 ? v * v / (2.0 * lookahead_deceleration) : 0.0;
  };
  p.brake_key.assign(n, kInfinity);
  p.coast_key.assign(n, kInfinity);
  // Only a lower limit is a target: a point that keeps or raises the set speed is not.
  for (std::size_t j = n - 1; j-- > 1;) {
    p.brake_key[j] = p.brake_key[j + 1];
    p.coast_key[j] = p.coast_key[j + 1];
    if (p.vset[j] < p.vset[j - 1]) {
      p.brake_key[j] = std::min(p.brake_key[j], braking(p.vset[j]) + p.s[j]);
      p.coast_key[j] = std::min(p.coast_key[j], coast(p.vset[j]) + p.s[j]);
    }
  }
  if (n > 1) {
    p.brake_key[0] = p.brake_key[1];
    p.coast_key[0] = p.coast_key[1];
  }
  return p;
}

// What the clutch does during one log step (models/launch.h).
using models::Clutch;

// The commands held over one log step.
struct Commands {
  Clutch clutch = Clutch::kOpen;
  int gear = 0;                // the gear in the power path (0 if the clutch is open)
  double clutch_torque = 0.0;  // requested T_c [Nm], clamped to the engine's range as ω moves
  double brake_force = 0.0;    // F_b [N]
  bool held = false;           // at rest on the brakes (standing at a stop)
};

// Everything that follows from the state and the commands at one instant.
struct Instant {
  double theta = 0;           // [rad]
  double resistance = 0;      // F_r + F_a + m g sin θ [N]
  double roll = 0;            // F_r [N]
  double air = 0;             // F_a [N]
  double grade_force = 0;     // m g sin θ [N]
  double coupled_torque = 0;  // τ_c, the wheel torque of the clutch torque [Nm]
  double clutch_torque = 0;   // T_c after clamping [Nm]
  double input_speed = 0;     // gearbox input speed [rad/s]
  double mass = 0;            // m_eq [kg]
  double acceleration = 0;    // v̇ [m/s²]
  double drive_torque = 0;    // τ_drive of (R2) [Nm]
};

class Simulator {
 public:
  Simulator(const Road& road, const PlantTruck& truck, const PlantOptions& options)
      : road_(road),
        truck_(truck.truck.params),
        powertrain_(truck.powertrain.params),
        shift_(truck.powertrain.shift),
        rules_(ShiftRulesOf(truck.powertrain.shift)),
        cruise_(truck.powertrain.cruise),
        options_(options),
        braking_(cruise_.deceleration_speed, cruise_.deceleration_limit),
        profile_(MakeProfile(road, braking_, cruise_.lookahead_deceleration)),
        vehicle_mass_(models::EquivalentMass(truck_)),
        noise_(options.seed) {}

  PlantResult Run();

 private:
  // ---- Powertrain helpers ----
  double GearSpeed(int gear, double v) const {
    return models::EngineSpeed(powertrain_, gear, v, truck_.r_wheel);
  }
  double WheelTorque(int gear, double input_speed, double clutch_torque) const {
    return models::WheelTorqueFromClutch(powertrain_, gear, input_speed, clutch_torque);
  }
  double ClutchTorque(int gear, double input_speed, double wheel_torque) const {
    return models::ClutchTorqueForWheel(powertrain_, gear, input_speed, wheel_torque);
  }
  double CoupledMass(int gear) const {
    return models::CoupledEquivalentMass(truck_, powertrain_, gear);
  }
  const models::EngineParams& engine() const { return powertrain_.engine; }
  int top_gear() const { return powertrain_.gear_count(); }

  // The state-dependent part of (R1)/(R2) under `commands`.
  Instant Evaluate(double s, double v, const Commands& commands) {
    Instant x;
    segment_ = profile_.Segment(s, segment_);
    x.theta = profile_.theta[segment_];
    const double cos_theta = std::cos(x.theta);
    const double relative = v - truck_.W;
    x.roll = truck_.C_roll * truck_.m * truck_.g * cos_theta;
    x.air = 0.5 * truck_.CdAf * truck_.rho_a * relative * relative;
    x.grade_force = truck_.m * truck_.g * std::sin(x.theta);
    x.resistance = x.roll + x.air + x.grade_force;
    x.mass = vehicle_mass_;
    if (commands.clutch == Clutch::kClosed) {
      x.input_speed = GearSpeed(commands.gear, v);
      x.clutch_torque =
          std::clamp(commands.clutch_torque, models::MinClutchTorque(engine(), x.input_speed),
                     models::MaxClutchTorque(engine(), x.input_speed));
      x.coupled_torque = WheelTorque(commands.gear, x.input_speed, x.clutch_torque);
      x.mass = CoupledMass(commands.gear);
    } else if (commands.clutch == Clutch::kSlipping) {
      x.input_speed = GearSpeed(commands.gear, v);
      x.clutch_torque = std::clamp(commands.clutch_torque, 0.0,
                                   models::MaxClutchTorque(engine(), shift_.launch_speed));
      x.coupled_torque = std::max(0.0, WheelTorque(commands.gear, x.input_speed, x.clutch_torque));
    }
    x.acceleration =
        (x.coupled_torque / truck_.r_wheel - commands.brake_force - x.resistance) / x.mass;
    // At rest the brakes hold the truck: it never rolls back, nor away while it stands.
    if ((v <= 0.0 && x.acceleration < 0.0) || commands.held) x.acceleration = 0.0;
    x.drive_torque = x.coupled_torque - truck_.r_wheel * (x.mass - vehicle_mass_) * x.acceleration;
    return x;
  }

  // ---- Driver ----
  double NextStopPosition() const {
    return next_stop_ < profile_.stops.size() ? profile_.s[profile_.stops[next_stop_]] : kInfinity;
  }
  // v_brake(s) of (R3) in segment j, the next stop included.
  double BrakeCurve(double s, std::size_t j) const {
    const double key = std::min(profile_.brake_key[j + 1], NextStopPosition());
    return braking_.Inverse(key - s);
  }
  double CoastCurve(double s, std::size_t j) const {
    if (!(cruise_.lookahead_deceleration > 0.0)) return kInfinity;
    const double key = std::min(profile_.coast_key[j + 1], NextStopPosition());
    const double d = key - s;
    return d > 0.0 ? std::sqrt(2.0 * cruise_.lookahead_deceleration * d) : 0.0;
  }
  double AccelerationLimit(double v) const {
    return models::InterpolateTable(cruise_.acceleration_speed, cruise_.acceleration_limit, v);
  }
  double DecelerationLimit(double v) const {
    return models::InterpolateTable(cruise_.deceleration_speed, cruise_.deceleration_limit, v);
  }

  // The wheel-torque range of gear g with the clutch closed at speed v.
  using Range = models::WheelTorqueRange<double>;
  Range ClosedRange(int gear, double v) const {
    return models::ClosedWheelTorqueRange(truck_, powertrain_, gear, v);
  }
  // The engine (flywheel) torque that delivers wheel torque `wheel` in gear g at speed v
  // ((S1) of models/shift_strategy.h).
  double PolygonTorque(int gear, double v, double wheel) const {
    return models::PolygonTorque(truck_, powertrain_, gear, v, wheel);
  }
  // (S2): gear g can take wheel torque `wheel` at speed v with `reserve` of its full load free.
  bool GearFits(int gear, double v, double wheel, double reserve) const {
    return models::GearFits(truck_, powertrain_, rules_, gear, v, wheel, reserve);
  }
  // The highest gear in which the truck can start at rest on slope θ ((L1) of models/launch.h).
  int StartingGear(double theta) const {
    return models::StartingGear(truck_, powertrain_, rules_, theta);
  }
  // The gear to engage from neutral at speed v for wheel torque `wheel`: the highest that fits
  // with the reserve, else the lowest whose engine speed is in its window; 0 if none.
  int EngageGear(double v, double wheel) const {
    return models::EngageGear(truck_, powertrain_, rules_, v, wheel);
  }

  void StartShift(int target) {
    (target > gear_ ? since_upshift_ : since_downshift_) = 0.0;
    shifting_ = true;
    shift_target_ = target;
    shift_from_speed_ = engine_speed_;
    shift_left_ = shift_.traction_interruption;
    since_shift_ = 0.0;
    ++shifts_;
    if (!(shift_left_ > 0.0)) {  // no interruption: engage at once
      shifting_ = false;
      gear_ = target;
      clutch_ = Clutch::kClosed;
    } else {
      gear_ = target;
      clutch_ = Clutch::kOpen;
    }
  }

  // One control update at the current state: the gear logic and the commands for the step.
  void Control();

  // ---- Output ----
  void Record(const Instant& now);
  void Integrate();
  [[noreturn]] void Fail(const std::string& message) const {
    throw InputError(road_.source, 0, 0, message);
  }

  const Road& road_;
  const TruckParams truck_;
  const PowertrainParams powertrain_;
  const ShiftStrategy shift_;
  const models::ShiftRules rules_;  // the same, for models/shift_strategy.h
  const CruiseControl cruise_;
  const PlantOptions options_;
  const BrakingDistance braking_;
  const RoadProfile profile_;
  const double vehicle_mass_;  // m + J_wheel/r² [kg]
  NormalGenerator noise_;

  // State.
  double t_ = 0.0;
  long step_ = 0;
  double s_ = 0.0;
  double v_ = 0.0;
  std::size_t segment_ = 0;
  Clutch clutch_ = Clutch::kOpen;
  int gear_ = 0;  // the selected gear (the shift's target while shifting)
  bool shifting_ = false;
  int shift_target_ = 0;
  double shift_left_ = 0.0;  // [s] of traction interruption left
  double shift_from_speed_ = 0.0;
  double since_shift_ = kInfinity;  // [s]
  double since_upshift_ = kInfinity;
  double since_downshift_ = kInfinity;
  double previous_v_ = 0.0;  // at the previous control step [m/s]
  double integral_ = 0.0;    // I of (R4) [Nm]
  std::size_t next_stop_ = 0;
  bool standing_ = false;
  double stand_left_ = 0.0;  // [s]
  double rest_time_ = 0.0;   // [s] at rest away from a stop
  double engine_speed_ = 0.0;
  double engine_torque_ = 0.0;

  // This step's controller quantities.
  Commands commands_;
  double set_speed_ = 0.0;
  double target_speed_ = 0.0;
  double error_ = 0.0;
  double pi_torque_ = 0.0;
  double requested_torque_ = 0.0;
  bool integrate_ = false;

  // Outputs.
  std::vector<std::vector<double>> columns_ =
      std::vector<std::vector<double>>(kPlantColumns.size());
  PlantSummary summary_;
  int shifts_ = 0;
  double at_rest_loss_ = 0.0;  // kinetic energy removed when the truck is put at rest [J]
};

void Simulator::Control() {
  const std::size_t j = profile_.Segment(s_, segment_);
  segment_ = j;
  const double theta = profile_.theta[j];
  set_speed_ = profile_.vset[j];
  commands_ = Commands{};
  integrate_ = false;

  // Stops: arrive, stand, depart.
  const double stop_at = NextStopPosition();
  if (!standing_ && std::isfinite(stop_at) && models::ReachesStop(v_, s_, stop_at)) {
    at_rest_loss_ += 0.5 * vehicle_mass_ * v_ * v_;
    v_ = 0.0;
    standing_ = true;
    stand_left_ = road_.stop[profile_.stops[next_stop_]];
    clutch_ = Clutch::kOpen;
    shifting_ = false;
    gear_ = 0;
    integral_ = 0.0;
    ++summary_.stops;
  }
  if (standing_) {
    if (stand_left_ <= 1e-9) {
      ++next_stop_;
      // The road's final stop ends the drive: the truck stays at rest for the last row.
      const bool final =
          next_stop_ >= profile_.stops.size() && profile_.stops.back() == profile_.s.size() - 1;
      standing_ = final;
    }
    if (standing_) {
      commands_.held = true;
      target_speed_ = 0.0;
      set_speed_ = 0.0;
      error_ = 0.0;
      engine_speed_ = engine().idle_speed;
      engine_torque_ = models::AuxiliaryTorque(engine(), engine_speed_);
      return;
    }
  }

  const double v_brake = BrakeCurve(s_, j);
  target_speed_ = std::min(set_speed_, v_brake);
  error_ = target_speed_ - v_;
  const double v_coast = CoastCurve(s_, j);
  const bool coasting = v_ >= cruise_.lookahead_min_speed && v_ > v_coast && v_coast < set_speed_;
  const double resistance = models::ResistanceForce(truck_, v_, theta);
  pi_torque_ = cruise_.kp * error_ + integral_;
  // The driver's wish at the wheels before the gear's limits: the PI, under the acceleration
  // limit (with the mass of the gear in use), or the engine's drag when coasting.
  const auto wish = [&](int gear) {
    const double mass = gear > 0 ? CoupledMass(gear) : vehicle_mass_;
    const double limit = truck_.r_wheel * (mass * AccelerationLimit(v_) + resistance);
    return std::min(pi_torque_, limit);
  };
  const bool braking_now = v_ > v_brake + 1e-9;
  const bool wants_traction = !coasting && !braking_now && wish(0) > 0.0;

  // ---- Gears ----
  if (shifting_ && shift_left_ <= 1e-9) {  // the shift ends: engage, then check the gear
    shifting_ = false;
    clutch_ = Clutch::kClosed;
    gear_ = shift_target_;
  }
  if (shifting_) {
    // Traction interruption: nothing to decide.
  } else if (clutch_ != Clutch::kClosed) {  // rolling in neutral, at rest, or slipping: (L4)
    const models::ClutchDecision decision =
        clutch_ == Clutch::kOpen
            ? models::DecideOpenClutch(truck_, powertrain_, rules_, gear_, v_, theta, wish(0),
                                       coasting, wants_traction)
            : models::DecideSlippingClutch(truck_, powertrain_, rules_, gear_, v_, wants_traction);
    clutch_ = decision.clutch;
    gear_ = decision.gear;
    if (decision.started) {
      // Engaging the starting gear counts as a shift up from neutral (for the shift delays).
      since_shift_ = 0.0;
      since_upshift_ = 0.0;
    }
  } else {  // clutch closed in gear_: (S3) of models/shift_strategy.h
    models::ShiftSituation<double> situation;
    situation.gear = gear_;
    situation.v = v_;
    situation.wheel = coasting || braking_now ? ClosedRange(gear_, v_).low : wish(gear_);
    situation.resistance = resistance;
    situation.since_shift = since_shift_;
    situation.since_upshift = since_upshift_;
    situation.since_downshift = since_downshift_;
    situation.decelerating = !(v_ >= previous_v_);
    situation.braking = braking_now;
    situation.wants_traction = wants_traction;
    const models::ShiftDecision decision =
        models::DecideShift(truck_, powertrain_, rules_, situation);
    switch (decision.action) {
      case models::ShiftAction::kKeep:
        break;
      case models::ShiftAction::kShift:
        StartShift(decision.gear);
        break;
      case models::ShiftAction::kNeutral:
        clutch_ = Clutch::kOpen;
        gear_ = 0;
        break;
      case models::ShiftAction::kLaunch:
        gear_ = StartingGear(theta);
        clutch_ = Clutch::kSlipping;
        since_shift_ = 0.0;
        since_upshift_ = 0.0;
        break;
    }
  }

  // ---- Torque request and brakes ----
  double coupled = 0.0;  // wheel torque of the commanded clutch torque
  double mass = vehicle_mass_;
  if (!shifting_ && clutch_ == Clutch::kClosed) {
    const Range range = ClosedRange(gear_, v_);
    const double high = std::max(range.low, std::min(range.high, wish(gear_)));
    requested_torque_ = coasting ? range.low : std::clamp(pi_torque_, range.low, high);
    const double w = GearSpeed(gear_, v_);
    commands_.clutch = Clutch::kClosed;
    commands_.gear = gear_;
    commands_.clutch_torque = ClutchTorque(gear_, w, requested_torque_);
    coupled = requested_torque_;
    mass = CoupledMass(gear_);
    integrate_ = true;
    engine_speed_ = w;
  } else if (!shifting_ && clutch_ == Clutch::kSlipping) {
    const double w = GearSpeed(gear_, v_);
    const double high =
        models::SlipWheelTorque(truck_, powertrain_, gear_, v_, shift_.launch_speed);  // (L2)
    requested_torque_ = std::clamp(pi_torque_, 0.0, std::min(high, std::max(0.0, wish(0))));
    commands_.clutch = Clutch::kSlipping;
    commands_.gear = gear_;
    commands_.clutch_torque = ClutchTorque(gear_, w, requested_torque_);
    coupled = requested_torque_;
    integrate_ = true;
    engine_speed_ = shift_.launch_speed;
  } else {
    requested_torque_ = 0.0;
    if (shifting_) {
      const double fraction =
          shift_.traction_interruption > 0.0
              ? std::clamp(1.0 - shift_left_ / shift_.traction_interruption, 0.0, 1.0)
              : 1.0;
      const double to = std::max(engine().idle_speed, GearSpeed(shift_target_, v_));
      engine_speed_ = shift_from_speed_ + fraction * (to - shift_from_speed_);
    } else {
      engine_speed_ = engine().idle_speed;
    }
  }

  // Brakes (R5) = (B1) of models/launch.h: keep v under min(v_brake, v_set + overspeed).
  const double overspeed = set_speed_ >= cruise_.overspeed_min_speed ? cruise_.overspeed : 0.0;
  const double natural = (coupled / truck_.r_wheel - resistance) / mass;
  commands_.brake_force = models::BrakeForce(
      mass, natural, v_, set_speed_, overspeed, v_brake, DecelerationLimit(v_brake),
      cruise_.brake_time_constant, truck_.m * cruise_.max_brake_deceleration);
  if (v_ <= 0.0 && commands_.brake_force > 0.0 && coupled / truck_.r_wheel <= resistance) {
    commands_.brake_force = 0.0;  // at rest the truck is held anyway (no work either way)
  }
}

void Simulator::Record(const Instant& now) {
  const double r = truck_.r_wheel;
  const double tau_brake = r * commands_.brake_force;
  const double tau = now.drive_torque - tau_brake;
  const double p_true = tau * v_ / r;
  double s_m = s_;
  double v_m = v_;
  double tau_m = tau;
  double theta_m = now.theta;
  if (options_.add_noise) {
    s_m = noise_(s_, options_.noise.s);
    v_m = noise_(v_, options_.noise.v);
    tau_m = noise_(tau, options_.noise.tau);
    theta_m = noise_(now.theta, options_.noise.theta);
  }
  int gear = commands_.clutch == Clutch::kOpen ? 0 : commands_.gear;
  if (commands_.clutch == Clutch::kClosed) {
    // The torque the engine makes: T_c plus the auxiliaries' (its inertia is in m_eq, (P5)).
    engine_torque_ = now.clutch_torque + models::AuxiliaryTorque(engine(), now.input_speed);
  } else if (commands_.clutch == Clutch::kSlipping) {
    engine_torque_ = now.clutch_torque + models::AuxiliaryTorque(engine(), engine_speed_);
  } else {
    engine_torque_ = models::AuxiliaryTorque(engine(), engine_speed_);
  }
  const double values[] = {t_,
                           s_m,
                           v_m,
                           tau_m,
                           theta_m,
                           tau_m * v_m / r,
                           set_speed_,
                           s_,
                           v_,
                           tau,
                           now.theta,
                           p_true,
                           static_cast<double>(gear),
                           engine_speed_,
                           engine_torque_,
                           now.drive_torque,
                           tau_brake,
                           commands_.clutch == Clutch::kSlipping ? 1.0 : 0.0,
                           target_speed_};
  for (std::size_t c = 0; c < kPlantColumns.size(); ++c) columns_[c].push_back(values[c]);
}

void Simulator::Integrate() {
  const double dt = options_.dt;
  const double h = dt / options_.substeps;
  const double r = truck_.r_wheel;
  using State = Eigen::Vector2d;
  const auto f = [this](double, const State& x) {
    const Instant i = Evaluate(x(0), std::max(0.0, x(1)), commands_);
    return State(std::max(0.0, x(1)), i.acceleration);
  };
  PlantEnergies& e = summary_.energy;
  // Powers at one instant, for the trapezoid sums.
  struct Powers {
    double wheel, drive, brake, roll, air, grade, engine, loss;
  };
  const auto powers = [&](double s, double v) {
    const Instant i = Evaluate(s, v, commands_);
    Powers p{};
    const double w = v / r;
    p.drive = i.drive_torque * w;
    p.brake = commands_.brake_force * v;
    p.wheel = p.drive - p.brake;
    p.roll = i.roll * v;
    p.air = i.air * v;
    p.grade = i.grade_force * v;
    if (commands_.clutch != Clutch::kOpen) {
      p.loss = i.clutch_torque * i.input_speed - i.coupled_torque * w;
      const double flywheel =
          commands_.clutch == Clutch::kClosed
              ? (i.clutch_torque + models::AuxiliaryTorque(engine(), i.input_speed)) * i.input_speed
              : (i.clutch_torque + models::AuxiliaryTorque(engine(), shift_.launch_speed)) *
                    shift_.launch_speed;
      p.engine = flywheel;
    } else {
      p.engine = engine().auxiliary_power;
    }
    return p;
  };
  State x(s_, v_);
  Powers before = powers(s_, v_);
  for (int k = 0; k < options_.substeps; ++k) {
    x = models::Rk4Step(f, x, h);
    if (x(1) < 0.0) {
      at_rest_loss_ += 0.5 * vehicle_mass_ * x(1) * x(1);
      x(1) = 0.0;
    }
    const Powers after = powers(x(0), x(1));
    const auto trapezoid = [h](double a, double b) { return 0.5 * h * (a + b); };
    e.wheel_positive += trapezoid(std::max(before.wheel, 0.0), std::max(after.wheel, 0.0));
    e.wheel_negative += trapezoid(std::min(before.wheel, 0.0), std::min(after.wheel, 0.0));
    e.drive += trapezoid(before.drive, after.drive);
    e.brake += trapezoid(before.brake, after.brake);
    e.roll += trapezoid(before.roll, after.roll);
    e.air += trapezoid(before.air, after.air);
    e.grade += trapezoid(before.grade, after.grade);
    e.engine_positive += trapezoid(std::max(before.engine, 0.0), std::max(after.engine, 0.0));
    e.transmission_loss += trapezoid(before.loss, after.loss);
    const double retarder_force = std::min(commands_.brake_force, cruise_.retarder_max_torque / r);
    e.retarder += trapezoid(retarder_force * v_, retarder_force * x(1));
    before = after;
  }
  e.auxiliary += engine().auxiliary_power * dt;
  previous_v_ = v_;
  s_ = x(0);
  v_ = x(1);
  ++step_;
  t_ = static_cast<double>(step_) * dt;  // k·dt exactly: a uniform step in the log
  since_shift_ += dt;
  since_upshift_ += dt;
  since_downshift_ += dt;
  if (shifting_) shift_left_ -= dt;
  if (standing_) stand_left_ -= dt;
  if (integrate_) {
    integral_ += dt * (cruise_.ki * error_ + (requested_torque_ - pi_torque_) / cruise_.kb);
  }
}

PlantResult Simulator::Run() {
  const auto started = std::chrono::steady_clock::now();
  const double dt = options_.dt;
  s_ = road_.s.front();
  v_ = options_.initial_speed;
  const double v0 = v_;
  while (next_stop_ < profile_.stops.size() && profile_.s[profile_.stops[next_stop_]] < s_) {
    ++next_stop_;
  }
  if (v_ > 0.0) {  // already cruising: a fitting gear, the integrator at the steady torque
    const double steady = models::SteadyStateTorque(truck_, v_, profile_.theta[0]);
    gear_ = EngageGear(v_, steady);
    if (gear_ > 0) {
      clutch_ = Clutch::kClosed;
      integral_ = steady;
    }
  }
  engine_speed_ = engine().idle_speed;
  const std::size_t last_point = road_.size() - 1;
  const bool ends_at_stop = !profile_.stops.empty() && profile_.stops.back() == last_point;
  // A generous cap on the simulated time: four times the drive at the set speeds (at least
  // 1 m/s), the stops, and ten minutes.
  double max_time = options_.max_time;
  if (!(max_time > 0.0)) {
    max_time = 600.0;
    for (std::size_t j = 0; j < profile_.segments(); ++j) {
      max_time += 4.0 * (profile_.s[j + 1] - profile_.s[j]) / std::max(profile_.vset[j], 1.0);
    }
    for (std::size_t j : profile_.stops) max_time += road_.stop[j];
  }
  const double start = s_;
  const double end = road_.s.back();
  double next_report = 0.1;
  while (true) {
    Control();
    Record(Evaluate(s_, v_, commands_));
    if (ends_at_stop ? next_stop_ >= profile_.stops.size() : s_ >= end) break;
    if (t_ + dt > max_time) {
      Fail("the truck did not reach the end of the road within " + Format(max_time) +
           " s of simulated time (it is at s = " + Format(s_, 10) + " m, v = " + Format(v_) +
           " m/s); check the road's speed limits and stops");
    }
    if (v_ <= 0.0 && !standing_) {
      rest_time_ += dt;
      if (rest_time_ > kStallTime) {
        const std::size_t j = profile_.Segment(s_, segment_);
        Fail("the truck stalled at s = " + Format(s_, 10) + " m (gradient " +
             Format(100.0 * std::tan(profile_.theta[j]), 4) + " %) and stood still for " +
             Format(kStallTime) +
             " s without a stop there; the gradient or the truck's mass "
             "is too much for its powertrain");
      }
    } else {
      rest_time_ = 0.0;
    }
    Integrate();
    if (options_.progress && (s_ - start) >= next_report * (end - start)) {
      options_.progress(std::min(1.0, (s_ - start) / (end - start)));
      next_report += 0.1;
    }
  }

  PlantResult result;
  for (std::size_t c = 0; c < kPlantColumns.size(); ++c) {
    result.log.AddColumn(kPlantColumns[c], std::move(columns_[c]));
  }
  result.log.set_source(road_.source);
  PlantSummary& summary = summary_;
  summary.duration = t_;
  summary.distance = s_ - start;
  summary.shifts = shifts_;
  summary.gear_time.assign(static_cast<std::size_t>(top_gear()) + 1, 0.0);
  const std::vector<double>& v = result.log.Column("v_true");
  const std::vector<double>& gear = result.log.Column("gear");
  for (std::size_t k = 0; k + 1 < v.size(); ++k) {
    if (v[k] > 0.0) {
      summary.moving_time += dt;
      summary.gear_time[static_cast<std::size_t>(gear[k])] += dt;
    }
  }
  PlantEnergies& e = summary.energy;
  e.brake += at_rest_loss_;
  e.kinetic = 0.5 * vehicle_mass_ * (v_ * v_ - v0 * v0);
  e.residual = e.drive - e.brake - (e.roll + e.air + e.grade + e.kinetic);
  summary.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  result.summary = summary;
  return result;
}

}  // namespace

void CheckClimbable(const Road& road, const PlantTruck& truck) {
  const TruckParams& p = truck.truck.params;
  const PowertrainParams& pt = truck.powertrain.params;
  if (pt.gears.empty()) throw InputError(truck.truck.source, 0, 0, "the truck has no gears");
  // The largest wheel force of gear 1 at full load over the engine's speeds.
  double force = 0.0;
  double best_rpm = 0.0;
  const models::EngineParams& e = pt.engine;
  const double low = std::min(truck.powertrain.shift.launch_speed, e.idle_speed);
  for (int k = 0; k <= 400; ++k) {
    const double w = low + (e.max_speed - low) * k / 400.0;
    const double f =
        models::WheelTorqueFromClutch(pt, 1, w, models::MaxClutchTorque(e, w)) / p.r_wheel;
    if (f > force) {
      force = f;
      best_rpm = w / kRpm;
    }
  }
  for (std::size_t j = 0; j + 1 < road.size(); ++j) {
    const double theta = std::atan((road.alt[j + 1] - road.alt[j]) / (road.s[j + 1] - road.s[j]));
    if (theta <= 0.0) continue;
    const double needed = p.C_roll * p.m * p.g * std::cos(theta) + p.m * p.g * std::sin(theta);
    if (needed > force) {
      throw InputError(
          road.source, 0, 0,
          "the truck cannot climb the " + Format(100.0 * std::tan(theta), 4) +
              " % gradient at s = " + Format(road.s[j], 10) + " to " + Format(road.s[j + 1], 10) +
              " m in any gear: it needs " + Format(needed / 1000.0, 4) +
              " kN, its lowest gear gives at most " + Format(force / 1000.0, 4) + " kN (at " +
              Format(best_rpm, 4) + " rpm, mass " + Format(p.m, 6) +
              " kg); lower the gradient or the mass, or give the truck a lower first gear");
    }
  }
}

PlantResult SimulatePlant(const Road& road, const PlantTruck& truck, const PlantOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw OptionError(why);
  if (road.size() < 2) throw InputError(road.source, 0, 0, "the road has fewer than two points");
  CheckClimbable(road, truck);
  Simulator simulator(road, truck, options);
  return simulator.Run();
}

}  // namespace longhaul
