// Tests of the road loader (formats/road.h): the thesis's Road_Matrix (Appendix A), the VECTO
// Long Haul cycles checked against an independent reading of the same files, the CSV round trip,
// detection by content, and one test per validation rule with its file, line and column.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/road.h"
#include "tests/support/appendix_a.h"
#include "tests/support/input_error_testing.h"

namespace longhaul {
namespace {

using testing::ScratchFolder;
using testing::ThrowsInputError;

using testing::kAppendixA;  // tests/support/appendix_a.h: its line numbers are checked below

// Values read from decimal text compare exactly with the same decimal literal: both are the
// nearest double to the same decimal number.
TEST(RoadMatrix, ParsesAppendixA) {
  const Road road = ParseRoad(kAppendixA, "appendix_a.m");
  EXPECT_EQ(road.format, RoadFormat::kRoadMatrix);
  EXPECT_EQ(road.source, "appendix_a.m");
  ASSERT_EQ(road.size(), 31u);
  EXPECT_EQ(road.s.front(), 0.0);
  EXPECT_EQ(road.s.back(), 2598.78);
  EXPECT_EQ(road.length(), 2598.78);
  EXPECT_EQ(road.s[1], 1000.0);
  EXPECT_EQ(road.s[7], 1306.54);  // row 8, written with fewer decimals
  for (std::size_t i = 0; i < road.size(); ++i) {
    EXPECT_EQ(road.vlim[i], 23.6111) << "row " << i + 1;  // 85 km/h
    EXPECT_EQ(road.stop[i], 0.0) << "row " << i + 1;
  }
  EXPECT_EQ(road.alt[0], 128.2);
  EXPECT_EQ(road.alt[1], 128.21);
  EXPECT_EQ(road.alt[7], 126.38);
  EXPECT_EQ(road.alt[17], 125.07);  // row 18, the last space-separated row
  EXPECT_EQ(road.alt[18], 125.27);  // row 19, the first tab-separated row
  EXPECT_EQ(road.alt[30], 132.37);
  EXPECT_EQ(*std::min_element(road.alt.begin(), road.alt.end()), 124.91);  // row 17
}

TEST(RoadMatrix, ToleratesBomCrlfTrailingCommentsAndRowsSplitBySemicolons) {
  const Road road = ParseRoad(
      "\xEF\xBB\xBF% a road\r\n"
      "Road_Matrix = [ 1, 0, 20, 100;  % first row on the opening line\r\n"
      "  2 3 20 101 ; 3, 7, 25, 99\r\n"
      "\r\n"
      "  4, 9, 25, 98\r\n"
      "];\r\n"
      "% done",
      "m.txt");
  ASSERT_EQ(road.size(), 4u);
  EXPECT_EQ(road.s, (std::vector<double>{0, 3, 7, 9}));
  EXPECT_EQ(road.vlim, (std::vector<double>{20, 20, 25, 25}));
  EXPECT_EQ(road.alt, (std::vector<double>{100, 101, 99, 98}));
}

TEST(RoadMatrixErrors, Unterminated) {
  // Reported at the '[' that is never closed: line 2, character 15.
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("% x\nRoad_Matrix = [\n 1, 0, 20, 100\n 2, 5, 20, 100\n", "m.txt"); }, "m.txt",
      2, 15, "'Road_Matrix = [' is never closed; add '];' after the last row"));
}

TEST(RoadMatrixErrors, RowWithTooFewValues) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("Road_Matrix = [\n 1, 0, 20, 100\n   2, 5, 20\n];\n", "m.txt"); }, "m.txt", 3,
      4, "a Road_Matrix row needs 4 values (row, pos, vlim, alt) but has 3"));
}

TEST(RoadMatrixErrors, NotANumberAtItsCharacterColumn) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("Road_Matrix = [\n 1, 0, 20, 100\n 2, 5x, 20, 100];\n", "m.txt"); }, "m.txt",
      3, 5, "'5x' is not a number (pos)"));
}

TEST(RoadMatrixErrors, TextBeforeOrAfterTheMatrix) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("x = 3;\nRoad_Matrix = [\n 1, 0, 20, 100\n 2, 5, 20, 100];\n", "m.txt"); },
      "m.txt", 1, 1, "unexpected text before 'Road_Matrix = ['"));
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("Road_Matrix = [\n 1, 0, 20, 100\n 2, 5, 20, 100];\n  y = 2;\n", "m.txt"); },
      "m.txt", 4, 3, "unexpected text after the closing '];'"));
}

// --- VECTO cycles, checked against an independent reading of the files. ----------------------

