// The reference plant (problems/plant.h) on the default road and on small constructed roads:
// the energy balance closes, gears stay in their engine-speed windows, the truck cruises at the
// set speed with the steady-state torque of (2.4), each shift interrupts the traction for the
// set time, the engine never exceeds its full load, descents stay under the overspeed limit,
// lower limits are met, stops are made, the starting gear is VECTO's, bad input is reported,
// the noise has the Table 6.3 deviations, and the same seed gives the same log.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "formats/errors.h"
#include "formats/measurement_log.h"
#include "models/powertrain.h"
#include "models/truck.h"
#include "problems/default_road.h"
#include "problems/plant.h"
#include "tests/support/plant_checks.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;
using testing::CheckEngineSpeedWindow;
using testing::DrivelineFigures;
using testing::EnergiesFromLog;
using testing::LogEnergies;
using testing::ReadDrivelineFigures;

constexpr double kKmh = 1.0 / 3.6;
const fs::path kVectoTruck = fs::path(LONGHAUL_SOURCE_DIR) / "data/trucks/vecto-40t-reference.json";

// The bound on the energy balance: the residual within 0.5 % of the positive wheel
// energy. The plant's RK4 substeps are far more accurate; what remains is the trapezoid rule
// of the check itself on 0.1 s samples.
constexpr double kEnergyBalanceBound = 0.005;

struct Stretch {
  double length;     // [m]
  double limit_kmh;  // [km/h]
  double grade;      // [%]
  double stop = 0;   // stop time [s] at the stretch's start
};

// A road of straight stretches, a point every 50 m; altitude integrated from the grades.
Road MakeRoad(const std::vector<Stretch>& stretches) {
  Road road;
  road.source = "test road";
  double s = 0.0;
  double alt = 100.0;
  for (const Stretch& stretch : stretches) {
    const int points = std::max(1, static_cast<int>(std::lround(stretch.length / 50.0)));
    for (int k = 0; k < points; ++k) {
      road.s.push_back(s);
      road.vlim.push_back(k == 0 && stretch.stop > 0 ? 0.0 : stretch.limit_kmh * kKmh);
      road.alt.push_back(alt);
      road.stop.push_back(k == 0 ? stretch.stop : 0.0);
      const double ds = stretch.length / points;
      s += ds;
      alt += ds * stretch.grade / 100.0;
    }
  }
  road.s.push_back(s);
  road.vlim.push_back(stretches.back().limit_kmh * kKmh);
  road.alt.push_back(alt);
  road.stop.push_back(0.0);
  return road;
}

PlantOptions Quiet() {
  PlantOptions options;
  options.add_noise = false;
  return options;
}

// The default truck (Table 6.1 with the default powertrain) on the default road, once.
const PlantResult& DefaultDrive() {
  static const PlantResult result = [] {
    PlantOptions options = Quiet();
    return SimulatePlant(DefaultRoad(), MakePlantTruck(DefaultTruck()), options);
  }();
  return result;
}

TEST(PlantOptions, DefaultsAreValidAndBadValuesAreNamed) {
  std::string why;
  EXPECT_TRUE(PlantOptions{}.IsValid(&why)) << why;
  PlantOptions options;
  options.dt = 2.0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("dt"), std::string::npos) << why;
  EXPECT_THROW(SimulatePlant(DefaultRoad(), MakePlantTruck(DefaultTruck()), options), OptionError);
  options = PlantOptions{};
  options.substeps = 0;
  EXPECT_FALSE(options.IsValid(&why));
}

TEST(Plant, LogHasTheInterfaceColumnsAndAUniformStep) {
  const MeasurementLog& log = DefaultDrive().log;
  EXPECT_EQ(log.names(), kPlantColumns);
  for (const std::string& name : kDriverIdentificationColumns) EXPECT_TRUE(log.Has(name)) << name;
  for (const char* name :
       {"s_true", "v_true", "tau_true", "theta_true", "p_true", "gear", "engine_speed"}) {
    EXPECT_TRUE(log.Has(name)) << name;
  }
  // The log reads back through the ordinary reader with the driver-identification columns
  // (uniform step, finite values, sane ranges).
  const MeasurementLog back = ParseLog(FormatLog(log), "plant log", kDriverIdentificationColumns);
  EXPECT_EQ(back.rows(), log.rows());
  EXPECT_DOUBLE_EQ(back.dt(), 0.1);
  // The drive covers the road.
  EXPECT_GE(log.Column("s_true").back(), kDefaultRoadLength);
}

