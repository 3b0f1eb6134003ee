// The `powertrain` object of a truck file (formats/powertrain_file.h).
//
// nlohmann-json gives no positions, so a small scan of the file's text (already known to be
// valid JSON) records where each key and array element starts, by its JSON pointer; errors are
// located from it.
#include "formats/powertrain_file.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/text_fields.h"

namespace longhaul {
namespace {

using nlohmann::json;

constexpr double kRpm = std::numbers::pi / 30.0;  // rad/s per rpm
constexpr double kKmh = 1.0 / 3.6;                // m/s per km/h
// The most points of any curve or table of the file (full-load curve, shift polygons, gear
// ratios, ...): VECTO's have a few dozen; each is searched at every step of the plant and the
// predictor, so a 100 000-point curve cost 33 s in `simulate`.
constexpr std::size_t kMaxCurvePoints = 1000;

// ---- Where each key and element starts in the text ----------------------------------------

class JsonLocator {
 public:
  explicit JsonLocator(std::string_view text) : text_(text) {
    std::size_t i = 0;
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") i = 3;
    Value(i, "");
  }

  struct Position {
    std::size_t line = 0;
    std::size_t column = 0;
  };

  // The key (object member) or element (array) at JSON pointer `pointer`; 0:0 if unknown.
  Position Find(const std::string& pointer) const {
    const auto found = offsets_.find(pointer);
    if (found == offsets_.end()) return {};
    const std::size_t offset = found->second;
    Position at;
    at.line = 1;
    std::size_t line_start = 0;
    for (std::size_t k = 0; k < offset; ++k) {
      if (text_[k] == '\n') {
        ++at.line;
        line_start = k + 1;
      }
    }
    if (line_start == 0 && text_.substr(0, 3) == "\xEF\xBB\xBF") line_start = 3;
    at.column = 1;
    for (std::size_t k = line_start; k < offset; ++k) {
      if ((static_cast<unsigned char>(text_[k]) & 0xC0) != 0x80) ++at.column;
    }
    return at;
  }

 private:
  void SkipBlank(std::size_t& i) const {
    while (i < text_.size() && std::isspace(static_cast<unsigned char>(text_[i]))) ++i;
  }
  // Returns the raw text of a string starting at text_[i] == '"' and moves past it.
  std::string String(std::size_t& i) const {
    std::size_t end = i + 1;
    while (end < text_.size() && text_[end] != '"') end += text_[end] == '\\' ? 2 : 1;
    std::string raw(text_.substr(i + 1, std::min(end, text_.size()) - i - 1));
    i = end + 1;
    return raw;
  }
  void Value(std::size_t& i, const std::string& pointer) {
    SkipBlank(i);
    if (i >= text_.size()) return;
    if (text_[i] == '{') {
      ++i;
      while (true) {
        SkipBlank(i);
        if (i >= text_.size() || text_[i] == '}') break;
        if (text_[i] == ',') {
          ++i;
          continue;
        }
        if (text_[i] != '"') return;  // not valid JSON: give up locating
        const std::size_t key_at = i;
        const std::string key = String(i);
        offsets_.emplace(pointer + "/" + key, key_at);
        SkipBlank(i);
        if (i < text_.size() && text_[i] == ':') ++i;
        Value(i, pointer + "/" + key);
      }
      ++i;
    } else if (text_[i] == '[') {
      ++i;
      std::size_t index = 0;
      while (true) {
        SkipBlank(i);
        if (i >= text_.size() || text_[i] == ']') break;
        if (text_[i] == ',') {
          ++i;
          continue;
        }
        const std::string element = pointer + "/" + std::to_string(index++);
        offsets_.emplace(element, i);
        const std::size_t before = i;
        Value(i, element);
        if (i == before) return;
      }
      ++i;
    } else if (text_[i] == '"') {
      String(i);
    } else {
      while (i < text_.size() && text_[i] != ',' && text_[i] != '}' && text_[i] != ']' &&
             !std::isspace(static_cast<unsigned char>(text_[i]))) {
        ++i;
      }
    }
  }

