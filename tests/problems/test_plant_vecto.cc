// Validation of the reference plant against VECTO, an independent simulator: the generic VECTO
// 40 t truck (data/trucks/vecto-40t-reference.json, reference loading) on VECTO 3.0.1's Long
// Haul cycle (Long_Haul.vdri, 1 m resolution), noise off, compared with VECTO's own output for
// the same truck and cycle (reference_results/*Reference Loading.vmod, second by second, and
// the .vsum line of that run), read here with an independent CSV reader. The bounds:
//   mean |v − v_VECTO| on distance ≤ 2 km/h, trip time within 2 %, positive wheel energy within
//   5 %, rolling and air energy within 5 % each (the .vsum's Eroll, Eair), the top gear's share
//   of the moving time within 10 percentage points.
// The same drive must also pass the physics checks (energy balance within 0.5 %, gears inside
// their engine-speed windows), and run in well under a second in Release.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/road.h"
#include "problems/plant.h"
#include "problems/vecto_comparison.h"
#include "tests/support/plant_checks.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
const fs::path kVecto = fs::path(LONGHAUL_VECTO_DIR);
const fs::path kResults = kVecto / "v3.0.1/reference_results";
const fs::path kVectoTruck = fs::path(LONGHAUL_SOURCE_DIR) / "data/trucks/vecto-40t-reference.json";

#define SKIP_WITHOUT_VECTO()                                                               \
  if (!fs::exists(kResults)) {                                                             \
    GTEST_SKIP() << "VECTO data not found at " << kVecto                                   \
                 << " (../shared/data/vecto beside the project); skipping the validation"; \
  }

// A VECTO CSV file as columns by header name; a field that is not a number ("-") reads as 0.
struct Table {
  std::vector<std::string> names;
  std::map<std::string, std::vector<std::string>> text;
  std::vector<double> Numbers(const std::string& name) const {
    std::vector<double> out;
    for (const std::string& field : text.at(name))
      out.push_back(std::strtod(field.c_str(), nullptr));
    return out;
  }
};
Table ReadTable(const fs::path& path) {
  std::string content = ReadWholeFile(path);
  if (content.rfind("\xEF\xBB\xBF", 0) == 0) content.erase(0, 3);
  std::istringstream in(content);
  std::string line;
  std::getline(in, line);
  Table table;
  std::stringstream header(line);
  std::string name;
  while (std::getline(header, name, ',')) {
    if (!name.empty() && name.back() == '\r') name.pop_back();
    table.names.push_back(name);
  }
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::stringstream fields(line);
    std::string field;
    for (std::size_t c = 0; c < table.names.size(); ++c) {
      if (!std::getline(fields, field, ',')) field.clear();
      table.text[table.names[c]].push_back(field);
    }
  }
  return table;
}

// Linear interpolation of y(x) at `at` on strictly increasing x.
double Interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  const auto hi = std::upper_bound(x.begin(), x.end(), at);
  if (hi == x.begin()) return y.front();
  if (hi == x.end()) return y.back();
  const std::size_t i = static_cast<std::size_t>(hi - x.begin());
  return y[i - 1] + (at - x[i - 1]) / (x[i] - x[i - 1]) * (y[i] - y[i - 1]);
}

// Speed against distance with the standing rows dropped (distance must increase).
void SpeedOnDistance(const std::vector<double>& s, const std::vector<double>& v,
                     std::vector<double>* x, std::vector<double>* y) {
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (!x->empty() && !(s[k] > x->back())) continue;
    x->push_back(s[k]);
    y->push_back(v[k]);
  }
}

struct Drive {
  PlantResult result;
  Road road;
  double seconds = 0;  // wall time of SimulatePlant
};

const Drive& VectoDrive() {
  static const Drive drive = [] {
    Drive d;
    d.road = ReadRoad(kVecto / "v3.0.1/MissionCycles/Long_Haul.vdri");
    const PlantTruck truck = ReadPlantTruck(kVectoTruck);
    PlantOptions options;
    options.add_noise = false;
    const auto start = std::chrono::steady_clock::now();
    d.result = SimulatePlant(d.road, truck, options);
    d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return d;
  }();
  return drive;
}

