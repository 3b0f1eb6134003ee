// Truck parameter files (docs/formats.md, "Truck parameters"): JSON read with nlohmann-json.
//
// nlohmann-json gives no positions for the values it parses, so errors about a key are located
// by a small scan of the text that records where each top-level key starts (it tracks strings,
// escapes and nesting, so a key of the same name inside "powertrain" is not mistaken for it).
// Parse errors carry a byte offset, converted here to line and column.
#include "formats/truck_file.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <optional>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/json_text.h"
#include "formats/text_fields.h"

namespace longhaul {
namespace {

using json_text::Describe;
using json_text::KeyAt;
using json_text::LooksLike;
using json_text::Position;
using json_text::PositionOf;
using json_text::TopLevelKeys;
using nlohmann::json;

// The numeric keys, their valid range and what they are, in the order they are written.
enum class Range { kPositive, kNonNegative, kWind };
struct NumericKey {
  const char* name;
  Range range;
  const char* meaning;
};
constexpr std::array<NumericKey, 10> kNumericKeys = {{
    {"m", Range::kPositive, "the mass in kg"},
    {"J_wheel", Range::kNonNegative, "the lumped wheel inertia in kg m^2"},
    {"r_wheel", Range::kPositive, "the wheel radius in m"},
    {"A_f", Range::kPositive, "the front area in m^2"},
    {"C_d", Range::kPositive, "the drag coefficient"},
    {"CdAf", Range::kPositive, "the drag area C_d*A_f in m^2"},
    {"C_roll", Range::kNonNegative, "the rolling resistance coefficient"},
    {"rho_a", Range::kPositive, "the air density in kg/m^3"},
    {"g", Range::kPositive, "the gravitational acceleration in m/s^2"},
    {"W", Range::kWind, "the wind speed in m/s"},
}};
constexpr double kMaxAbsWind = 50.0;  // |W| [m/s]: a hurricane; anything above is a unit error

std::string AllowedKeys() {
  std::string allowed;
  for (const NumericKey& key : kNumericKeys) allowed += std::string(key.name) + ", ";
  return allowed + "description, powertrain";
}

}  // namespace

TruckFile DefaultTruck() { return TruckFile{}; }

TruckFile ParseTruck(std::string_view file_text, const std::string& source) {
  json document = json_text::ParseJsonObject(
      file_text, source,
      {"truck file", "a truck file needs at most 5", "{\"m\": 35737, \"C_roll\": 0.0048}",
       "; {} gives the Table 6.1 truck"});

  const std::vector<KeyAt> keys = TopLevelKeys(file_text);
  const auto first_offset = [&keys](const std::string& key) {
    for (const KeyAt& at : keys) {
      if (at.key == key) return at.offset;
    }
    return std::string_view::npos;  // a key written with escapes: not found, reported last
  };
  for (std::size_t i = 0; i < keys.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (keys[j].key == keys[i].key) {
        const Position at = PositionOf(file_text, keys[i].offset);
        throw InputError(source, at.line, at.column,
                         "key '" + keys[i].key + "' appears twice (line " +
                             std::to_string(PositionOf(file_text, keys[j].offset).line) +
                             " too); keep one");
      }
    }
  }

  TruckFile truck;
  truck.source = source;
  std::optional<double> drag_area;
  // The keys in the order of the file, so the first bad one is the one reported.
  std::vector<std::pair<std::string, const json*>> items;
  for (const auto& item : document.items()) items.emplace_back(item.key(), &item.value());
  std::stable_sort(items.begin(), items.end(), [&](const auto& a, const auto& b) {
    return first_offset(a.first) < first_offset(b.first);
  });
  for (const auto& item : items) {
    const std::string& key = item.first;
    const json& value = *item.second;
    const auto fail = [&](const std::string& message) {
      const std::size_t offset = first_offset(key);
      const Position at =
          offset == std::string_view::npos ? Position{0, 0} : PositionOf(file_text, offset);
      throw InputError(source, at.line, at.column, message);
    };
    if (key == "description") {
      if (!value.is_string()) fail("'description' must be a string, not " + Describe(value));
      truck.description = value.get<std::string>();
      continue;
    }
    if (key == "powertrain") {
      if (!value.is_object()) {
        fail("'powertrain' must be a JSON object ({...}), not " + Describe(value));
      }
      truck.powertrain = value;
      continue;
    }
    const auto numeric = std::find_if(kNumericKeys.begin(), kNumericKeys.end(),
                                      [&](const NumericKey& k) { return key == k.name; });
    if (numeric == kNumericKeys.end()) {
      std::string message = "unknown key '" + key + "' (allowed: " + AllowedKeys() + ")";
      for (const NumericKey& known : kNumericKeys) {
        if (LooksLike(key, known.name)) {
          message += "; did you mean '" + std::string(known.name) + "'?";
          break;
        }
      }
      fail(message);
    }
    if (!value.is_number()) {
      fail("the value of '" + key + "' must be a number, not " + Describe(value));
    }
    const double number = value.get<double>();
    if (!std::isfinite(number)) fail("the value of '" + key + "' is not finite");
    const std::string shown = "'" + key + "' = " + text::FormatShortest(number);
    switch (numeric->range) {
      case Range::kPositive:
        if (!(number > 0.0)) fail(shown + " must be positive (" + numeric->meaning + ")");
        break;
      case Range::kNonNegative:
        if (number < 0.0) fail(shown + " must not be negative (" + numeric->meaning + ")");
        break;
      case Range::kWind:
        if (std::abs(number) > kMaxAbsWind) {
          fail(shown + " is out of range (|W| <= 50 m/s; " + numeric->meaning + ")");
        }
        break;
    }
    if (key == "m") truck.params.m = number;
    if (key == "J_wheel") truck.params.J_wheel = number;
    if (key == "r_wheel") truck.params.r_wheel = number;
    if (key == "A_f") truck.A_f = number;
    if (key == "C_d") truck.C_d = number;
    if (key == "CdAf") drag_area = number;
    if (key == "C_roll") truck.params.C_roll = number;
    if (key == "rho_a") truck.params.rho_a = number;
    if (key == "g") truck.params.g = number;
    if (key == "W") truck.params.W = number;
  }
  truck.params.CdAf = drag_area.value_or(truck.C_d * truck.A_f);
  return truck;
}

TruckFile ReadTruck(const std::filesystem::path& path) {
  return ParseTruck(ReadWholeFile(path), path.string());
}

std::string FormatTruck(const TruckFile& truck) {
  nlohmann::ordered_json out;
  if (!truck.description.empty()) out["description"] = truck.description;
  out["m"] = truck.params.m;
  out["J_wheel"] = truck.params.J_wheel;
  out["r_wheel"] = truck.params.r_wheel;
  out["A_f"] = truck.A_f;
  out["C_d"] = truck.C_d;
  out["CdAf"] = truck.params.CdAf;
  out["C_roll"] = truck.params.C_roll;
  out["rho_a"] = truck.params.rho_a;
  out["g"] = truck.params.g;
  out["W"] = truck.params.W;
  if (!truck.powertrain.is_null()) out["powertrain"] = truck.powertrain;
  return out.dump(2) + "\n";
}

void WriteTruck(const std::filesystem::path& path, const TruckFile& truck) {
  const std::string text = FormatTruck(truck);
  WriteFileAtomically(path, [&text](std::ostream& out) { out << text; });
}

}  // namespace longhaul