  std::string_view text_;
  std::map<std::string, std::size_t> offsets_;
};

// ---- Typed, located reading of a JSON object ----------------------------------------------

struct Context {
  std::string source;
  JsonLocator locator;
};

std::string Describe(const json& value) {
  std::string dumped = value.dump();
  if (dumped.size() > 40) dumped = dumped.substr(0, 37) + "...";
  return std::string(value.type_name()) + " (" + dumped + ")";
}

std::string Shortest(double value) { return text::FormatShortest(value); }

// A value in the file: its JSON, its path for messages (powertrain.engine.inertia) and its
// JSON pointer for the locator (/powertrain/engine/inertia).
class Node {
 public:
  Node(const json& value, std::string path, std::string pointer, const Context& context)
      : value_(value), path_(std::move(path)), pointer_(std::move(pointer)), context_(context) {}

  const json& value() const { return value_; }
  const std::string& path() const { return path_; }

  [[noreturn]] void Fail(const std::string& message) const {
    const JsonLocator::Position at = context_.locator.Find(pointer_);
    throw InputError(context_.source, at.line, at.column, message);
  }

  // Every key must be one of `allowed` (a typo is caught, not ignored).
  void AllowOnly(const std::vector<std::string>& allowed) const {
    if (!value_.is_object()) {
      Fail(path_ + " must be a JSON object ({...}), not " + Describe(value_));
    }
    for (const auto& item : value_.items()) {
      if (std::find(allowed.begin(), allowed.end(), item.key()) != allowed.end()) continue;
      std::string list;
      for (const std::string& key : allowed) list += (list.empty() ? "" : ", ") + key;
      Child(item.key())
          .Fail("unknown key '" + item.key() + "' in " + path_ + " (allowed: " + list + ")");
    }
  }

  bool Has(const std::string& key) const { return value_.contains(key); }

  Node Child(const std::string& key) const {
    return Node(value_.at(key), path_ + "." + key, pointer_ + "/" + key, context_);
  }
  Node Element(std::size_t index) const {
    return Node(value_.at(index), path_ + "[" + std::to_string(index) + "]",
                pointer_ + "/" + std::to_string(index), context_);
  }

  // A required child; `what` explains it in the message.
  Node Require(const std::string& key, const std::string& what) const {
    if (!Has(key)) Fail(path_ + " has no '" + key + "' (" + what + ")");
    return Child(key);
  }
  // A required child object.
  Node RequireObject(const std::string& key, const std::string& what) const {
    Node child = Require(key, what);
    if (!child.value().is_object()) {
      child.Fail(child.path() + " must be a JSON object ({...}), not " + Describe(child.value()));
    }
    return child;
  }

  double AsNumber() const {
    if (!value_.is_number()) Fail(path_ + " must be a number, not " + Describe(value_));
    const double number = value_.get<double>();
    if (!std::isfinite(number)) Fail(path_ + " is not finite");
    return number;
  }
  bool AsBool() const {
    if (!value_.is_boolean()) Fail(path_ + " must be true or false, not " + Describe(value_));
    return value_.get<bool>();
  }

  // Numeric checks with messages that name the value and what it is.
  double Positive(const std::string& meaning) const {
    const double x = AsNumber();
    if (!(x > 0.0)) Fail(path_ + " = " + Shortest(x) + " must be positive (" + meaning + ")");
    return x;
  }
  double NonNegative(const std::string& meaning) const {
    const double x = AsNumber();
    if (x < 0.0) Fail(path_ + " = " + Shortest(x) + " must not be negative (" + meaning + ")");
    return x;
  }
  double Fraction(const std::string& meaning) const {
    const double x = AsNumber();
    if (!(x >= 0.0 && x < 1.0)) {
      Fail(path_ + " = " + Shortest(x) + " must be in [0, 1) (" + meaning + ")");
    }
    return x;
  }

