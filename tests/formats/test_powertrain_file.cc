// The plant's truck files (formats/powertrain_file.h):
//  - data/trucks/vecto-40t-reference.json against the VECTO 3.0.1 files it was read from (the
//    .vfld, .veng, .vgbx, .vveh, .vgbs, the .vtlm loss maps row by row, Truck.vacc, the
//    declaration tables) and against the effective coefficients that VECTO's own reference
//    trace shows (its power split), each read here independently of the code under test;
//  - the default powertrain equals that file's; FormatPowertrain reads back to the same;
//  - every validation rule, with the file, line and column found here by searching the text.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/powertrain_file.h"
#include "tests/support/input_error_testing.h"
#include "tests/support/plant_truck_text.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::ThrowsInputError;

constexpr double kRpm = std::numbers::pi / 30.0;
const fs::path kVectoTruck = fs::path(LONGHAUL_SOURCE_DIR) / "data/trucks/vecto-40t-reference.json";
const fs::path kVecto = fs::path(LONGHAUL_VECTO_DIR) / "v3.0.1";
const fs::path kVectoFolder = kVecto / "40t_Long_Haul_Truck";

#define SKIP_WITHOUT_VECTO()                                                          \
  if (!fs::exists(kVectoFolder)) {                                                    \
    GTEST_SKIP() << "VECTO data not found at " << kVectoFolder                        \
                 << " (../shared/data/vecto beside the project); skipping the check"; \
  }

// ---- Independent readers of the VECTO files ------------------------------------------------

std::string WithoutBom(std::string text) {
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  return text;
}

nlohmann::json ReadVectoJson(const fs::path& path) {
  return nlohmann::json::parse(WithoutBom(ReadWholeFile(path)));
}

// The numeric rows of a VECTO CSV file (header skipped, every field parsed with strtod).
std::vector<std::vector<double>> ReadVectoCsv(const fs::path& path) {
  std::istringstream in(WithoutBom(ReadWholeFile(path)));
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> row;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::strtod(field.c_str(), nullptr));
    rows.push_back(row);
  }
  return rows;
}

// A VECTO CSV with a header of names, as columns by name (a field "-" reads as 0).
std::map<std::string, std::vector<double>> ReadVectoTable(const fs::path& path) {
  std::istringstream in(WithoutBom(ReadWholeFile(path)));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  std::string name;
  while (std::getline(header, name, ',')) names.push_back(name);
  std::map<std::string, std::vector<double>> table;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string field;
    for (std::size_t c = 0; c < names.size() && std::getline(fields, field, ','); ++c) {
      table[names[c]].push_back(std::strtod(field.c_str(), nullptr));
    }
  }
  return table;
}

// ---- The VECTO truck set against its sources -----------------------------------------------

TEST(VectoTruckSet, EngineIsTheVfldAndVeng) {
  SKIP_WITHOUT_VECTO();
  const PlantTruck truck = ReadPlantTruck(kVectoTruck);
  const models::EngineParams& e = truck.powertrain.params.engine;
  const auto curve = ReadVectoCsv(kVectoFolder / "40t_Long_Haul_Truck.vfld");
  ASSERT_EQ(curve.size(), e.speed.size());
  for (std::size_t i = 0; i < curve.size(); ++i) {
    // The file writes 799.9999999 for 800; the set rounds to whole rpm.
    EXPECT_NEAR(e.speed[i] / kRpm, curve[i][0], 2e-6) << i;
    EXPECT_EQ(e.full_torque[i], curve[i][1]) << i;
    EXPECT_EQ(e.drag_torque[i], curve[i][2]) << i;
  }
  const nlohmann::json veng = ReadVectoJson(kVectoFolder / "40t_Long_Haul_Truck.veng");
  EXPECT_DOUBLE_EQ(e.idle_speed / kRpm, veng["Body"]["IdlingSpeed"].get<double>());
  EXPECT_EQ(e.inertia, veng["Body"]["Inertia"].get<double>());
  EXPECT_DOUBLE_EQ(e.max_speed / kRpm, curve.back()[0]);
}