TEST(Plant, EnergyBalanceClosesOnTheDefaultRoad) {
  const PlantResult& result = DefaultDrive();
  const models::TruckParams p = DefaultTruck().params;
  const LogEnergies e = EnergiesFromLog(result.log, DefaultRoad(), p);
  EXPECT_LT(std::abs(e.relative_residual), kEnergyBalanceBound)
      << "drive " << e.drive << " brake " << e.brake << " roll " << e.roll << " air " << e.air
      << " grade " << e.grade << " kinetic " << e.kinetic << " residual " << e.residual;
  ::testing::Test::RecordProperty("energy_residual_percent",
                                  std::to_string(100 * e.relative_residual));
  // The plant's own sums (on its substeps) agree with these (on the log) to the same bound.
  const PlantEnergies& own = result.summary.energy;
  EXPECT_NEAR(own.roll, e.roll, kEnergyBalanceBound * e.wheel_positive);
  EXPECT_NEAR(own.air, e.air, kEnergyBalanceBound * e.wheel_positive);
  EXPECT_NEAR(own.grade, e.grade, kEnergyBalanceBound * e.wheel_positive);
  EXPECT_NEAR(own.wheel_positive, e.wheel_positive, kEnergyBalanceBound * e.wheel_positive);
  EXPECT_NEAR(own.brake, e.brake, kEnergyBalanceBound * e.wheel_positive);
  EXPECT_LT(std::abs(own.residual), kEnergyBalanceBound * own.wheel_positive);
  // Every sink is there: the road climbs, the truck brakes somewhere (descents, lower limits).
  EXPECT_GT(e.grade, 0.0);
  EXPECT_GT(e.brake, 0.0);
}

TEST(Plant, GearsStayInTheirEngineSpeedWindows) {
  const PlantResult& result = DefaultDrive();
  const DrivelineFigures d = ReadDrivelineFigures(kVectoTruck);  // the default powertrain's
  DrivelineFigures table61 = d;
  table61.r_wheel = DefaultTruck().params.r_wheel;
  const testing::WindowCheck c = CheckEngineSpeedWindow(result.log, table61);
  EXPECT_GT(c.engaged_rows, 20000);
  EXPECT_EQ(c.outside, 0) << c.lowest_rpm << " .. " << c.highest_rpm << " rpm";
  // Closed clutch: the engine speed is the kinematic one (P3) to rounding.
  EXPECT_LT(c.worst_kinematic, 1e-12);
  EXPECT_GE(c.lowest_rpm, d.idle_rpm * (1 - 1e-9));
  EXPECT_LE(c.highest_rpm, d.max_rpm * (1 + 1e-9));
}

TEST(Plant, EngineTorqueStaysBetweenDragAndFullLoad) {
  const PlantResult& result = DefaultDrive();
  const models::EngineParams e = DefaultPowertrain().params.engine;
  const std::vector<double>& gear = result.log.Column("gear");
  const std::vector<double>& speed = result.log.Column("engine_speed");
  const std::vector<double>& torque = result.log.Column("engine_torque");
  int at_full_load = 0;
  for (std::size_t k = 0; k < gear.size(); ++k) {
    if (gear[k] <= 0) continue;
    const double full = models::FullLoadTorque(e, speed[k]);
    // 1e-9 Nm relative: the clamp is exact up to the rounding of T_c + T_aux.
    EXPECT_LE(torque[k], full * (1 + 1e-9)) << k;
    EXPECT_GE(torque[k], models::DragTorque(e, speed[k]) - 1e-9 * full) << k;
    if (torque[k] > full * (1 - 1e-9)) ++at_full_load;
  }
  // The default road's hills and its start from rest need full load.
  EXPECT_GT(at_full_load, 100);
}