  // An array of numbers, at least `minimum` long, each checked by `check` (may Fail).
  std::vector<double> Numbers(std::size_t minimum, const std::string& meaning) const {
    if (!value_.is_array()) {
      Fail(path_ + " must be an array of numbers (" + meaning + "), not " + Describe(value_));
    }
    if (value_.size() > kMaxCurvePoints) {
      Element(kMaxCurvePoints)
          .Fail(path_ + " has " + std::to_string(value_.size()) + " values; at most " +
                std::to_string(kMaxCurvePoints) + " are read (" + meaning +
                "; a curve this long is not a measured one: thin it out)");
    }
    if (value_.size() < minimum) {
      Fail(path_ + " has " + std::to_string(value_.size()) + " value(s); it needs at least " +
           std::to_string(minimum) + " (" + meaning + ")");
    }
    std::vector<double> out;
    for (std::size_t i = 0; i < value_.size(); ++i) out.push_back(Element(i).AsNumber());
    return out;
  }
  // Strictly increasing.
  std::vector<double> Increasing(std::size_t minimum, const std::string& meaning,
                                 const std::string& fix) const {
    const std::vector<double> x = Numbers(minimum, meaning);
    for (std::size_t i = 1; i < x.size(); ++i) {
      if (!(x[i] > x[i - 1])) {
        Element(i).Fail(path_ + "[" + std::to_string(i) + "] = " + Shortest(x[i]) +
                        " is not above the previous value " + Shortest(x[i - 1]) + " (" + meaning +
                        " must be strictly increasing; " + fix + ")");
      }
    }
    return x;
  }
  void SameLength(const Node& other, std::size_t length) const {
    if (value_.size() != length) {
      Fail(path_ + " has " + std::to_string(value_.size()) + " values but " + other.path() +
           " has " + std::to_string(length) + "; give one value per point");
    }
  }