TEST(VectoValidation, LongHaulReferenceLoadingAgreesWithVectosTrace) {
  SKIP_WITHOUT_VECTO();
  const Drive& drive = VectoDrive();
  const MeasurementLog& log = drive.result.log;
  const PlantSummary& summary = drive.result.summary;
  const Table trace = ReadTable(kResults / "40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod");
  const Table sums = ReadTable(kResults / "40t_Long_Haul_Truck.vsum");
  std::size_t row = sums.text.at("Cycle [-]").size();
  for (std::size_t k = 0; k < sums.text.at("Cycle [-]").size(); ++k) {
    if (sums.text.at("Cycle [-]")[k] == "Long_Haul.vdri" &&
        sums.Numbers("Loading [kg]")[k] == 19300.0) {
      row = k;
    }
  }
  ASSERT_LT(row, sums.text.at("Cycle [-]").size()) << "no reference-loading Long Haul line";
  const double kWh = 3.6e6;

  // Speed on distance, every 10 m over the common length.
  std::vector<double> ours_s, ours_v, vecto_s, vecto_v;
  SpeedOnDistance(log.Column("s_true"), log.Column("v_true"), &ours_s, &ours_v);
  std::vector<double> trace_v = trace.Numbers("v_act [km/h]");
  for (double& v : trace_v) v /= 3.6;
  SpeedOnDistance(trace.Numbers("dist [m]"), trace_v, &vecto_s, &vecto_v);
  const double length = std::min(ours_s.back(), vecto_s.back());
  double sum = 0.0;
  int points = 0;
  for (double x = 0.0; x <= length; x += 10.0, ++points) {
    sum += std::abs(Interpolate(ours_s, ours_v, x) - Interpolate(vecto_s, vecto_v, x));
  }
  const double mean_speed_difference = 3.6 * sum / points;  // [km/h]

  const double vecto_time = sums.Numbers("time [s]")[row];
  const double time_difference = summary.duration / vecto_time - 1.0;

  const testing::LogEnergies ours =
      testing::EnergiesFromLog(log, drive.road, ReadPlantTruck(kVectoTruck).truck.params);
  double vecto_positive = 0.0;  // Σ max(Pwheel, 0) · 1 s
  for (double p : trace.Numbers("Pwheel [kW]")) vecto_positive += std::max(p, 0.0) * 1000.0;
  const double vecto_roll = -sums.Numbers("Eroll [kWh]")[row] * kWh;
  const double vecto_air = -sums.Numbers("Eair [kWh]")[row] * kWh;
  const double positive_difference = ours.wheel_positive / vecto_positive - 1.0;
  const double roll_difference = ours.roll / vecto_roll - 1.0;
  const double air_difference = ours.air / vecto_air - 1.0;

  // Top gear's share of the moving time.
  int vecto_moving = 0;
  int vecto_top = 0;
  const std::vector<double> gears = trace.Numbers("Gear [-]");
  for (std::size_t k = 0; k < trace_v.size(); ++k) {
    if (trace_v[k] > 0.0) {
      ++vecto_moving;
      if (gears[k] == 12.0) ++vecto_top;
    }
  }
  const double vecto_top_share = static_cast<double>(vecto_top) / vecto_moving;
  const double top_share = summary.gear_time.back() / summary.moving_time;

  char report[600];
  std::snprintf(report, sizeof report,
                "VECTO comparison: mean |dv| = %.3f km/h; trip %.1f s vs %.1f s (%+.2f %%); "
                "positive wheel energy %.2f vs %.2f kWh (%+.2f %%); Eroll %.2f vs %.2f kWh "
                "(%+.2f %%); Eair %.2f vs %.2f kWh (%+.2f %%); top gear %.1f %% vs %.1f %% of "
                "the moving time; energy balance residual %+.4f %%; simulated in %.3f s",
                mean_speed_difference, summary.duration, vecto_time, 100 * time_difference,
                ours.wheel_positive / kWh, vecto_positive / kWh, 100 * positive_difference,
                ours.roll / kWh, vecto_roll / kWh, 100 * roll_difference, ours.air / kWh,
                vecto_air / kWh, 100 * air_difference, 100 * top_share, 100 * vecto_top_share,
                100 * ours.relative_residual, drive.seconds);
  std::printf("%s\n", report);
  ::testing::Test::RecordProperty("vecto_comparison", report);

  // Issue 5's acceptance figures, kept as its specification (measured when it closed: 0.40 km/h,
  // −0.24 %, −0.21 %, +0.01 %, +0.06 %, 0.8 points): a comparison of two models, far from rounding.
  EXPECT_LE(mean_speed_difference, 2.0);
  EXPECT_LE(std::abs(time_difference), 0.02);
  EXPECT_LE(std::abs(positive_difference), 0.05);
  EXPECT_LE(std::abs(roll_difference), 0.05);
  EXPECT_LE(std::abs(air_difference), 0.05);
  EXPECT_LE(std::abs(top_share - vecto_top_share), 0.10);
  // The cycle's six stops (start, four on the way, end) are made.
  EXPECT_EQ(summary.stops, 6);
}