// The figures of a distance-based VECTO cycle, computed here from the raw file with
// std::getline and sscanf only, independently of the code under test.
struct CycleFigures {
  std::size_t rows = 0;
  double first_s = 0.0;
  double last_s = 0.0;
  std::size_t stops = 0;
  std::map<double, double> length_at_speed;  // km/h → metres driven with that target speed
  double final_alt = 0.0;
  double min_alt = 0.0;
  double max_alt = 0.0;
  double climb = 0.0;  // the sum of the altitude gains
};

CycleFigures ReadCycleIndependently(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);  // the header, <s>,<v>,<grad>,<stop> in every file used here
  CycleFigures figures;
  double previous_s = 0.0, previous_v = 0.0, previous_grad = 0.0, previous_stop = 0.0;
  double alt = 0.0;
  while (std::getline(in, line)) {
    double s, v, grad, stop;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &s, &v, &grad, &stop) != 4) continue;
    if (figures.rows == 0) {
      figures.first_s = s;
    } else {
      const double gain = (s - previous_s) * previous_grad / 100.0;
      alt += gain;
      figures.climb += std::max(gain, 0.0);
      figures.min_alt = std::min(figures.min_alt, alt);
      figures.max_alt = std::max(figures.max_alt, alt);
      if (previous_stop == 0.0) figures.length_at_speed[previous_v] += s - previous_s;
    }
    if (stop > 0.0) ++figures.stops;
    previous_s = s;
    previous_v = v;
    previous_grad = grad;
    previous_stop = stop;
    ++figures.rows;
  }
  figures.last_s = previous_s;
  figures.final_alt = alt;
  return figures;
}

// The same figures from a loaded Road.
CycleFigures FiguresOf(const Road& road) {
  CycleFigures figures;
  figures.rows = road.size();
  figures.first_s = road.s.front();
  figures.last_s = road.s.back();
  figures.final_alt = road.alt.back();
  figures.min_alt = *std::min_element(road.alt.begin(), road.alt.end());
  figures.max_alt = *std::max_element(road.alt.begin(), road.alt.end());
  for (std::size_t i = 0; i < road.size(); ++i) {
    if (road.stop[i] > 0.0) ++figures.stops;
    if (i + 1 == road.size()) break;
    figures.climb += std::max(road.alt[i + 1] - road.alt[i], 0.0);
    // km/h back from m/s; the speeds in the files are whole km/h, so rounding to 1e-6 undoes the
    // rounding of the division by 3.6.
    const double kmh = std::round(road.vlim[i] * 3.6 * 1e6) / 1e6;
    if (road.stop[i] == 0.0) figures.length_at_speed[kmh] += road.s[i + 1] - road.s[i];
  }
  return figures;
}

// Both readings apply alt(s_{j+1}) = alt(s_j) + (s_{j+1} − s_j)·grad_j/100 to the same numbers in
// the same order, so altitudes agree to rounding; 1e-9 m allows a few hundred thousand rounding
// steps of altitudes below 200 m (ulp 2.8e-14 m) accumulated over 108192 rows.
constexpr double kAltitudeTolerance = 1e-9;  // [m]

std::filesystem::path VectoFile(const std::string& relative) {
  return std::filesystem::path(LONGHAUL_VECTO_DIR) / relative;
}

class VectoCycle : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::is_directory(LONGHAUL_VECTO_DIR)) {
      GTEST_SKIP() << "the VECTO data folder " << LONGHAUL_VECTO_DIR << " does not exist";
    }
  }

  // Loads `relative`, checks it against the independent reading and returns the figures.
  CycleFigures CheckAgainstIndependentReading(const std::string& relative,
                                              std::size_t expected_rows) {
    const std::filesystem::path path = VectoFile(relative);
    const Road road = ReadRoad(path);
    EXPECT_EQ(road.format, RoadFormat::kVdri);
    EXPECT_EQ(road.source, path.string());
    const CycleFigures expected = ReadCycleIndependently(path);
    const CycleFigures actual = FiguresOf(road);
    EXPECT_EQ(expected.rows, expected_rows) << "the independent reader missed rows";
    EXPECT_EQ(actual.rows, expected.rows);
    EXPECT_EQ(actual.first_s, expected.first_s);
    EXPECT_EQ(actual.last_s, expected.last_s);
    EXPECT_EQ(road.length(), expected.last_s - expected.first_s);
    EXPECT_EQ(actual.stops, expected.stops);
    EXPECT_NEAR(actual.final_alt, expected.final_alt, kAltitudeTolerance);
    EXPECT_NEAR(actual.min_alt, expected.min_alt, kAltitudeTolerance);
    EXPECT_NEAR(actual.max_alt, expected.max_alt, kAltitudeTolerance);
    EXPECT_NEAR(actual.climb, expected.climb, kAltitudeTolerance);
    // Speed levels and the length driven at each: positions are whole metres, so exact.
    EXPECT_EQ(actual.length_at_speed, expected.length_at_speed);
    // The first row of a VECTO cycle is a stop at s = 0 (vlim 0 there is allowed).
    EXPECT_EQ(road.s.front(), 0.0);
    EXPECT_EQ(road.vlim.front(), 0.0);
    EXPECT_GT(road.stop.front(), 0.0);
    EXPECT_EQ(road.alt.front(), 0.0);
    return actual;
  }
};

