// A small valid plant truck as JSON text (formats/powertrain_file.h), which the validation tests
// of the reader and of `longhaul simulate` change one part at a time.
#pragma once

#include <gtest/gtest.h>

#include <string>

namespace longhaul::testing {

inline const std::string kSmallPlantTruck = R"({
  "m": 30000,
  "powertrain": {
    "engine": {
      "idle_speed_rpm": 600,
      "full_load": {
        "speed_rpm": [600, 1000, 1500, 2000],
        "torque": [1000, 2000, 2000, 1500],
        "drag_torque": [-100, -150, -200, -250]
      }
    },
    "gearbox": {"ratios": [12.0, 6.0, 3.0, 1.0]},
    "axle": {"ratio": 3.0},
    "shift": {"polygon": {"torque": [0, 2000], "down_rpm": [700, 1000], "up_rpm": [1400, 1800]}}
  }
})";

// `text` with the first `from` replaced by `to`; a test failure if `from` is not there.
inline std::string ReplaceOnce(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at == std::string::npos) return text;
  return text.replace(at, from.size(), to);
}

}  // namespace longhaul::testing