TEST(VectoValidation, TheDrivePassesThePhysicsChecks) {
  SKIP_WITHOUT_VECTO();
  const Drive& drive = VectoDrive();
  const testing::LogEnergies e = testing::EnergiesFromLog(drive.result.log, drive.road,
                                                          ReadPlantTruck(kVectoTruck).truck.params);
  EXPECT_LT(std::abs(e.relative_residual), 0.005);
  const testing::WindowCheck c =
      testing::CheckEngineSpeedWindow(drive.result.log, testing::ReadDrivelineFigures(kVectoTruck));
  EXPECT_EQ(c.outside, 0) << c.lowest_rpm << " .. " << c.highest_rpm;
  EXPECT_LT(c.worst_kinematic, 1e-12);
  EXPECT_GT(c.closed_rows, 45000);
}

// 108 km at 0.1 s (53 000 log steps, 4 RK4 substeps each) takes about 0.1 s in Release; the
// bound only catches a pathology (a stuck loop, a quadratic search), with room for a slow or
// shared machine and for Debug builds.
TEST(VectoValidation, AFullCycleRunsInSeconds) {
  SKIP_WITHOUT_VECTO();
  const Drive& drive = VectoDrive();
  ::testing::Test::RecordProperty("full_cycle_seconds", std::to_string(drive.seconds));
  EXPECT_LT(drive.seconds, 30.0);
  EXPECT_GT(drive.result.log.rows(), 50000u);
}

// The other Long Haul cycles load and drive to their end: VECTO 3.0.1's compressed cycle and
// VECTO 3.3.9's.
TEST(VectoValidation, OtherLongHaulCyclesDriveToTheirEnd) {
  SKIP_WITHOUT_VECTO();
  const PlantTruck truck = ReadPlantTruck(kVectoTruck);
  PlantOptions options;
  options.add_noise = false;
  const std::vector<fs::path> cycles = {kVecto / "v3.0.1/MissionCycles/LongHaul.vdri",
                                        kVecto / "v3.3.9/LongHaul.vdri"};
  for (const fs::path& cycle : cycles) {
    const Road road = ReadRoad(cycle);
    const PlantResult result = SimulatePlant(road, truck, options);
    // It ends standing at the cycle's final stop, within the stop tolerance of 3 m.
    EXPECT_NEAR(result.log.Column("s_true").back(), road.s.back(), 3.0) << cycle;
    EXPECT_EQ(result.log.Column("v_true").back(), 0.0) << cycle;
    // At an average between 60 and 90 km/h.
    const double average = 3.6 * road.length() / result.summary.duration;
    EXPECT_GT(average, 60.0) << cycle;
    EXPECT_LT(average, 90.0) << cycle;
  }
}

// The library's comparison (problems/vecto_comparison.h, used by the demo report) gives the figures
// computed above: the same speed difference (the same rule, to rounding), energies from the
// plant's own sums within the energy-balance bound of those from the log, the same shares.
TEST(VectoValidation, TheLibrarysComparisonGivesTheseFigures) {
  SKIP_WITHOUT_VECTO();
  const Drive& drive = VectoDrive();
  const VectoTrace trace =
      ReadVectoTrace(kResults / "40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod");
  const VectoSums sums =
      ReadVectoSums(kResults / "40t_Long_Haul_Truck.vsum", "Long_Haul.vdri", 19300);
  EXPECT_EQ(sums.time, 5283.0);
  const VectoComparison c = CompareWithVecto(drive.result, 12, trace, sums);
  const testing::LogEnergies ours = testing::EnergiesFromLog(
      drive.result.log, drive.road, ReadPlantTruck(kVectoTruck).truck.params);
  EXPECT_NEAR(c.roll, ours.roll, 0.005 * ours.wheel_positive);
  EXPECT_NEAR(c.air, ours.air, 0.005 * ours.wheel_positive);
  EXPECT_NEAR(c.wheel_positive, ours.wheel_positive, 0.005 * ours.wheel_positive);
  EXPECT_NEAR(c.vecto_roll / 3.6e6, 58.9778, 1e-4);  // the .vsum's Eroll, printed to 1e-4
  EXPECT_NEAR(c.vecto_air / 3.6e6, 67.1948, 1e-4);
  EXPECT_LT(c.mean_speed_difference * 3.6, 2.0);
  EXPECT_NEAR(c.vecto_top_gear_share, 4068.0 / 5041.0, 1e-12);  // rows counted from the .vmod
  EXPECT_EQ(c.duration, drive.result.summary.duration);
  EXPECT_THROW(ReadVectoSums(kResults / "40t_Long_Haul_Truck.vsum", "Long_Haul.vdri", 1.0),
               InputError);
}

}  // namespace
}  // namespace longhaul