TEST(VectoTruckSet, GearboxIsTheVgbxAndItsLossMapsRowByRow) {
  SKIP_WITHOUT_VECTO();
  const PlantTruck truck = ReadPlantTruck(kVectoTruck);
  const models::PowertrainParams& p = truck.powertrain.params;
  const nlohmann::json vgbx = ReadVectoJson(kVectoFolder / "40t_Long_Haul_Truck.vgbx");
  const nlohmann::json& gears = vgbx["Body"]["Gears"];
  ASSERT_EQ(gears.size(), p.gears.size() + 1);  // VECTO's entry 0 is the axle
  EXPECT_EQ(p.axle_ratio, gears[0]["Ratio"].get<double>());
  // Every row of a map up to the engine's largest torque: loss = c_0 + c_1 n + c_2 |T| (n in
  // rpm). The maps are written with 3 decimals of Nm; 1e-9 Nm is the arithmetic's rounding,
  // so the fit is exact there. Beyond it the gearbox maps have one more row (2800 or 3000 Nm,
  // torques the engine cannot make) on a flatter slope; at the full-load torque itself,
  // interpolated between the rows around it, the linear loss is within 1 Nm (0.04 %).
  const double max_torque =
      *std::max_element(p.engine.full_torque.begin(), p.engine.full_torque.end());
  const auto check_map = [max_torque](const models::TransmissionLoss& loss, const fs::path& map,
                                      double input_scale) {
    int rows = 0;
    const auto rows_of_map = ReadVectoCsv(map);
    for (std::size_t k = 0; k < rows_of_map.size(); ++k) {
      const std::vector<double>& row = rows_of_map[k];
      const auto linear = [&](double torque) {
        return loss.constant + loss.per_speed * row[0] * kRpm + loss.fraction * std::abs(torque);
      };
      if (std::abs(row[1]) <= max_torque * input_scale) {
        EXPECT_NEAR(linear(row[1]), row[2], 1e-9) << map << " n=" << row[0] << " T=" << row[1];
        ++rows;
      } else if (row[1] > 0 && k > 0 && rows_of_map[k - 1][0] == row[0] &&
                 rows_of_map[k - 1][1] < max_torque * input_scale) {
        const std::vector<double>& below = rows_of_map[k - 1];
        const double at = max_torque * input_scale;
        const double map_loss =
            below[2] + (at - below[1]) / (row[1] - below[1]) * (row[2] - below[2]);
        EXPECT_NEAR(linear(at), map_loss, 1.0) << map << " n=" << row[0] << " at full load";
      }
    }
    EXPECT_GT(rows, 100) << map;
  };
  for (std::size_t g = 0; g < p.gears.size(); ++g) {
    EXPECT_EQ(p.gears[g].ratio, gears[g + 1]["Ratio"].get<double>()) << "gear " << g + 1;
    check_map(p.gears[g].loss, kVectoFolder / gears[g + 1]["LossMap"].get<std::string>(), 1.0);
  }
  // The axle's input torque is the gearbox output: up to full load times the first gear.
  check_map(p.axle_loss, kVectoFolder / gears[0]["LossMap"].get<std::string>(),
            p.gears.front().ratio);
  const ShiftStrategy& shift = truck.powertrain.shift;
  EXPECT_EQ(shift.traction_interruption, vgbx["Body"]["TracInt"].get<double>());
  EXPECT_EQ(shift.min_time_between_shifts, vgbx["Body"]["ShiftTime"].get<double>());
  EXPECT_DOUBLE_EQ(shift.torque_reserve, vgbx["Body"]["TqReserve"].get<double>() / 100.0);
  EXPECT_DOUBLE_EQ(shift.start_torque_reserve,
                   vgbx["Body"]["StartTqReserve"].get<double>() / 100.0);
  EXPECT_EQ(shift.start_acceleration, vgbx["Body"]["StartAcc"].get<double>());
  EXPECT_EQ(shift.skip_gears, vgbx["Body"]["SkipGears"].get<bool>());
  EXPECT_EQ(shift.early_upshift, vgbx["Body"]["EaryShiftUp"].get<bool>());
  // The 3.x AMT rules that the 3.0.1 gearbox file predates: VECTO's generic class-5 AMT.
  const fs::path amt = fs::path(LONGHAUL_VECTO_DIR) / "class5-tractor/DeclarationMode/AMT_12.vgbx";
  if (fs::exists(amt)) {
    const nlohmann::json body = ReadVectoJson(amt)["Body"];
    EXPECT_EQ(shift.downshift_after_upshift_delay, body["DownshiftAferUpshiftDelay"].get<double>());
    EXPECT_EQ(shift.upshift_after_downshift_delay,
              body["UpshiftAfterDownshiftDelay"].get<double>());
    EXPECT_EQ(shift.upshift_min_acceleration, body["UpshiftMinAcceleration"].get<double>());
  }
  const auto polygon = ReadVectoCsv(kVectoFolder / "ShiftPolygons.vgbs");
  ASSERT_EQ(polygon.size(), shift.polygon.torque.size());
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    EXPECT_EQ(shift.polygon.torque[i], polygon[i][0]);
    EXPECT_DOUBLE_EQ(shift.polygon.down_speed[i] / kRpm, polygon[i][1]);
    EXPECT_DOUBLE_EQ(shift.polygon.up_speed[i] / kRpm, polygon[i][2]);
  }
}