// Each shift: gear 0 for the traction interruption (1 s = 10 rows at dt = 0.1 s) between two
// engaged gears, with no driveline torque at the wheels.
TEST(Plant, EveryShiftInterruptsTheTractionForTheSetTime) {
  const MeasurementLog& log = DefaultDrive().log;
  const std::vector<double>& gear = log.Column("gear");
  const std::vector<double>& drive = log.Column("tau_drive_true");
  const std::vector<double>& v = log.Column("v_true");
  int shifts = 0;
  std::size_t k = 1;
  while (k < gear.size()) {
    if (gear[k] == 0 && gear[k - 1] > 0 && v[k] > 0) {
      std::size_t end = k;
      while (end < gear.size() && gear[end] == 0) {
        EXPECT_EQ(drive[end], 0.0) << end;
        ++end;
      }
      if (end < gear.size()) {
        EXPECT_EQ(end - k, 10u) << "shift at row " << k;
        EXPECT_NE(gear[end], gear[k - 1]) << "shift at row " << k;
        ++shifts;
      }
      k = end;
    } else {
      ++k;
    }
  }
  EXPECT_GE(shifts, 10);
  EXPECT_LE(shifts, DefaultDrive().summary.shifts);
}

// On a flat road at a constant limit the truck settles at the set speed with the steady-state
// torque of (2.4), τ = r (F_r + F_a), written out here from (2.1) with the Table 6.1 values.
TEST(Plant, CruisesAtTheSetSpeedWithTheSteadyStateTorque) {
  const Road road = MakeRoad({{6000, 80, 0.0}});
  PlantOptions options = Quiet();
  options.initial_speed = 80 * kKmh;
  const PlantResult result = SimulatePlant(road, MakePlantTruck(DefaultTruck()), options);
  const MeasurementLog& log = result.log;
  const double v_set = 80 * kKmh;
  const double m = 35737.0, r = 0.49, CdAf = 0.53 * 9.0, C_roll = 4.8e-3, rho = 1.18, g = 9.82,
               W = 5.0;
  const double steady = r * (C_roll * m * g + 0.5 * CdAf * rho * (v_set - W) * (v_set - W));
  const std::vector<double>& t = log.Column("t");
  for (std::size_t k = 0; k < log.rows(); ++k) {
    if (t[k] < 60.0) continue;  // settled: the PI's time constants are a few seconds
    // 1 mm/s and 2 Nm: the PI has no steady error on a constant load; what is left is the
    // decay of the initial transient.
    EXPECT_NEAR(log.Column("v_true")[k], v_set, 1e-3) << t[k];
    EXPECT_NEAR(log.Column("tau_true")[k], steady, 2.0) << t[k];
    EXPECT_EQ(log.Column("gear")[k], 12.0) << t[k];
    EXPECT_EQ(log.Column("vref")[k], v_set);
  }
  EXPECT_EQ(result.summary.shifts, 0);
}

// A long 5 % climb: full load, speed lost, downshifts; the torque at the wheels steps with the
// gear (the saturation levels of Fig. 4.1).
TEST(Plant, ClimbsAtFullLoadAndShiftsDown) {
  const Road road = MakeRoad({{1000, 80, 0.0}, {4000, 80, 5.0}, {500, 80, 0.0}});
  PlantOptions options = Quiet();
  options.initial_speed = 80 * kKmh;
  const PlantResult result = SimulatePlant(road, MakePlantTruck(DefaultTruck()), options);
  const MeasurementLog& log = result.log;
  const std::vector<double>& s = log.Column("s_true");
  const std::vector<double>& gear = log.Column("gear");
  double lowest = 1e9;
  int lowest_gear = 12;
  for (std::size_t k = 0; k < log.rows(); ++k) {
    if (s[k] < 1000 || s[k] > 5000) continue;
    lowest = std::min(lowest, log.Column("v_true")[k]);
    if (gear[k] > 0) lowest_gear = std::min(lowest_gear, static_cast<int>(gear[k]));
  }
  EXPECT_LT(lowest, 70 * kKmh);  // 36 t on 5 % needs 180 kW at 35 km/h: the speed drops
  EXPECT_GT(lowest, 20 * kKmh);  // but not to a crawl with 325 kW
  EXPECT_LT(lowest_gear, 11);
  EXPECT_GE(result.summary.shifts, 2);
}