std::vector<double> SpeedLevels(const CycleFigures& figures) {
  std::vector<double> levels;
  for (const auto& [speed, length] : figures.length_at_speed) levels.push_back(speed);
  return levels;
}

TEST_F(VectoCycle, V301CompressedLongHaul) {
  const CycleFigures figures =
      CheckAgainstIndependentReading("v3.0.1/MissionCycles/LongHaul.vdri", 2017);
  EXPECT_EQ(figures.last_s, 108191.0);
  EXPECT_EQ(figures.stops, 6u);  // start, four stops on the way, end
  EXPECT_EQ(SpeedLevels(figures), (std::vector<double>{30, 55, 60, 75, 85}));
  EXPECT_EQ(figures.length_at_speed.at(85.0), 96310.0);  // 89 % of the cycle at 85 km/h
}

TEST_F(VectoCycle, V301OneMetreLongHaul) {
  const CycleFigures figures =
      CheckAgainstIndependentReading("v3.0.1/MissionCycles/Long_Haul.vdri", 108192);
  EXPECT_EQ(figures.last_s, 108191.0);
  EXPECT_EQ(figures.stops, 6u);
  EXPECT_EQ(SpeedLevels(figures), (std::vector<double>{30, 55, 60, 75, 85}));
}

TEST_F(VectoCycle, V339LongHaul) {
  // This file starts with a UTF-8 byte order mark and has no final newline.
  const CycleFigures figures = CheckAgainstIndependentReading("v3.3.9/LongHaul.vdri", 92937);
  EXPECT_EQ(figures.last_s, 100185.0);
  EXPECT_EQ(figures.stops, 5u);
  EXPECT_EQ(SpeedLevels(figures), (std::vector<double>{15, 49, 72, 76, 79, 82, 83, 84, 85}));
}

TEST_F(VectoCycle, CompressedAndOneMetreV301CyclesAgree) {
  const Road compressed = ReadRoad(VectoFile("v3.0.1/MissionCycles/LongHaul.vdri"));
  const Road fine = ReadRoad(VectoFile("v3.0.1/MissionCycles/Long_Haul.vdri"));
  EXPECT_EQ(compressed.length(), fine.length());
  // The compressed file holds the same gradients over the same metres (SOURCES.md), so the
  // integrated altitudes differ only by the rounding of 2017 versus 108192 additions of
  // altitudes below 200 m (ulp 2.8e-14 m): 1e-8 m bounds that with a margin of 3.
  constexpr double kSameCycleAltitudeTolerance = 1e-8;  // [m]
  const CycleFigures a = FiguresOf(compressed);
  const CycleFigures b = FiguresOf(fine);
  EXPECT_NEAR(a.final_alt, b.final_alt, kSameCycleAltitudeTolerance);
  EXPECT_NEAR(a.min_alt, b.min_alt, kSameCycleAltitudeTolerance);
  EXPECT_NEAR(a.max_alt, b.max_alt, kSameCycleAltitudeTolerance);
  EXPECT_NEAR(a.climb, b.climb, kSameCycleAltitudeTolerance);
  // Speed shares agree except at 60 km/h, the speed after each stop: the compressed file holds
  // the stop's vlim = 0 until its next row (up to 218 m later), the 1 m file for 1 m only.
  for (const double speed : {30.0, 55.0, 75.0, 85.0}) {
    EXPECT_EQ(a.length_at_speed.at(speed), b.length_at_speed.at(speed)) << speed << " km/h";
  }
  EXPECT_LT(b.length_at_speed.at(60.0) - a.length_at_speed.at(60.0), 400.0);
  EXPECT_GT(b.length_at_speed.at(60.0), a.length_at_speed.at(60.0));
}

// --- vdri by hand: units, altitude, extra columns, detection. ---------------------------------