 private:
  const json& value_;
  std::string path_;
  std::string pointer_;
  const Context& context_;
};

// ---- The parts of the powertrain ----------------------------------------------------------

models::TransmissionLoss ReadLoss(const Node& node) {
  node.AllowOnly({"constant", "per_rpm", "fraction"});
  models::TransmissionLoss loss;
  if (node.Has("constant")) {
    loss.constant =
        node.Child("constant").NonNegative("the torque loss at zero speed and torque, Nm");
  }
  if (node.Has("per_rpm")) {
    loss.per_speed = node.Child("per_rpm").NonNegative("Nm of loss per rpm of input speed") / kRpm;
  }
  if (node.Has("fraction")) {
    loss.fraction = node.Child("fraction").Fraction("the loss as a share of |input torque|");
  }
  return loss;
}

models::EngineParams ReadEngine(const Node& engine) {
  engine.AllowOnly({"idle_speed_rpm", "max_speed_rpm", "inertia", "auxiliary_power", "full_load"});
  models::EngineParams out;
  const Node curve =
      engine.RequireObject("full_load",
                           "the full-load curve: {\"speed_rpm\": [...], \"torque\": [...], "
                           "\"drag_torque\": [...]}");
  curve.AllowOnly({"speed_rpm", "torque", "drag_torque"});
  const Node speed = curve.Require("speed_rpm", "engine speeds of the curve in rpm");
  const std::vector<double> rpm =
      speed.Increasing(2, "the full-load curve's engine speeds",
                       "sort the full-load curve by engine speed and remove repeated speeds");
  const Node torque = curve.Require("torque", "full-load torque in Nm at each speed");
  torque.SameLength(speed, rpm.size());
  const Node drag =
      curve.Require("drag_torque", "motoring (drag) torque in Nm at each speed, <= 0");
  drag.SameLength(speed, rpm.size());
  for (std::size_t i = 0; i < rpm.size(); ++i) {
    if (rpm[i] < 0.0)
      speed.Element(i).Fail(speed.path() + "[" + std::to_string(i) + "] is negative");
    out.speed.push_back(rpm[i] * kRpm);
    out.full_torque.push_back(torque.Element(i).Positive("full-load torque in Nm"));
    const double d = drag.Element(i).AsNumber();
    if (d > 0.0) {
      drag.Element(i).Fail(drag.path() + "[" + std::to_string(i) + "] = " + Shortest(d) +
                           " must not be positive (the drag torque is the engine's motoring "
                           "torque, e.g. -150 Nm)");
    }
    out.drag_torque.push_back(d);
  }
  out.idle_speed = out.speed.front();
  out.max_speed = out.speed.back();
  if (engine.Has("idle_speed_rpm")) {
    const Node idle = engine.Child("idle_speed_rpm");
    out.idle_speed = idle.Positive("the idle speed in rpm") * kRpm;
    if (out.idle_speed < out.speed.front() * (1 - 1e-12)) {
      idle.Fail(idle.path() + " = " + Shortest(out.idle_speed / kRpm) +
                " rpm is below the full-load curve, which starts at " +
                Shortest(out.speed.front() / kRpm) + " rpm; extend the curve down to idle");
    }
  }
  if (engine.Has("max_speed_rpm")) {
    const Node max = engine.Child("max_speed_rpm");
    out.max_speed = max.Positive("the highest engine speed in rpm") * kRpm;
    if (out.max_speed > out.speed.back() * (1 + 1e-12)) {
      max.Fail(max.path() + " = " + Shortest(out.max_speed / kRpm) +
               " rpm is beyond the full-load curve, which ends at " +
               Shortest(out.speed.back() / kRpm) + " rpm; extend the curve");
    }
    if (!(out.max_speed > out.idle_speed)) {
      max.Fail(max.path() + " must be above the idle speed (" + Shortest(out.idle_speed / kRpm) +
               " rpm)");
    }
  }
  if (engine.Has("inertia")) {
    out.inertia = engine.Child("inertia").NonNegative("the engine's rotating inertia in kg m^2");
  }
  if (engine.Has("auxiliary_power")) {
    out.auxiliary_power =
        engine.Child("auxiliary_power").NonNegative("the auxiliaries' power in W");
  }
  return out;
}

void ReadGearbox(const Node& gearbox, models::PowertrainParams& out) {
  gearbox.AllowOnly({"ratios", "loss", "losses"});
  const Node ratios = gearbox.Require(
      "ratios", "the gear ratios from 1st to top gear, e.g. \"ratios\": [14.93, 11.64, ..., 1.0]");
  const std::vector<double> values = ratios.Numbers(1, "the gear ratios from 1st to top gear");
  for (std::size_t i = 0; i < values.size(); ++i) {
    const Node element = ratios.Element(i);
    if (!(values[i] > 0.0)) {
      element.Fail(element.path() + " = " + Shortest(values[i]) + " must be positive");
    }
    if (i > 0 && !(values[i] < values[i - 1])) {
      element.Fail(element.path() + " = " + Shortest(values[i]) + " is not below gear " +
                   std::to_string(i) + "'s ratio " + Shortest(values[i - 1]) +
                   " (list the ratios from 1st gear, the highest, to the top gear)");
    }
    models::Gear gear;
    gear.ratio = values[i];
    out.gears.push_back(gear);
  }
  if (gearbox.Has("loss") && gearbox.Has("losses")) {
    gearbox.Child("losses").Fail(gearbox.path() +
                                 " has both 'loss' and 'losses'; give one loss for every gear "
                                 "('loss') or one per gear ('losses')");
  }
  if (gearbox.Has("loss")) {
    const models::TransmissionLoss loss = ReadLoss(gearbox.Child("loss"));
    for (models::Gear& gear : out.gears) gear.loss = loss;
  }
  if (gearbox.Has("losses")) {
    const Node losses = gearbox.Child("losses");
    if (!losses.value().is_array()) {
      losses.Fail(losses.path() + " must be an array of loss objects, one per gear, not " +
                  Describe(losses.value()));
    }
    losses.SameLength(ratios, values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      out.gears[i].loss = ReadLoss(losses.Element(i));
    }
  }
}

void ReadAxle(const Node& axle, models::PowertrainParams& out) {
  axle.AllowOnly({"ratio", "loss"});
  out.axle_ratio = axle.Require("ratio", "the final-drive ratio, e.g. \"ratio\": 2.59")
                       .Positive("the axle ratio");
  if (axle.Has("loss")) out.axle_loss = ReadLoss(axle.Child("loss"));
}

void ReadShift(const Node& shift, const models::EngineParams& engine, ShiftStrategy& out) {
  shift.AllowOnly({"polygon", "min_time_between_shifts", "downshift_after_upshift_delay",
                   "upshift_after_downshift_delay", "upshift_min_acceleration",
                   "traction_interruption", "torque_reserve", "skip_gears", "early_upshift",
                   "start_acceleration", "start_torque_reserve", "launch_speed_rpm"});
  const Node polygon = shift.RequireObject(
      "polygon", "the shift polygons: {\"torque\": [...], \"down_rpm\": [...], \"up_rpm\": [...]}");
  polygon.AllowOnly({"torque", "down_rpm", "up_rpm"});
  const Node torque = polygon.Require("torque", "engine torques of the polygon points in Nm");
  out.polygon.torque =
      torque.Increasing(2, "the shift polygon's torques", "sort the polygon points by torque");
  const Node down = polygon.Require("down_rpm", "down-shift engine speeds in rpm");
  const Node up = polygon.Require("up_rpm", "up-shift engine speeds in rpm");
  down.SameLength(torque, out.polygon.torque.size());
  up.SameLength(torque, out.polygon.torque.size());
  out.polygon.down_speed.clear();
  out.polygon.up_speed.clear();
  for (std::size_t i = 0; i < out.polygon.torque.size(); ++i) {
    const double d = down.Element(i).Positive("a down-shift speed in rpm") * kRpm;
    const double u = up.Element(i).Positive("an up-shift speed in rpm") * kRpm;
    if (!(u > d)) {
      up.Element(i).Fail(up.path() + "[" + std::to_string(i) + "] = " + Shortest(u / kRpm) +
                         " rpm is not above the down-shift speed " + Shortest(d / kRpm) +
                         " rpm of the same point (the gear would shift back and forth)");
    }
    if (u > engine.max_speed * (1 + 1e-12)) {
      up.Element(i).Fail(up.path() + "[" + std::to_string(i) + "] = " + Shortest(u / kRpm) +
                         " rpm is above the engine's highest speed " +
                         Shortest(engine.max_speed / kRpm) + " rpm");
    }
    out.polygon.down_speed.push_back(d);
    out.polygon.up_speed.push_back(u);
  }
  if (shift.Has("min_time_between_shifts")) {
    out.min_time_between_shifts =
        shift.Child("min_time_between_shifts").NonNegative("the minimum time between shifts in s");
  }
  // VECTO 3.x's AMT delays and upshift acceleration (docs/formats.md listed them; the reader
  // refused them before issue 25).
  if (shift.Has("downshift_after_upshift_delay")) {
    out.downshift_after_upshift_delay = shift.Child("downshift_after_upshift_delay")
                                            .NonNegative(
                                                "no polygon downshift this soon after an "
                                                "upshift, in s");
  }
  if (shift.Has("upshift_after_downshift_delay")) {
    out.upshift_after_downshift_delay = shift.Child("upshift_after_downshift_delay")
                                            .NonNegative(
                                                "no polygon upshift this soon after a "
                                                "downshift, in s");
  }
  if (shift.Has("upshift_min_acceleration")) {
    out.upshift_min_acceleration =
        shift.Child("upshift_min_acceleration")
            .NonNegative("the acceleration an upshift must leave while accelerating, in m/s^2");
  }
  if (shift.Has("traction_interruption")) {
    out.traction_interruption = shift.Child("traction_interruption")
                                    .NonNegative("the time without traction during a shift in s");
  }
  if (shift.Has("torque_reserve")) {
    out.torque_reserve =
        shift.Child("torque_reserve").Fraction("the share of full load kept free after a shift");
  }
  if (shift.Has("skip_gears")) out.skip_gears = shift.Child("skip_gears").AsBool();
  if (shift.Has("early_upshift")) out.early_upshift = shift.Child("early_upshift").AsBool();
  if (shift.Has("start_acceleration")) {
    out.start_acceleration =
        shift.Child("start_acceleration").Positive("the starting gear's acceleration in m/s^2");
  }
  if (shift.Has("start_torque_reserve")) {
    out.start_torque_reserve = shift.Child("start_torque_reserve")
                                   .Fraction("the starting gear's share of full load kept free");
  }
  out.launch_speed = std::max(engine.idle_speed, out.launch_speed);
  if (shift.Has("launch_speed_rpm")) {
    const Node launch = shift.Child("launch_speed_rpm");
    out.launch_speed = launch.Positive("the engine speed while the clutch slips, rpm") * kRpm;
    if (out.launch_speed < engine.idle_speed * (1 - 1e-12) ||
        out.launch_speed > engine.max_speed * (1 + 1e-12)) {
      launch.Fail(launch.path() + " = " + Shortest(out.launch_speed / kRpm) +
                  " rpm must lie between the idle speed and the highest engine speed");
    }
  }
}

// A speed table {"speed_kmh": [...], "limit": [...]}: speeds increasing from 0, limits > 0.
void ReadSpeedTable(const Node& table, std::vector<double>& speed, std::vector<double>& limit) {
  table.AllowOnly({"speed_kmh", "limit"});
  const Node x = table.Require("speed_kmh", "vehicle speeds in km/h");
  speed = x.Increasing(1, "the table's speeds", "sort the table by speed");
  for (double& v : speed) v *= kKmh;
  if (speed.front() < 0.0) x.Element(0).Fail(x.path() + "[0] must not be negative");
  const Node y = table.Require("limit", "the limit in m/s^2 at each speed");
  y.SameLength(x, speed.size());
  limit.clear();
  for (std::size_t i = 0; i < speed.size(); ++i) {
    limit.push_back(y.Element(i).Positive("an acceleration magnitude in m/s^2"));
  }
}

void ReadCruise(const Node& cruise, CruiseControl& out) {
  cruise.AllowOnly({"kp", "ki", "kb", "acceleration", "deceleration", "overspeed_kmh",
                    "overspeed_min_speed_kmh", "lookahead_deceleration", "lookahead_min_speed_kmh",
                    "brake_time_constant", "max_brake_deceleration", "retarder_max_torque"});
  if (cruise.Has("kp")) out.kp = cruise.Child("kp").Positive("Nm of wheel torque per m/s");
  if (cruise.Has("ki")) out.ki = cruise.Child("ki").NonNegative("the integral gain, Nm per m");
  if (cruise.Has("kb")) out.kb = cruise.Child("kb").Positive("the anti-windup time constant, s");
  if (cruise.Has("acceleration")) {
    ReadSpeedTable(cruise.Child("acceleration"), out.acceleration_speed, out.acceleration_limit);
  }
  if (cruise.Has("deceleration")) {
    ReadSpeedTable(cruise.Child("deceleration"), out.deceleration_speed, out.deceleration_limit);
  }
  if (cruise.Has("overspeed_kmh")) {
    out.overspeed = cruise.Child("overspeed_kmh").NonNegative("km/h above the set speed") * kKmh;
  }
  if (cruise.Has("overspeed_min_speed_kmh")) {
    out.overspeed_min_speed =
        cruise.Child("overspeed_min_speed_kmh").NonNegative("a speed in km/h") * kKmh;
  }
  if (cruise.Has("lookahead_deceleration")) {
    out.lookahead_deceleration = cruise.Child("lookahead_deceleration")
                                     .NonNegative("the coasting start's deceleration, m/s^2");
  }
  if (cruise.Has("lookahead_min_speed_kmh")) {
    out.lookahead_min_speed =
        cruise.Child("lookahead_min_speed_kmh").NonNegative("a speed in km/h") * kKmh;
  }
  if (cruise.Has("brake_time_constant")) {
    out.brake_time_constant =
        cruise.Child("brake_time_constant").Positive("the brake controller's time constant, s");
  }
  if (cruise.Has("max_brake_deceleration")) {
    out.max_brake_deceleration =
        cruise.Child("max_brake_deceleration").Positive("the service brake's capacity, m/s^2");
  }
  if (cruise.Has("retarder_max_torque")) {
    out.retarder_max_torque =
        cruise.Child("retarder_max_torque").NonNegative("the retarder's wheel torque, Nm");
  }
}

Powertrain Parse(const Node& root) {
  root.AllowOnly({"engine", "gearbox", "axle", "shift", "cruise"});
  const std::string leave_out = "; leave 'powertrain' out to use the default VECTO 40 t powertrain";
  Powertrain out;
  out.params.engine = ReadEngine(root.RequireObject("engine", "the engine" + leave_out));
  ReadGearbox(root.RequireObject("gearbox", "the gearbox" + leave_out), out.params);
  ReadAxle(root.RequireObject("axle", "the final drive" + leave_out), out.params);
  ReadShift(root.RequireObject("shift", "the shift strategy" + leave_out), out.params.engine,
            out.shift);
  if (root.Has("cruise")) ReadCruise(root.Child("cruise"), out.cruise);
  return out;
}

nlohmann::ordered_json FormatLoss(const models::TransmissionLoss& loss) {
  nlohmann::ordered_json out;
  out["constant"] = loss.constant;
  out["per_rpm"] = loss.per_speed * kRpm;
  out["fraction"] = loss.fraction;
  return out;
}

}  // namespace

Powertrain DefaultPowertrain() {
  Powertrain p;
  models::EngineParams& e = p.params.engine;
  // 40t_Long_Haul_Truck.vfld (VECTO 3.0.1): n [rpm], Mfull [Nm], Mdrag [Nm].
  const std::vector<double> rpm = {560, 600, 800, 1000, 1200, 1400, 1600, 1800, 2000, 2100};
  e.full_torque = {1180, 1282, 1791, 2300, 2300, 2300, 2079, 1857, 1352, 1100};
  e.drag_torque = {-149, -148, -149, -160, -179, -203, -235, -264, -301, -320};
  for (double n : rpm) e.speed.push_back(n * kRpm);
  e.idle_speed = 560 * kRpm;     // .veng IdlingSpeed
  e.max_speed = 2100 * kRpm;     // the end of the full-load curve
  e.inertia = 5.1471;            // .veng Inertia [kg m²]
  e.auxiliary_power = 4893.429;  // the reference trace's constant Paux [W]
  // .vgbx: gear ratios; the loss maps Indirect Gear.vtlm / Direct Gear.vtlm / Axle.vtlm are
  // exactly linear, L = c_0 + c_1 n + c_2 |T| (c_1 per rpm).
  const std::vector<double> ratios = {14.93, 11.64, 9.02, 7.04, 5.64, 4.4,
                                      3.39,  2.65,  2.05, 1.6,  1.28, 1.0};
  for (double ratio : ratios) {
    models::Gear gear;
    gear.ratio = ratio;
    gear.loss.constant = 5.06;
    gear.loss.per_speed = 0.00506 / kRpm;
    gear.loss.fraction = ratio == 1.0 ? 0.005 : 0.02;
    p.params.gears.push_back(gear);
  }
  p.params.axle_ratio = 2.59;
  p.params.axle_loss.constant = 40.0;
  p.params.axle_loss.fraction = 0.015;
  // ShiftPolygons.vgbs.
  p.shift.polygon.torque = {-400, 759, 1252, 2372};
  for (double n : {560.0, 560.0, 742.0, 1155.0}) p.shift.polygon.down_speed.push_back(n * kRpm);
  for (double n : {1289.0, 1289.0, 1289.0, 1942.0}) p.shift.polygon.up_speed.push_back(n * kRpm);
  // .vgbx: ShiftTime 2 s, TracInt 1 s, TqReserve 20 %, StartTqReserve 20 %, StartAcc 0.6.
  return p;
}

Powertrain ParsePowertrain(const nlohmann::json& object, const std::string& source,
                           std::string_view text) {
  const Context context{source, JsonLocator(text)};
  return Parse(Node(object, "powertrain", "/powertrain", context));
}

PlantTruck ParsePlantTruck(std::string_view text, const std::string& source) {
  PlantTruck out;
  out.truck = ParseTruck(text, source);
  if (out.truck.powertrain.is_null()) {
    out.powertrain = DefaultPowertrain();
    out.default_powertrain = true;
  } else {
    out.powertrain = ParsePowertrain(out.truck.powertrain, source, text);
    out.default_powertrain = false;
  }
  return out;
}

PlantTruck ReadPlantTruck(const std::filesystem::path& path) {
  return ParsePlantTruck(ReadWholeFile(path), path.string());
}

PlantTruck MakePlantTruck(const TruckFile& truck) {
  PlantTruck out;
  out.truck = truck;
  if (truck.powertrain.is_null()) {
    out.powertrain = DefaultPowertrain();
    out.default_powertrain = true;
  } else {
    out.powertrain = ParsePowertrain(truck.powertrain, truck.source);
    out.default_powertrain = false;
  }
  return out;
}

nlohmann::ordered_json FormatPowertrain(const Powertrain& p) {
  nlohmann::ordered_json out;
  const models::EngineParams& e = p.params.engine;
  nlohmann::ordered_json engine;
  engine["idle_speed_rpm"] = e.idle_speed / kRpm;
  engine["max_speed_rpm"] = e.max_speed / kRpm;
  engine["inertia"] = e.inertia;
  engine["auxiliary_power"] = e.auxiliary_power;
  nlohmann::ordered_json curve;
  std::vector<double> rpm;
  for (double w : e.speed) rpm.push_back(w / kRpm);
  curve["speed_rpm"] = rpm;
  curve["torque"] = e.full_torque;
  curve["drag_torque"] = e.drag_torque;
  engine["full_load"] = curve;
  out["engine"] = engine;
  nlohmann::ordered_json gearbox;
  std::vector<double> ratios;
  nlohmann::ordered_json losses = nlohmann::ordered_json::array();
  for (const models::Gear& gear : p.params.gears) {
    ratios.push_back(gear.ratio);
    losses.push_back(FormatLoss(gear.loss));
  }
  gearbox["ratios"] = ratios;
  gearbox["losses"] = losses;
  out["gearbox"] = gearbox;
  out["axle"] = {{"ratio", p.params.axle_ratio}, {"loss", FormatLoss(p.params.axle_loss)}};
  nlohmann::ordered_json shift;
  std::vector<double> down;
  std::vector<double> up;
  for (double w : p.shift.polygon.down_speed) down.push_back(w / kRpm);
  for (double w : p.shift.polygon.up_speed) up.push_back(w / kRpm);
  shift["polygon"] = {{"torque", p.shift.polygon.torque}, {"down_rpm", down}, {"up_rpm", up}};
  shift["min_time_between_shifts"] = p.shift.min_time_between_shifts;
  shift["traction_interruption"] = p.shift.traction_interruption;
  shift["torque_reserve"] = p.shift.torque_reserve;
  shift["skip_gears"] = p.shift.skip_gears;
  shift["early_upshift"] = p.shift.early_upshift;
  shift["start_acceleration"] = p.shift.start_acceleration;
  shift["start_torque_reserve"] = p.shift.start_torque_reserve;
  shift["launch_speed_rpm"] = p.shift.launch_speed / kRpm;
  out["shift"] = shift;
  const CruiseControl& c = p.cruise;
  const auto table = [](const std::vector<double>& speed, const std::vector<double>& limit) {
    std::vector<double> kmh;
    for (double v : speed) kmh.push_back(v / kKmh);
    return nlohmann::ordered_json{{"speed_kmh", kmh}, {"limit", limit}};
  };
  nlohmann::ordered_json cruise;
  cruise["kp"] = c.kp;
  cruise["ki"] = c.ki;
  cruise["kb"] = c.kb;
  cruise["acceleration"] = table(c.acceleration_speed, c.acceleration_limit);
  cruise["deceleration"] = table(c.deceleration_speed, c.deceleration_limit);
  cruise["overspeed_kmh"] = c.overspeed / kKmh;
  cruise["overspeed_min_speed_kmh"] = c.overspeed_min_speed / kKmh;
  cruise["lookahead_deceleration"] = c.lookahead_deceleration;
  cruise["lookahead_min_speed_kmh"] = c.lookahead_min_speed / kKmh;
  cruise["brake_time_constant"] = c.brake_time_constant;
  cruise["max_brake_deceleration"] = c.max_brake_deceleration;
  cruise["retarder_max_torque"] = c.retarder_max_torque;
  out["cruise"] = cruise;
  return out;
}

models::ShiftRules ShiftRulesOf(const ShiftStrategy& strategy) {
  models::ShiftRules rules;
  rules.polygon = strategy.polygon;
  rules.min_time_between_shifts = strategy.min_time_between_shifts;
  rules.downshift_after_upshift_delay = strategy.downshift_after_upshift_delay;
  rules.upshift_after_downshift_delay = strategy.upshift_after_downshift_delay;
  rules.upshift_min_acceleration = strategy.upshift_min_acceleration;
  rules.torque_reserve = strategy.torque_reserve;
  rules.launch_speed = strategy.launch_speed;
  rules.traction_interruption = strategy.traction_interruption;
  rules.start_acceleration = strategy.start_acceleration;
  rules.start_torque_reserve = strategy.start_torque_reserve;
  rules.skip_gears = strategy.skip_gears;
  rules.early_upshift = strategy.early_upshift;
  return rules;
}

}  // namespace longhaul
