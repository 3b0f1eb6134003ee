// Truck parameter files (docs/formats.md, "Truck parameters"): one JSON object whose keys, all
// optional, default to Table 6.1: m, J_wheel, r_wheel, A_f, C_d, C_roll, rho_a, g, W; CdAf
// overrides C_d·A_f when given. `description` (a string) is allowed for the reader's benefit and
// `powertrain` (an object) is kept for the reference plant. Any other key is an error: it catches
// typos. Ranges: m, J_wheel ≥ 0 (m > 0), r_wheel, A_f, C_d, CdAf, rho_a, g > 0, C_roll ≥ 0,
// |W| ≤ 50 m/s, every number finite.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "models/truck.h"

namespace longhaul {

struct TruckFile {
  models::TruckParams params;              // what the models use (CdAf = C_d·A_f unless given)
  double A_f = models::kTable61FrontArea;  // as given or defaulted, for reports
  double C_d = models::kTable61DragCoeff;
  std::string description;
  nlohmann::json powertrain;  // null unless the file has one
  std::string source;         // where it came from ("" for the built-in default)
};

// The Table 6.1 truck.
TruckFile DefaultTruck();

TruckFile ParseTruck(std::string_view text, const std::string& source);
TruckFile ReadTruck(const std::filesystem::path& path);

// Writes every key (CdAf included), so the file reads back to the same parameters.
void WriteTruck(const std::filesystem::path& path, const TruckFile& truck);
std::string FormatTruck(const TruckFile& truck);

}  // namespace longhaul