TEST(VectoTruckSet, VehicleIsTheVvehWithTheDeclarationLoading) {
  SKIP_WITHOUT_VECTO();
  const PlantTruck truck = ReadPlantTruck(kVectoTruck);
  const nlohmann::json vveh = ReadVectoJson(kVectoFolder / "40t_Long_Haul_Truck.vveh");
  const nlohmann::json& body = vveh["Body"];
  EXPECT_DOUBLE_EQ(truck.truck.params.r_wheel, body["rdyn"].get<double>() / 1000.0);
  // Mass: curb weight + the class-5 long-haul body/trailer mass + the reference payload
  // (SegmentTable.csv, row "Tractor, 4x2, class 5": "Mass Extra - Long haul", "Payload").
  std::istringstream segments(WithoutBom(ReadWholeFile(kVecto / "Declaration/SegmentTable.csv")));
  std::string line;
  std::getline(segments, line);
  std::vector<std::string> names;
  {
    std::stringstream header(line);
    std::string name;
    while (std::getline(header, name, ',')) names.push_back(name);
  }
  double extra = 0.0;
  double payload = 0.0;
  while (std::getline(segments, line)) {
    std::vector<std::string> fields;
    std::stringstream row(line);
    std::string field;
    while (std::getline(row, field, ',')) fields.push_back(field);
    if (fields.size() < names.size() || fields[1] != "Tractor" || fields[5] != "5") continue;
    for (std::size_t c = 0; c < names.size(); ++c) {
      if (names[c] == "Mass Extra - Long haul") extra = std::stod(fields[c]);
      if (names[c] == "Payload - Long haul") payload = std::stod(fields[c]);
    }
  }
  EXPECT_EQ(payload, 19300.0);
  EXPECT_EQ(truck.truck.params.m, body["CurbWeight"].get<double>() + extra + payload);
  // Wheel inertia: the tractor's axles from the .vveh (single tyres 2, twin tyres 4 per axle)
  // with Wheels.csv inertias, plus the 3-axle generic semitrailer ST1 (Body_Trailers_Weights:
  // 385/65 R22.5, single tyres).
  std::map<std::string, double> wheel_inertia;
  {
    std::istringstream wheels(WithoutBom(ReadWholeFile(kVecto / "Declaration/Wheels.csv")));
    std::getline(wheels, line);
    while (std::getline(wheels, line)) {
      const std::size_t comma = line.find(',');
      wheel_inertia[line.substr(0, comma)] = std::strtod(line.c_str() + comma + 1, nullptr);
    }
  }
  double inertia = 0.0;
  for (const nlohmann::json& axle : body["AxleConfig"]["Axles"]) {
    inertia += (axle["TwinTyres"].get<bool>() ? 4 : 2) *
               wheel_inertia.at(axle["Wheels"].get<std::string>());
  }
  inertia += 3 * 2 * wheel_inertia.at("385/65 R22.5");
  EXPECT_NEAR(truck.truck.params.J_wheel, inertia, 1e-9);
  EXPECT_EQ(truck.truck.params.g, 9.81);  // VECTO's constant (docs/RRC.md)
  EXPECT_EQ(truck.truck.params.W, 0.0);   // VECTO's cycles have no wind
  // Acceleration and deceleration limits: Truck.vacc.
  const auto vacc = ReadVectoCsv(kVecto / "Declaration/Truck.vacc");
  const CruiseControl& cruise = truck.powertrain.cruise;
  ASSERT_EQ(vacc.size(), cruise.acceleration_speed.size());
  for (std::size_t i = 0; i < vacc.size(); ++i) {
    EXPECT_NEAR(cruise.acceleration_speed[i] * 3.6, vacc[i][0], 1e-9);
    EXPECT_EQ(cruise.acceleration_limit[i], vacc[i][1]);
    EXPECT_NEAR(cruise.deceleration_speed[i] * 3.6, vacc[i][0], 1e-9);
    EXPECT_EQ(cruise.deceleration_limit[i], -vacc[i][2]);
  }
}

