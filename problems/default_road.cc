// The default road (problems/default_road.h): generated, deterministic.
#include "problems/default_road.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "problems/random.h"

namespace longhaul {
namespace {

constexpr std::uint64_t kSeed = 20140601;  // fixed: the road never changes
constexpr double kBaseAltitude = 150.0;    // [m]
constexpr double kHillProbability = 0.3;
constexpr double kHillMinGrade = 0.025;       // [-]
constexpr double kHillMaxGrade = 0.05;        // [-]
constexpr double kHillMinLength = 400.0;      // [m]
constexpr double kHillMaxLength = 1500.0;     // [m]
constexpr double kRollingDeviation = 0.010;   // [-]
constexpr double kRollingMaxGrade = 0.025;    // [-]
constexpr double kRollingMinLength = 500.0;   // [m]
constexpr double kRollingMaxLength = 2500.0;  // [m]
constexpr double kAltitudePull = 250.0;       // [m]: altitude offset that biases hills fully
constexpr double kMaxPull = 0.35;             // bias of the climb probability, at most
constexpr double kTownMaxGrade = 0.015;       // [-] where the limit is below 80 km/h
constexpr int kVerticalCurveIntervals = 9;    // moving-average width (9 · 25 m = 225 m)
constexpr double kAltitudeResolution = 1e-3;  // [m]

struct Stretch {
  double start;  // [m]
  double limit;  // [km/h]
};
constexpr std::array<Stretch, 8> kSpeedLimits = {{
    {0.0, 80.0},
    {11000.0, 90.0},
    {27500.0, 60.0},
    {29000.0, 85.0},
    {41000.0, 50.0},
    {42000.0, 90.0},
    {55500.0, 70.0},
    {56500.0, 80.0},
}};

double LimitAt(double s) {
  double limit = kSpeedLimits.front().limit;
  for (const Stretch& stretch : kSpeedLimits) {
    if (stretch.start <= s) limit = stretch.limit;
  }
  return limit;
}

}  // namespace

Road DefaultRoad() {
  const std::size_t intervals =
      static_cast<std::size_t>(std::lround(kDefaultRoadLength / kDefaultRoadSpacing));
  NormalGenerator random(kSeed);
  const auto uniform = [&random](double low, double high) {
    return low + (high - low) * random.Uniform();
  };

  // Design gradients, one per 25 m interval, stretch by stretch.
  std::vector<double> design(intervals, 0.0);
  std::size_t next = 0;
  double altitude = kBaseAltitude;  // running altitude of the design, for the hill bias
  while (next < intervals) {
    double grade;
    double length;
    if (random.Uniform() < kHillProbability) {
      const double pull =
          std::clamp((altitude - kBaseAltitude) / kAltitudePull, -kMaxPull, kMaxPull);
      const bool climb = random.Uniform() < 0.5 - pull;
      grade = (climb ? 1.0 : -1.0) * uniform(kHillMinGrade, kHillMaxGrade);
      length = uniform(kHillMinLength, kHillMaxLength);
    } else {
      grade = std::clamp(random(0.0, kRollingDeviation), -kRollingMaxGrade, kRollingMaxGrade);
      length = uniform(kRollingMinLength, kRollingMaxLength);
    }
    const std::size_t count = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::lround(length / kDefaultRoadSpacing)));
    for (std::size_t k = 0; k < count && next < intervals; ++k, ++next) {
      const double middle = (static_cast<double>(next) + 0.5) * kDefaultRoadSpacing;
      const bool town = LimitAt(middle) < 80.0;
      design[next] = town ? std::clamp(grade, -kTownMaxGrade, kTownMaxGrade) : grade;
      altitude += kDefaultRoadSpacing * design[next];
    }
  }

  // Vertical curves: centred moving average (shorter at the ends).
  std::vector<double> grade(intervals, 0.0);
  const int half = kVerticalCurveIntervals / 2;
  for (std::size_t i = 0; i < intervals; ++i) {
    double sum = 0.0;
    int count = 0;
    for (int k = -half; k <= half; ++k) {
      const long j = static_cast<long>(i) + k;
      if (j < 0 || j >= static_cast<long>(intervals)) continue;
      sum += design[static_cast<std::size_t>(j)];
      ++count;
    }
    grade[i] = sum / count;
  }

  Road road;
  road.source = "default road (data/roads/default.csv)";
  road.format = RoadFormat::kCsv;
  double alt = kBaseAltitude;
  for (std::size_t i = 0; i <= intervals; ++i) {
    const double s = static_cast<double>(i) * kDefaultRoadSpacing;
    road.s.push_back(s);
    road.vlim.push_back(LimitAt(s) / 3.6);
    road.alt.push_back(std::round(alt / kAltitudeResolution) * kAltitudeResolution);
    road.stop.push_back(0.0);
    if (i < intervals) alt += kDefaultRoadSpacing * grade[i];
  }
  return road;
}

std::string FormatDefaultRoadCsv() {
  const Road road = DefaultRoad();
  std::string out =
      "# longhaul default road: 64 km, written by the project (problems/default_road.cc).\n"
      "# Generated, not measured: hills of 2.5-5 % and rolling terrain N(0, 1 %), vertical\n"
      "# curves of about 200 m, speed limits 80-90 km/h with lower stretches of 60, 50 and\n"
      "# 70 km/h. Columns: s [m], vlim [m/s], alt [m]; the altitude is linear between points.\n"
      "s,vlim,alt\n";
  char buffer[96];
  for (std::size_t i = 0; i < road.size(); ++i) {
    std::snprintf(buffer, sizeof buffer, "%.17g,%.17g,%.17g\n", road.s[i], road.vlim[i],
                  road.alt[i]);
    out += buffer;
  }
  return out;
}

}  // namespace longhaul
