// Driver files (docs/formats.md, "Driver file"): one JSON object with the closed loop's driver
// and its parameters, written by `longhaul fit-predictor` and read by `--driver-file` in
// `predict`, `evaluate` and `uncertainty` (explicit options override it).
//
//   {"driver": 3, "Kp": 7.6e5, "Ki": 2.6e5, "Kb": 1, "pmax": 3.5e5, "overspeed": 1.39, ...}
//
// `driver` (1, 2 or 3) is required. Drivers #1 and #2 take Kp, Ki, Kb, pmax; driver #3 also the
// keys of models::Driver3Params (overspeed, overspeed_min_speed, preview_distance,
// coast_deceleration, brake_deceleration, acceleration_limit, brake_time_constant,
// max_brake_deceleration). `description` (a string) and `fit` (an object: what the fit reports)
// are allowed and not used. Any other key, a key of another driver, a value that is not a finite
// number or out of its range is an InputError naming the file, line and column of the key.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>

#include "models/closed_loop3.h"
#include "models/driver.h"

namespace longhaul::prediction {

struct DriverFile {
  int driver = 1;               // 1, 2 or 3
  models::DriverParams basic;   // drivers #1 and #2 (Kp, Ki, Kb, pmax)
  models::Driver3Params three;  // driver #3 (Kp, Ki, Kb, pmax shared with `basic`)
  std::set<std::string> given;  // the parameter keys the file sets
  std::string description;
  nlohmann::ordered_json fit;  // null unless the file has one
  std::string source;
};

DriverFile ParseDriverFile(std::string_view text, const std::string& source);
DriverFile ReadDriverFile(const std::filesystem::path& path);

// The file's text: driver, the parameters of that driver, then description and fit if set.
std::string FormatDriverFile(const DriverFile& file);

// Sets parameter `key` (a driver file key) of `file` to `value`; false if the key is unknown.
bool SetDriverParameter(DriverFile* file, const std::string& key, double value);

}  // namespace longhaul::prediction