// The effective coefficients that VECTO's reference trace shows through its power split:
// Proll = C_roll m g cos θ v, Pair = ½ ρ CdA v³ (energy-weighted: CdA depends on speed in
// VECTO's declaration mode), Pa Veh = (m + J_wheel/r²) a v, Paux constant.
TEST(VectoTruckSet, EffectiveCoefficientsAreThoseOfTheReferenceTrace) {
  SKIP_WITHOUT_VECTO();
  const PlantTruck truck = ReadPlantTruck(kVectoTruck);
  const models::TruckParams& p = truck.truck.params;
  auto trace = ReadVectoTable(
      kVecto / "reference_results/40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod");
  const std::vector<double>& v_kmh = trace.at("v_act [km/h]");
  double c_roll_min = 1.0;
  double c_roll_max = 0.0;
  double air = 0.0;
  double cube = 0.0;
  std::vector<double> masses;
  for (std::size_t k = 0; k < v_kmh.size(); ++k) {
    const double v = v_kmh[k] / 3.6;
    if (v < 1.0) continue;
    const double theta = std::atan(trace.at("grad [%]")[k] / 100.0);
    const double c_roll = 1000.0 * trace.at("Proll [kW]")[k] / (p.m * p.g * std::cos(theta) * v);
    c_roll_min = std::min(c_roll_min, c_roll);
    c_roll_max = std::max(c_roll_max, c_roll);
    air += 1000.0 * trace.at("Pair [kW]")[k];
    cube += 0.5 * p.rho_a * v * v * v;
    const double a = trace.at("acc [m/s²]")[k];
    if (std::abs(a) > 0.05) masses.push_back(1000.0 * trace.at("Pa Veh [kW]")[k] / (a * v));
    EXPECT_EQ(trace.at("Paux [kW]")[k] * 1000.0, truck.powertrain.params.engine.auxiliary_power);
  }
  // C_roll is constant in the trace (to the 7 digits it prints) and the set rounds it to 4.
  EXPECT_LT(c_roll_max - c_roll_min, 1e-8);
  EXPECT_NEAR(p.C_roll, c_roll_min, 5e-7);
  // CdA: the set's value is the trace's energy-weighted one to 0.1 %.
  EXPECT_NEAR(p.CdAf, air / cube, 1e-3 * p.CdAf);
  // The reduced mass of the trace is the set's m + J_wheel/r² to 0.01 % (rounding of printing).
  std::sort(masses.begin(), masses.end());
  EXPECT_NEAR(models::EquivalentMass(p), masses[masses.size() / 2], 1e-4 * p.m);
}

// ---- The default powertrain, the format round trip -------------------------------------------

