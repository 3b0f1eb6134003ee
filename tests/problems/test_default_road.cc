// The embedded default road (problems/default_road.h): the committed file is the generator's
// output byte for byte, it reads back through the ordinary road loader to the same road, and its
// length, gradient statistics and speed limits are those the issue asks for (at least 60 km,
// limits of 80–90 km/h with a few lower stretches, gradients up to about ±5 % with most of the
// road below 2 %). The statistics are computed here from the file itself.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "formats/atomic_file.h"
#include "formats/road.h"
#include "problems/default_road.h"

namespace longhaul {
namespace {

const std::filesystem::path kFile =
    std::filesystem::path(LONGHAUL_SOURCE_DIR) / "data" / "roads" / "default.csv";

// Set LONGHAUL_REGENERATE_DEFAULT_ROAD=1 to rewrite data/roads/default.csv from the generator
// (after a deliberate change to problems/default_road.cc).
TEST(DefaultRoad, FileIsTheGeneratorsOutput) {
  const std::string expected = FormatDefaultRoadCsv();
  if (std::getenv("LONGHAUL_REGENERATE_DEFAULT_ROAD") != nullptr) {
    WriteFileAtomically(kFile, [&](std::ostream& out) { out << expected; });
  }
  ASSERT_TRUE(std::filesystem::exists(kFile)) << kFile;
  EXPECT_TRUE(ReadWholeFile(kFile) == expected)
      << kFile
      << " differs from FormatDefaultRoadCsv(); regenerate it with "
         "LONGHAUL_REGENERATE_DEFAULT_ROAD=1 if the change is deliberate";
}

TEST(DefaultRoad, FileReadsBackToTheGeneratedRoad) {
  const Road file = ReadRoad(kFile);
  const Road generated = DefaultRoad();
  EXPECT_EQ(file.format, RoadFormat::kCsv);
  ASSERT_EQ(file.size(), generated.size());
  for (std::size_t i = 0; i < file.size(); ++i) {
    // %.17g reads back to the same double: exact equality is the claim.
    ASSERT_EQ(file.s[i], generated.s[i]) << i;
    ASSERT_EQ(file.vlim[i], generated.vlim[i]) << i;
    ASSERT_EQ(file.alt[i], generated.alt[i]) << i;
    ASSERT_EQ(file.stop[i], 0.0) << i;
  }
}

// Length and gradient statistics, each interval weighted by its length.
TEST(DefaultRoad, LengthAndGradientStatistics) {
  const Road road = ReadRoad(kFile);
  EXPECT_GE(road.length(), 60000.0);
  double below_two = 0.0;
  double above_three = 0.0;
  double square_sum = 0.0;
  double steepest = 0.0;
  double climb = 0.0;
  double descent = 0.0;
  for (std::size_t i = 0; i + 1 < road.size(); ++i) {
    const double ds = road.s[i + 1] - road.s[i];
    const double grade = (road.alt[i + 1] - road.alt[i]) / ds;
    if (std::abs(grade) < 0.02) below_two += ds;
    if (std::abs(grade) > 0.03) above_three += ds;
    square_sum += grade * grade * ds;
    steepest = std::max(steepest, std::abs(grade));
    (grade > 0 ? climb : descent) += std::abs(grade) * ds;
  }
  const double length = road.length();
  // "Gradients up to about ±5 %": the steepest interval is between 4 and 5 % (plus the 1 mm
  // altitude rounding over 25 m, 4e-5).
  EXPECT_GT(steepest, 0.04);
  EXPECT_LE(steepest, 0.05 + 4e-5);
  // A realistic distribution: most of a long-haul road is gentle, a minority is steep.
  EXPECT_GT(below_two / length, 0.65);
  EXPECT_GT(above_three / length, 0.05);
  EXPECT_LT(above_three / length, 0.25);
  const double rms = std::sqrt(square_sum / length);
  EXPECT_GT(rms, 0.01);
  EXPECT_LT(rms, 0.025);
  // Hilly but not mountainous: 5–12 m of climb per km (VECTO's Long Haul cycle has about 7).
  EXPECT_GT(climb / (length / 1000.0), 5.0);
  EXPECT_LT(climb / (length / 1000.0), 12.0);
  EXPECT_GT(descent, 0.0);
}

TEST(DefaultRoad, SpeedLimitsAreMostly80To90KmhWithAFewLowerStretches) {
  const Road road = ReadRoad(kFile);
  std::map<long, double> length_at_limit;  // km/h → length [m]
  int lower_stretches = 0;
  for (std::size_t i = 0; i + 1 < road.size(); ++i) {
    const long kmh = std::lround(road.vlim[i] * 3.6);
    length_at_limit[kmh] += road.s[i + 1] - road.s[i];
    const bool lower = kmh < 80;
    const bool previous_lower = i > 0 && std::lround(road.vlim[i - 1] * 3.6) < 80;
    if (lower && !previous_lower) ++lower_stretches;
  }
  double highway = 0.0;
  for (const auto& [kmh, length] : length_at_limit) {
    EXPECT_GE(kmh, 50);
    EXPECT_LE(kmh, 90);
    if (kmh >= 80) highway += length;
  }
  EXPECT_GT(highway / road.length(), 0.9);
  EXPECT_GE(lower_stretches, 2);
  EXPECT_LE(lower_stretches, 5);
}

}  // namespace
}  // namespace longhaul
