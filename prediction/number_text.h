// A number in the messages of the prediction library: %.10g, enough to name a position or a
// speed exactly as a user typed it.
#pragma once

#include <cstdio>
#include <string>

namespace longhaul::prediction::internal {

inline std::string NumberText(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", value);
  return buffer;
}

}  // namespace longhaul::prediction::internal