void ExpectSamePowertrain(const Powertrain& a, const Powertrain& b) {
  // Speeds go through rpm and km/h in the file: equal to 1e-12 relative.
  const auto near = [](double x, double y) { return std::abs(x - y) <= 1e-12 * std::abs(y); };
  const auto same = [&](const std::vector<double>& x, const std::vector<double>& y) {
    if (x.size() != y.size()) return false;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!near(x[i], y[i])) return false;
    }
    return true;
  };
  const models::EngineParams& ea = a.params.engine;
  const models::EngineParams& eb = b.params.engine;
  EXPECT_TRUE(same(ea.speed, eb.speed));
  EXPECT_TRUE(same(ea.full_torque, eb.full_torque));
  EXPECT_TRUE(same(ea.drag_torque, eb.drag_torque));
  EXPECT_TRUE(near(ea.idle_speed, eb.idle_speed));
  EXPECT_TRUE(near(ea.max_speed, eb.max_speed));
  EXPECT_EQ(ea.inertia, eb.inertia);
  EXPECT_EQ(ea.auxiliary_power, eb.auxiliary_power);
  ASSERT_EQ(a.params.gears.size(), b.params.gears.size());
  for (std::size_t g = 0; g < a.params.gears.size(); ++g) {
    EXPECT_EQ(a.params.gears[g].ratio, b.params.gears[g].ratio);
    EXPECT_EQ(a.params.gears[g].loss.constant, b.params.gears[g].loss.constant);
    EXPECT_TRUE(near(a.params.gears[g].loss.per_speed, b.params.gears[g].loss.per_speed));
    EXPECT_EQ(a.params.gears[g].loss.fraction, b.params.gears[g].loss.fraction);
  }
  EXPECT_EQ(a.params.axle_ratio, b.params.axle_ratio);
  EXPECT_EQ(a.params.axle_loss.constant, b.params.axle_loss.constant);
  EXPECT_EQ(a.params.axle_loss.fraction, b.params.axle_loss.fraction);
  EXPECT_TRUE(same(a.shift.polygon.torque, b.shift.polygon.torque));
  EXPECT_TRUE(same(a.shift.polygon.down_speed, b.shift.polygon.down_speed));
  EXPECT_TRUE(same(a.shift.polygon.up_speed, b.shift.polygon.up_speed));
  EXPECT_EQ(a.shift.min_time_between_shifts, b.shift.min_time_between_shifts);
  EXPECT_EQ(a.shift.traction_interruption, b.shift.traction_interruption);
  EXPECT_EQ(a.shift.downshift_after_upshift_delay, b.shift.downshift_after_upshift_delay);
  EXPECT_EQ(a.shift.upshift_after_downshift_delay, b.shift.upshift_after_downshift_delay);
  EXPECT_EQ(a.shift.upshift_min_acceleration, b.shift.upshift_min_acceleration);
  EXPECT_EQ(a.shift.torque_reserve, b.shift.torque_reserve);
  EXPECT_TRUE(near(a.shift.launch_speed, b.shift.launch_speed));
  EXPECT_TRUE(same(a.cruise.acceleration_speed, b.cruise.acceleration_speed));
  EXPECT_TRUE(same(a.cruise.acceleration_limit, b.cruise.acceleration_limit));
  EXPECT_TRUE(same(a.cruise.deceleration_speed, b.cruise.deceleration_speed));
  EXPECT_TRUE(same(a.cruise.deceleration_limit, b.cruise.deceleration_limit));
  EXPECT_TRUE(near(a.cruise.overspeed, b.cruise.overspeed));
  EXPECT_EQ(a.cruise.kp, b.cruise.kp);
  EXPECT_EQ(a.cruise.ki, b.cruise.ki);
  EXPECT_EQ(a.cruise.lookahead_deceleration, b.cruise.lookahead_deceleration);
}

TEST(Powertrain, DefaultIsTheVectoTruckSets) {
  const PlantTruck truck = ReadPlantTruck(kVectoTruck);
  EXPECT_FALSE(truck.default_powertrain);
  ExpectSamePowertrain(truck.powertrain, DefaultPowertrain());
}

TEST(Powertrain, TruckWithoutPowertrainGetsTheDefault) {
  const PlantTruck table61 = MakePlantTruck(DefaultTruck());
  EXPECT_TRUE(table61.default_powertrain);
  EXPECT_EQ(table61.truck.params.m, 35737.0);
  ExpectSamePowertrain(table61.powertrain, DefaultPowertrain());
  const PlantTruck file =
      ReadPlantTruck(fs::path(LONGHAUL_SOURCE_DIR) / "data/trucks/table61.json");
  EXPECT_TRUE(file.default_powertrain);
}

TEST(Powertrain, FormatReadsBackToTheSame) {
  const Powertrain original = DefaultPowertrain();
  const nlohmann::json object = nlohmann::json::parse(FormatPowertrain(original).dump());
  ExpectSamePowertrain(ParsePowertrain(object, "memory"), original);
}

// ---- Validation, located -----------------------------------------------------------------

constexpr const char* kFile = "plant.json";

// A small valid plant truck; each error test changes one part of it.
const std::string& kValid = testing::kSmallPlantTruck;

