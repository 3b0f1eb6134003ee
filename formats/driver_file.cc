// Driver files; see driver_file.h.
#include "formats/driver_file.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/json_text.h"
#include "formats/text_fields.h"

namespace longhaul::prediction {
namespace {

using json_text::Position;
using json_text::PositionOf;
using nlohmann::json;

struct ParameterKey {
  const char* name;
  bool driver3_only;
};
constexpr std::array<ParameterKey, 12> kParameterKeys = {{
    {"Kp", false},
    {"Ki", false},
    {"Kb", false},
    {"pmax", false},
    {"overspeed", true},
    {"overspeed_min_speed", true},
    {"preview_distance", true},
    {"coast_deceleration", true},
    {"brake_deceleration", true},
    {"acceleration_limit", true},
    {"brake_time_constant", true},
    {"max_brake_deceleration", true},
}};

std::string AllowedKeys(int driver) {
  std::string allowed = "driver";
  for (const ParameterKey& key : kParameterKeys) {
    if (driver == 3 || !key.driver3_only) allowed += std::string(", ") + key.name;
  }
  return allowed + ", description, fit";
}

double* Field(DriverFile* file, const std::string& key) {
  models::Driver3Params& d = file->three;
  if (key == "overspeed") return &d.overspeed;
  if (key == "overspeed_min_speed") return &d.overspeed_min_speed;
  if (key == "preview_distance") return &d.preview_distance;
  if (key == "coast_deceleration") return &d.coast_deceleration;
  if (key == "brake_deceleration") return &d.brake_deceleration;
  if (key == "acceleration_limit") return &d.acceleration_limit;
  if (key == "brake_time_constant") return &d.brake_time_constant;
  if (key == "max_brake_deceleration") return &d.max_brake_deceleration;
  return nullptr;
}

}  // namespace

bool SetDriverParameter(DriverFile* file, const std::string& key, double value) {
  if (key == "Kp") {
    file->basic.Kp = file->three.Kp = value;
  } else if (key == "Ki") {
    file->basic.Ki = file->three.Ki = value;
  } else if (key == "Kb") {
    file->basic.Kb = file->three.Kb = value;
  } else if (key == "pmax") {
    file->basic.pmax = file->three.pmax = value;
  } else if (double* field = Field(file, key)) {
    *field = value;
  } else {
    return false;
  }
  file->given.insert(key);
  return true;
}

DriverFile ParseDriverFile(std::string_view file_text, const std::string& source) {
  json document = json_text::ParseJsonObject(
      file_text, source,
      {"driver file", "a driver file is one flat object", "{\"driver\": 3, \"Kp\": 758320}", ""});
  const std::vector<json_text::KeyAt> keys = json_text::TopLevelKeys(file_text);
  const auto fail_at = [&](const std::string& key, const std::string& message) {
    for (const json_text::KeyAt& at : keys) {
      if (at.key == key) {
        const Position position = PositionOf(file_text, at.offset);
        throw InputError(source, position.line, position.column, message);
      }
    }
    throw InputError(source, 0, 0, message);
  };
  for (std::size_t i = 0; i < keys.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (keys[j].key == keys[i].key) {
        const Position at = PositionOf(file_text, keys[i].offset);
        throw InputError(source, at.line, at.column,
                         "key '" + keys[i].key + "' appears twice; keep one");
      }
    }
  }
  DriverFile file;
  file.source = source;
  if (!document.contains("driver")) {
    throw InputError(source, 1, 1, "the key 'driver' (1, 2 or 3) is missing");
  }
  const json& driver = document["driver"];
  if (!driver.is_number_integer() || driver.get<int>() < 1 || driver.get<int>() > 3) {
    fail_at("driver", "'driver' must be 1, 2 or 3, not " + json_text::Describe(driver));
  }
  file.driver = driver.get<int>();
  // The keys in file order, so that the first bad one is reported.
  std::vector<std::string> ordered;
  for (const json_text::KeyAt& at : keys) ordered.push_back(at.key);
  for (const auto& item : document.items()) {
    if (std::find(ordered.begin(), ordered.end(), item.key()) == ordered.end()) {
      ordered.push_back(item.key());
    }
  }
  for (const std::string& key : ordered) {
    if (!document.contains(key) || key == "driver") continue;
    const json& value = document[key];
    if (key == "description") {
      if (!value.is_string()) fail_at(key, "'description' must be a string");
      file.description = value.get<std::string>();
      continue;
    }
    if (key == "fit") {
      if (!value.is_object()) fail_at(key, "'fit' must be a JSON object");
      file.fit = nlohmann::ordered_json::parse(value.dump());
      continue;
    }
    const auto known = std::find_if(kParameterKeys.begin(), kParameterKeys.end(),
                                    [&](const ParameterKey& k) { return key == k.name; });
    if (known == kParameterKeys.end()) {
      std::string message = "unknown key '" + key + "' (allowed for driver #" +
                            std::to_string(file.driver) + ": " + AllowedKeys(file.driver) + ")";
      for (const ParameterKey& k : kParameterKeys) {
        if (json_text::LooksLike(key, k.name)) {
          message += "; did you mean '" + std::string(k.name) + "'?";
          break;
        }
      }
      fail_at(key, message);
    }
    if (known->driver3_only && file.driver != 3) {
      fail_at(key, "'" + key + "' is a parameter of driver #3, not of driver #" +
                       std::to_string(file.driver) + " (allowed: " + AllowedKeys(file.driver) +
                       ")");
    }
    if (!value.is_number()) {
      fail_at(key,
              "the value of '" + key + "' must be a number, not " + json_text::Describe(value));
    }
    const double number = value.get<double>();
    if (!std::isfinite(number)) fail_at(key, "the value of '" + key + "' is not finite");
    SetDriverParameter(&file, key, number);
  }
  // Ranges: the closed loops' own checks.
  std::string why;
  if (file.driver == 3) {
    if (!file.three.IsValid(&why)) {
      // Name the key the message starts with.
      const std::string key = why.substr(0, why.find(' '));
      fail_at(key, why);
    }
  } else {
    const auto check = [&](const char* key, double value, bool positive) {
      if (positive ? !(value > 0.0) : !(value >= 0.0)) {
        fail_at(key, std::string("'") + key + "' = " + text::FormatShortest(value) +
                         (positive ? " must be positive" : " must not be negative"));
      }
    };
    check("Kp", file.basic.Kp, false);
    check("Ki", file.basic.Ki, false);
    check("Kb", file.basic.Kb, true);
    check("pmax", file.basic.pmax, true);
  }
  return file;
}