TEST(Vdri, ConvertsUnitsIntegratesAltitudeAndIgnoresExtraColumns) {
  const Road road = ParseRoad(
      "<s>,<v>,<Aux_Alt>,<grad>,<stop>\r\n"
      "0,0,0.5,2,2\r\n"
      "10,72,0.5,-1,0\r\n"
      "30,36,0.5,0,0\r\n"
      "40,0,0.5,5,60\r\n",
      "road.csv");  // the name does not matter: the content says vdri
  EXPECT_EQ(road.format, RoadFormat::kVdri);
  ASSERT_EQ(road.size(), 4u);
  EXPECT_EQ(road.vlim, (std::vector<double>{0.0, 72.0 / 3.6, 36.0 / 3.6, 0.0}));
  EXPECT_EQ(road.stop, (std::vector<double>{2, 0, 0, 60}));
  // alt: 0, 0 + 10·2/100 = 0.2, 0.2 + 20·(−1)/100 = 0, 0 + 10·0/100 = 0 (the last grad is unused).
  EXPECT_EQ(road.alt[0], 0.0);
  EXPECT_EQ(road.alt[1], 10.0 * 2.0 / 100.0);
  EXPECT_EQ(road.alt[2], 10.0 * 2.0 / 100.0 + 20.0 * -1.0 / 100.0);
  EXPECT_EQ(road.alt[3], road.alt[2]);
}

TEST(VdriErrors, MissingColumn) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("<s>,<v>,<grad>\n0,60,0\n10,60,0\n", "c.vdri"); },
                               "c.vdri", 1, 0, "column '<stop>' is missing"));
}

TEST(VdriErrors, ZeroSpeedNotAtAStop) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,0,0,0\n20,60,0,0\n", "c.vdri"); },
      "c.vdri", 3, 2, "<v> 0 km/h is not positive at a point that is not a stop"));
}

TEST(VdriErrors, StopWithSpeed) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,60,0,30\n20,60,0,0\n", "c.vdri"); },
      "c.vdri", 3, 2, "a stop row (<stop> 30 s) must have <v> = 0, not 60 km/h"));
}

TEST(VdriErrors, DecreasingPosition) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,60,0,0\n9,60,0,0\n", "c.vdri"); },
      "c.vdri", 4, 1, "position 9 is not after the previous 10"));
}

TEST(VdriErrors, NonFiniteGradient) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,60,NaN,0\n20,60,0,0\n", "c.vdri"); },
      "c.vdri", 3, 3, "value is not finite (NaN)"));
}

// --- CSV roads. -------------------------------------------------------------------------------

TEST(CsvRoad, ParsesWithCommentsStopsAndExtraColumns) {
  const Road road = ParseRoad(
      "# a road\n"
      "alt,s,name_id,vlim,stop\n"
      "100,0,1,0,5\n"
      "101,50,2,22.5,0\n"
      "102.5,80,3,25,0\n",
      "road.vdri");  // the name does not matter: the content says CSV
  EXPECT_EQ(road.format, RoadFormat::kCsv);
  EXPECT_EQ(road.s, (std::vector<double>{0, 50, 80}));
  EXPECT_EQ(road.vlim, (std::vector<double>{0, 22.5, 25}));
  EXPECT_EQ(road.alt, (std::vector<double>{100, 101, 102.5}));
  EXPECT_EQ(road.stop, (std::vector<double>{5, 0, 0}));
  EXPECT_EQ(road.length(), 80.0);
}

TEST(CsvRoad, WriteThenReadIsBitExact) {
  ScratchFolder folder;
  Road road;
  for (int i = 0; i < 40; ++i) {
    road.s.push_back(i * 7.3 + 1.0 / 3.0);
    road.vlim.push_back(i == 20 ? 0.0 : 80.0 / 3.6 + i * 1e-3);
    road.alt.push_back(100.0 * std::sin(i / 5.0) + 1e-9);
    road.stop.push_back(i == 20 ? 30.0 : 0.0);
  }
  const std::filesystem::path path = folder.path() / "road.csv";
  WriteRoadCsv(path, road);
  EXPECT_EQ(ReadWholeFile(path).substr(0, 16), "s,vlim,alt,stop\n");
  const Road back = ReadRoad(path);
  ASSERT_EQ(back.size(), road.size());
  for (std::size_t i = 0; i < road.size(); ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back.s[i]), std::bit_cast<std::uint64_t>(road.s[i]));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back.vlim[i]),
              std::bit_cast<std::uint64_t>(road.vlim[i]));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back.alt[i]), std::bit_cast<std::uint64_t>(road.alt[i]));
    EXPECT_EQ(back.stop[i], road.stop[i]);
  }
  EXPECT_EQ(folder.EntryCount(), 1u);
}