using testing::ReplaceOnce;

// 1-based line and column of the first `token` after `anchor` in `text` (ASCII text).
struct Where {
  std::size_t line = 0;
  std::size_t column = 0;
};
Where Find(const std::string& text, const std::string& anchor, const std::string& token) {
  const std::size_t at = text.find(token, text.find(anchor));
  Where where;
  where.line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + at, '\n'));
  const std::size_t line_start = text.rfind('\n', at);
  where.column = at - (line_start == std::string::npos ? 0 : line_start + 1) + 1;
  return where;
}

::testing::AssertionResult FailsAt(const std::string& text, const Where& where,
                                   const std::string& message) {
  return ThrowsInputError([&] { ParsePlantTruck(text, kFile); }, kFile, where.line, where.column,
                          message);
}

TEST(PowertrainErrors, TheValidExampleParses) {
  const PlantTruck truck = ParsePlantTruck(kValid, kFile);
  EXPECT_EQ(truck.powertrain.params.gear_count(), 4);
  EXPECT_DOUBLE_EQ(truck.powertrain.params.engine.idle_speed, 600 * kRpm);
  // Defaults where the file is silent: no losses, the VECTO strategy and cruise settings.
  EXPECT_EQ(truck.powertrain.params.axle_loss.fraction, 0.0);
  EXPECT_EQ(truck.powertrain.shift.traction_interruption, 1.0);
  EXPECT_EQ(truck.powertrain.cruise.kp, CruiseControl{}.kp);
}

TEST(PowertrainErrors, NonMonotonicFullLoadCurve) {
  const std::string text = ReplaceOnce(kValid, "[600, 1000, 1500, 2000]", "[600, 1000, 900, 2000]");
  EXPECT_TRUE(FailsAt(text, Find(text, "speed_rpm", "900"),
                      "powertrain.engine.full_load.speed_rpm[2] = 900 is not above the previous "
                      "value 1000"));
  EXPECT_TRUE(FailsAt(text, Find(text, "speed_rpm", "900"), "sort the full-load curve"));
}

TEST(PowertrainErrors, MissingGearRatios) {
  const std::string text = ReplaceOnce(kValid, R"({"ratios": [12.0, 6.0, 3.0, 1.0]})", "{}");
  EXPECT_TRUE(FailsAt(text, Find(text, "", "\"gearbox\""),
                      "powertrain.gearbox has no 'ratios' (the gear ratios from 1st to top gear"));
}

TEST(PowertrainErrors, GearRatiosMustFallFromFirstToTop) {
  const std::string text = ReplaceOnce(kValid, "[12.0, 6.0, 3.0, 1.0]", "[12.0, 6.0, 6.5, 1.0]");
  EXPECT_TRUE(FailsAt(text, Find(text, "ratios", "6.5"),
                      "powertrain.gearbox.ratios[2] = 6.5 is not below gear 2's ratio 6"));
  const std::string empty = ReplaceOnce(kValid, "[12.0, 6.0, 3.0, 1.0]", "[]");
  EXPECT_TRUE(FailsAt(empty, Find(empty, "", "\"ratios\""), "has 0 value(s)"));
  const std::string text_type = ReplaceOnce(kValid, "[12.0, 6.0, 3.0, 1.0]", "\"12\"");
  EXPECT_TRUE(FailsAt(text_type, Find(text_type, "", "\"ratios\""),
                      "powertrain.gearbox.ratios must be an array of numbers"));
}

TEST(PowertrainErrors, UnknownKeyIsNamedWhereItIs) {
  const std::string text = ReplaceOnce(kValid, "\"idle_speed_rpm\": 600", "\"idle_rpm\": 600");
  EXPECT_TRUE(FailsAt(text, Find(text, "", "\"idle_rpm\""),
                      "unknown key 'idle_rpm' in powertrain.engine (allowed: idle_speed_rpm"));
}