// A 4 % descent: the speed may exceed the set speed by the overspeed (5 km/h) but not more; the
// brakes hold it there.
TEST(Plant, DescentsStayUnderTheOverspeedLimit) {
  const Road road = MakeRoad({{500, 80, 0.0}, {5000, 80, -4.0}, {500, 80, 0.0}});
  PlantOptions options = Quiet();
  options.initial_speed = 80 * kKmh;
  const PlantResult result = SimulatePlant(road, MakePlantTruck(DefaultTruck()), options);
  const MeasurementLog& log = result.log;
  double highest = 0.0;
  double brake = 0.0;
  for (std::size_t k = 0; k < log.rows(); ++k) {
    highest = std::max(highest, log.Column("v_true")[k]);
    brake = std::max(brake, log.Column("tau_brake_true")[k]);
  }
  // 0.05 m/s: the brake controller's first-order approach overshoots by a few cm/s at most.
  EXPECT_LT(highest, (80 + 5) * kKmh + 0.05);
  EXPECT_GT(highest, (80 + 4) * kKmh);  // the overspeed is used
  EXPECT_GT(brake, 0.0);
  EXPECT_GT(result.summary.energy.brake, 0.0);
}

// A lower limit ahead is met at its start, braking no harder than the deceleration table
// (1 m/s² below 50 km/h, 0.5 m/s² above 60 km/h, as VECTO's Truck.vacc).
TEST(Plant, LowerLimitsAreMetWhereTheyStart) {
  const Road road = MakeRoad({{3000, 80, 0.0}, {1000, 50, 0.0}, {500, 80, 0.0}});
  PlantOptions options = Quiet();
  options.initial_speed = 80 * kKmh;
  const PlantResult result = SimulatePlant(road, MakePlantTruck(DefaultTruck()), options);
  const MeasurementLog& log = result.log;
  const std::vector<double>& s = log.Column("s_true");
  const std::vector<double>& v = log.Column("v_true");
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    // 0.05 m/s: the brake controller's tracking error of the braking curve.
    if (s[k] >= 3000 && s[k] < 4000) {
      EXPECT_LE(v[k], 50 * kKmh + 0.05) << s[k];
    }
    const double deceleration = -(v[k + 1] - v[k]) / 0.1;
    // 10 %: the controller's correction on top of the curve's own deceleration.
    EXPECT_LE(deceleration, 1.1) << s[k];
  }
}

// A 30 s stop at 2 km: the truck stands within 3 m before the stop point for the stop time,
// then drives on to the end.
TEST(Plant, StopsWhereTheRoadStops) {
  const Road road = MakeRoad({{2000, 80, 0.0}, {2000, 80, 0.0, 30.0}});
  PlantOptions options = Quiet();
  options.initial_speed = 80 * kKmh;
  const PlantResult result = SimulatePlant(road, MakePlantTruck(DefaultTruck()), options);
  const MeasurementLog& log = result.log;
  const std::vector<double>& s = log.Column("s_true");
  const std::vector<double>& v = log.Column("v_true");
  int standing = 0;  // at rest with the set speed 0: standing at the stop
  int other = 0;     // at rest otherwise: the row of the arrival or of the departure
  for (std::size_t k = 0; k < log.rows(); ++k) {
    if (v[k] != 0.0) continue;
    EXPECT_GE(s[k], 2000.0 - 3.0);
    EXPECT_LE(s[k], 2000.0);
    (log.Column("vref")[k] == 0.0 ? standing : other)++;
  }
  EXPECT_GE(standing, 300);  // 30 s at 0.1 s
  EXPECT_LE(standing, 301);
  EXPECT_LE(other, 2);
  EXPECT_EQ(result.summary.stops, 1);
  EXPECT_GE(s.back(), 4000.0);
}

// From rest on a 2.95 % grade the VECTO truck starts in gear 4, as in VECTO's own trace of the
// Long Haul cycle (its first moving row: gear 4 at 2.95 %), accelerating at no more than the
// table's 1 m/s².
TEST(Plant, StartsInVectosGearAndWithinTheAccelerationLimit) {
  const Road road = MakeRoad({{600, 60, 2.95017}});
  const PlantResult result = SimulatePlant(road, ReadPlantTruck(kVectoTruck), Quiet());
  const MeasurementLog& log = result.log;
  const std::vector<double>& gear = log.Column("gear");
  const std::vector<double>& v = log.Column("v_true");
  std::size_t first = 0;
  while (first < log.rows() && gear[first] == 0) ++first;
  ASSERT_LT(first, log.rows());
  EXPECT_EQ(gear[first], 4.0);
  EXPECT_EQ(log.Column("clutch_slip")[first], 1.0);
  for (std::size_t k = 0; k + 1 < log.rows(); ++k) {
    // 5 %: the PI's tracking of the limit through the held torque of one step.
    EXPECT_LE((v[k + 1] - v[k]) / 0.1, 1.0 * 1.05) << k;
  }
}