DriverFile ReadDriverFile(const std::filesystem::path& path) {
  return ParseDriverFile(ReadWholeFile(path), path.string());
}

std::string FormatDriverFile(const DriverFile& file) {
  nlohmann::ordered_json out;
  out["driver"] = file.driver;
  if (file.driver == 3) {
    const models::Driver3Params& d = file.three;
    out["Kp"] = d.Kp;
    out["Ki"] = d.Ki;
    out["Kb"] = d.Kb;
    out["pmax"] = d.pmax;
    out["overspeed"] = d.overspeed;
    out["overspeed_min_speed"] = d.overspeed_min_speed;
    out["preview_distance"] = d.preview_distance;
    out["coast_deceleration"] = d.coast_deceleration;
    out["brake_deceleration"] = d.brake_deceleration;
    out["acceleration_limit"] = d.acceleration_limit;
    out["brake_time_constant"] = d.brake_time_constant;
    out["max_brake_deceleration"] = d.max_brake_deceleration;
  } else {
    out["Kp"] = file.basic.Kp;
    out["Ki"] = file.basic.Ki;
    out["Kb"] = file.basic.Kb;
    out["pmax"] = file.basic.pmax;
  }
  if (!file.description.empty()) out["description"] = file.description;
  if (!file.fit.is_null()) out["fit"] = file.fit;
  return out.dump(2) + "\n";
}

}  // namespace longhaul::prediction