TEST(CsvRoad, VectoCycleWrittenAsCsvReadsBack) {
  if (!std::filesystem::is_directory(LONGHAUL_VECTO_DIR)) {
    GTEST_SKIP() << "the VECTO data folder " << LONGHAUL_VECTO_DIR << " does not exist";
  }
  ScratchFolder folder;
  const Road cycle = ReadRoad(VectoFile("v3.0.1/MissionCycles/LongHaul.vdri"));
  WriteRoadCsv(folder.path() / "long_haul.csv", cycle);
  const Road back = ReadRoad(folder.path() / "long_haul.csv");
  EXPECT_EQ(back.format, RoadFormat::kCsv);
  EXPECT_EQ(back.s, cycle.s);  // 17 significant digits read back exactly
  EXPECT_EQ(back.vlim, cycle.vlim);
  EXPECT_EQ(back.alt, cycle.alt);
  EXPECT_EQ(back.stop, cycle.stop);
}

TEST(CsvRoad, WithoutStopsWritesNoStopColumn) {
  ScratchFolder folder;
  Road road;
  road.s = {0, 10};
  road.vlim = {20, 20};
  road.alt = {5, 6};  // stop left empty, as a road built in memory may have it
  WriteRoadCsv(folder.path() / "r.csv", road);
  EXPECT_EQ(ReadWholeFile(folder.path() / "r.csv"), "s,vlim,alt\n0,20,5\n10,20,6\n");
}

TEST(CsvRoadErrors, DecreasingPosition) {
  EXPECT_TRUE(ThrowsInputError(
      [] { ParseRoad("s,vlim,alt\n0,20,0\n10,20,0\n10,20,0\n", "r.csv"); }, "r.csv", 4, 1,
      "position 10 is not after the previous 10 (positions must be strictly increasing"));
}

TEST(CsvRoadErrors, NonPositiveSpeedLimitNotAtAStop) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim,alt\n0,20,0\n10,-3,0\n", "r.csv"); }, "r.csv",
                               3, 2, "vlim -3 is not positive at a point that is not a stop"));
  // The same value is fine where the road stops.
  EXPECT_EQ(ParseRoad("s,vlim,alt,stop\n0,20,0,0\n10,0,0,30\n", "r.csv").size(), 2u);
}

TEST(CsvRoadErrors, NonFiniteValue) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim,alt\n0,20,0\n10,20,inf\n", "r.csv"); },
                               "r.csv", 3, 3,
                               "value is not finite (inf); write a finite number (column 'alt')"));
}

TEST(CsvRoadErrors, MissingColumn) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim\n0,20\n10,20\n", "r.csv"); }, "r.csv", 1, 0,
                               "column 'alt' is missing (a CSV road needs s,vlim,alt"));
}

TEST(CsvRoadErrors, NegativeStop) {
  EXPECT_TRUE(
      ThrowsInputError([] { ParseRoad("s,vlim,alt,stop\n0,20,0,0\n10,20,0,-1\n", "r.csv"); },
                       "r.csv", 3, 4, "stop time -1 is negative"));
}

TEST(CsvRoadErrors, WrongFieldCount) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim,alt\n0,20,0\n10,20\n", "r.csv"); }, "r.csv",
                               3, 3, "the row has 2 fields but the header has 3"));
}

TEST(RoadErrors, EmptyFile) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("", "r.csv"); }, "r.csv", 0, 0, "the file is empty"));
  EXPECT_TRUE(
      ThrowsInputError([] { ParseRoad("\r\n \n", "r.csv"); }, "r.csv", 0, 0, "the file is empty"));
}

TEST(RoadErrors, FewerThanTwoPoints) {
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("s,vlim,alt\n0,20,0\n", "r.csv"); }, "r.csv", 2, 0,
                               "the road has 1 point(s); it needs at least two"));
  EXPECT_TRUE(ThrowsInputError([] { ParseRoad("Road_Matrix = [\n];\n", "m.txt"); }, "m.txt", 2, 0,
                               "the road has 0 point(s)"));
}

TEST(RoadErrors, MissingFile) {
  ScratchFolder folder;
  const std::filesystem::path path = folder.path() / "absent.vdri";
  EXPECT_TRUE(ThrowsInputError([&] { ReadRoad(path); }, path.string(), 0, 0, "cannot open"));
}

}  // namespace
}  // namespace longhaul