TEST(PlantErrors, GradientTooSteepIsReportedWithItsPosition) {
  const Road road = MakeRoad({{1000, 80, 0.0}, {100, 80, 60.0}, {500, 80, 0.0}});
  try {
    SimulatePlant(road, MakePlantTruck(DefaultTruck()), Quiet());
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), "test road");
    const std::string message = error.message();
    EXPECT_NE(message.find("cannot climb the 60 % gradient at s = 1000 to 1050 m"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("lowest gear gives at most"), std::string::npos) << message;
  }
}

TEST(PlantErrors, ARoadThatTakesTooLongIsReportedNotLoopedOn) {
  const Road road = MakeRoad({{10000, 80, 0.0}});
  PlantOptions options = Quiet();
  options.max_time = 60.0;
  try {
    SimulatePlant(road, MakePlantTruck(DefaultTruck()), options);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(error.message().find("did not reach the end of the road within 60 s"),
              std::string::npos)
        << error.message();
    EXPECT_NE(error.message().find("it is at s = "), std::string::npos) << error.message();
  }
}

// Sample deviation of measured − true, written out here.
double Deviation(const MeasurementLog& log, const std::string& name) {
  const std::vector<double>& measured = log.Column(name);
  const std::vector<double>& truth = log.Column(name + "_true");
  const double n = static_cast<double>(measured.size());
  double sum = 0.0;
  for (std::size_t k = 0; k < measured.size(); ++k) sum += measured[k] - truth[k];
  double squares = 0.0;
  for (std::size_t k = 0; k < measured.size(); ++k) {
    squares += std::pow(measured[k] - truth[k] - sum / n, 2);
  }
  return std::sqrt(squares / (n - 1));
}

// Over ~28 000 samples the sample deviation of a normal draw spreads by 1/sqrt(2n) ≈ 0.4 %;
// 3 % is more than seven spreads.
TEST(Plant, NoiseHasTheTable63DeviationsAndTheSameSeedTheSameLog) {
  const Road road = DefaultRoad();
  const PlantTruck truck = MakePlantTruck(DefaultTruck());
  PlantOptions options;
  options.seed = 5;
  const PlantResult a = SimulatePlant(road, truck, options);
  const NoiseDeviations table63;
  constexpr double kBound = 0.03;
  EXPECT_NEAR(Deviation(a.log, "s"), table63.s, kBound * table63.s);
  EXPECT_NEAR(Deviation(a.log, "v"), table63.v, kBound * table63.v);
  EXPECT_NEAR(Deviation(a.log, "tau"), table63.tau, kBound * table63.tau);
  EXPECT_NEAR(Deviation(a.log, "theta"), table63.theta, kBound * table63.theta);
  // p is the measured power: measured torque times measured speed over the wheel radius.
  const double r = truck.truck.params.r_wheel;
  for (std::size_t k = 0; k < a.log.rows(); k += 97) {
    EXPECT_DOUBLE_EQ(a.log.Column("p")[k], a.log.Column("tau")[k] * a.log.Column("v")[k] / r);
  }
  // The noise does not change the drive: the truth equals the noise-free run's.
  EXPECT_EQ(a.log.Column("v_true"), DefaultDrive().log.Column("v_true"));
  const PlantResult b = SimulatePlant(road, truck, options);
  EXPECT_EQ(FormatLog(a.log), FormatLog(b.log));
  options.seed = 6;
  const PlantResult c = SimulatePlant(road, truck, options);
  EXPECT_NE(a.log.Column("v"), c.log.Column("v"));
}

TEST(Plant, ReportsProgressAndMeasuresItsTime) {
  std::vector<double> reported;
  PlantOptions options = Quiet();
  options.progress = [&reported](double fraction) { reported.push_back(fraction); };
  const PlantResult result =
      SimulatePlant(MakeRoad({{20000, 80, 1.0}}), MakePlantTruck(DefaultTruck()), options);
  ASSERT_GE(reported.size(), 9u);
  EXPECT_TRUE(std::is_sorted(reported.begin(), reported.end()));
  EXPECT_GT(reported.back(), 0.9);
  EXPECT_GT(result.summary.wall_time, 0.0);
  EXPECT_GT(result.summary.duration, 20000 / (80 * kKmh));
}

}  // namespace
}  // namespace longhaul