TEST(PowertrainErrors, DragTorqueMustNotBePositiveAndFullLoadMustBe) {
  const std::string drag =
      ReplaceOnce(kValid, "[-100, -150, -200, -250]", "[-100, 20, -200, -250]");
  EXPECT_TRUE(FailsAt(drag, Find(drag, "drag_torque", "20"),
                      "powertrain.engine.full_load.drag_torque[1] = 20 must not be positive"));
  const std::string full =
      ReplaceOnce(kValid, "[1000, 2000, 2000, 1500]", "[1000, -5, 2000, 1500]");
  EXPECT_TRUE(FailsAt(full, Find(full, "\"torque\"", "-5"),
                      "powertrain.engine.full_load.torque[1] = -5 must be positive"));
  const std::string short_curve =
      ReplaceOnce(kValid, "[1000, 2000, 2000, 1500]", "[1000, 2000, 2000]");
  EXPECT_TRUE(FailsAt(short_curve, Find(short_curve, "full_load", "\"torque\""),
                      "has 3 values but powertrain.engine.full_load.speed_rpm has 4"));
}

TEST(PowertrainErrors, ShiftPolygonUpMustBeAboveDown) {
  const std::string text =
      ReplaceOnce(kValid, "\"up_rpm\": [1400, 1800]", "\"up_rpm\": [650, 1800]");
  EXPECT_TRUE(FailsAt(text, Find(text, "up_rpm", "650"),
                      "powertrain.shift.polygon.up_rpm[0] = 650 rpm is not above the down-shift "
                      "speed 700 rpm"));
}

TEST(PowertrainErrors, IdleBelowTheCurveAndMaxBeyondIt) {
  const std::string idle =
      ReplaceOnce(kValid, "\"idle_speed_rpm\": 600", "\"idle_speed_rpm\": 500");
  EXPECT_TRUE(FailsAt(idle, Find(idle, "", "\"idle_speed_rpm\""),
                      "is below the full-load curve, which starts at 600 rpm"));
  const std::string max = ReplaceOnce(kValid, "\"idle_speed_rpm\": 600",
                                      "\"idle_speed_rpm\": 600, \"max_speed_rpm\": 2500");
  EXPECT_TRUE(FailsAt(max, Find(max, "", "\"max_speed_rpm\""),
                      "is beyond the full-load curve, which ends at 2000 rpm"));
}

TEST(PowertrainErrors, MissingPartsSayHowToGetTheDefault) {
  const std::string text = ReplaceOnce(kValid, R"("axle": {"ratio": 3.0},)", "");
  EXPECT_TRUE(FailsAt(text, Find(text, "", "\"powertrain\""),
                      "powertrain has no 'axle' (the final drive; leave 'powertrain' out to use "
                      "the default VECTO 40 t powertrain)"));
}

TEST(PowertrainErrors, LossesOnePerGearAndInRange) {
  const std::string count =
      ReplaceOnce(kValid, R"("ratios": [12.0, 6.0, 3.0, 1.0]})",
                  R"("ratios": [12.0, 6.0, 3.0, 1.0], "losses": [{"fraction": 0.02}]})");
  EXPECT_TRUE(
      FailsAt(count, Find(count, "", "\"losses\""),
              "powertrain.gearbox.losses has 1 values but powertrain.gearbox.ratios has 4"));
  const std::string range = ReplaceOnce(kValid, R"("axle": {"ratio": 3.0})",
                                        R"("axle": {"ratio": 3.0, "loss": {"fraction": 1.5}})");
  EXPECT_TRUE(FailsAt(range, Find(range, "", "\"fraction\""),
                      "powertrain.axle.loss.fraction = 1.5 must be in [0, 1)"));
}

TEST(PowertrainErrors, ZeroMassIsTheTruckFilesError) {
  const std::string text = ReplaceOnce(kValid, "\"m\": 30000", "\"m\": 0");
  EXPECT_TRUE(FailsAt(text, Find(text, "", "\"m\""), "'m' = 0 must be positive (the mass in kg)"));
}

TEST(PowertrainErrors, WrongTypes) {
  const std::string flag =
      ReplaceOnce(kValid, R"("shift": {"polygon")", R"("shift": {"skip_gears": 1, "polygon")");
  EXPECT_TRUE(FailsAt(flag, Find(flag, "", "\"skip_gears\""),
                      "powertrain.shift.skip_gears must be true or false, not number (1)"));
  const std::string engine = "{\"powertrain\": {\n  \"engine\": [7]}}";
  EXPECT_TRUE(FailsAt(engine, Where{2, 3}, "powertrain.engine must be a JSON object"));
}

}  // namespace
}  // namespace longhaul
