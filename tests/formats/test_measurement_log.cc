// Tests of the measurement log reader and writer (formats/measurement_log.h): bit-exact round
// trips, the freedoms of the format (column order, unknown columns, comments, BOM, CRLF), and
// one test per validation rule that checks the file, line, column and message of the error.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "formats/atomic_file.h"
#include "formats/measurement_log.h"
#include "tests/support/input_error_testing.h"

namespace longhaul {
namespace {

using testing::ScratchFolder;
using testing::ThrowsInputError;

constexpr const char* kFile = "log.csv";
constexpr const char* kHeader = "t,s,v,tau,theta\n";

MeasurementLog Parse(const std::string& text) { return ParseLog(text, kFile); }

// A log whose values exercise the number formatting: thirds, tiny and huge magnitudes, a
// subnormal, negative zero and values with all 17 significant digits in use.
MeasurementLog AwkwardLog(std::size_t rows) {
  std::vector<double> t, s, v, tau, theta, extra;
  for (std::size_t k = 0; k < rows; ++k) {
    const double x = static_cast<double>(k);
    t.push_back(1000.0 + 0.1 * x);
    s.push_back(x / 3.0 + std::exp(x / 7.0));
    v.push_back(22.0 + std::sin(x) / 3.0);
    tau.push_back(k == 1 ? -0.0 : 1e4 * std::cos(x) + 1.0 / 7.0);
    theta.push_back(0.01 * std::sin(x / 10.0) - 1.2345678901234567e-10);
    extra.push_back(k == 2 ? std::numeric_limits<double>::denorm_min() : 1e300 * (x - 3.3));
  }
  MeasurementLog log;
  log.AddColumn("t", t);
  log.AddColumn("s", s);
  log.AddColumn("v", v);
  log.AddColumn("tau", tau);
  log.AddColumn("theta", theta);
  log.AddColumn("p_true", extra);
  return log;
}

// Bit-for-bit equality of every column (so -0.0 and 0.0 differ, as they should here).
void ExpectBitIdentical(const MeasurementLog& expected, const MeasurementLog& actual) {
  ASSERT_EQ(expected.names(), actual.names());
  ASSERT_EQ(expected.rows(), actual.rows());
  for (const std::string& name : expected.names()) {
    for (std::size_t k = 0; k < expected.rows(); ++k) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(expected.Column(name)[k]),
                std::bit_cast<std::uint64_t>(actual.Column(name)[k]))
          << name << "[" << k << "]: " << expected.Column(name)[k] << " vs "
          << actual.Column(name)[k];
    }
  }
}

TEST(MeasurementLog, WriteThenReadIsBitExact) {
  ScratchFolder folder;
  const MeasurementLog log = AwkwardLog(50);
  const std::filesystem::path path = folder.path() / "log.csv";
  WriteLog(path, log, {"constructed for the test", "second comment"});
  const MeasurementLog back = ReadLog(path);
  ExpectBitIdentical(log, back);
  EXPECT_EQ(back.source(), path.string());
  // Formatting what was read gives the same text again.
  EXPECT_EQ(FormatLog(back), FormatLog(log));
}

TEST(MeasurementLog, CommentsComeFirstAsHashLines) {
  MeasurementLog log;
  log.AddColumn("t", {0.0, 0.5});
  log.AddColumn("s", {1.0, 2.0});
  const std::string text = FormatLog(log, {"first", "two\nlines"});
  EXPECT_EQ(text, "# first\n# two\n# lines\nt,s\n0,1\n0.5,2\n");
  const MeasurementLog back = ParseLog(text, kFile, {"t", "s"});
  EXPECT_EQ(back.rows(), 2u);
  EXPECT_EQ(back.dt(), 0.5);  // 0.5 − 0 is exact
}

TEST(MeasurementLog, ColumnOrderIsFreeAndUnknownColumnsAreKept) {
  const MeasurementLog log = Parse(
      "theta,gear,v,t,tau,s\n"
      "0.01,12,20,0,1000,5\n"
      "0.02,11,21,0.1,1100,7\n");
  EXPECT_EQ(log.names(), (std::vector<std::string>{"theta", "gear", "v", "t", "tau", "s"}));
  EXPECT_EQ(log.Column("gear"), (std::vector<double>{12, 11}));
  EXPECT_EQ(log.Column("s"), (std::vector<double>{5, 7}));
  EXPECT_EQ(log.Column("theta"), (std::vector<double>{0.01, 0.02}));
  EXPECT_EQ(log.dt(), 0.1);  // 0.1 − 0 is exact
  EXPECT_EQ(log.source(), kFile);
}

TEST(MeasurementLog, ToleratesBomCrlfBlankLinesSpacesAndNoFinalNewline) {
  const MeasurementLog log = Parse(
      "\xEF\xBB\xBF# exported by a logger\r\n"
      "\r\n"
      " t , s ,\tv,tau,theta \r\n"
      "# a comment between rows\r\n"
      "0, 0 ,20,100,0.01\r\n"
      "\r\n"
      "0.1,2,20.5,100,-0.01");
  ASSERT_EQ(log.rows(), 2u);
  EXPECT_EQ(log.Column("t"), (std::vector<double>{0.0, 0.1}));
  EXPECT_EQ(log.Column("v"), (std::vector<double>{20.0, 20.5}));
  EXPECT_EQ(log.Column("theta"), (std::vector<double>{0.01, -0.01}));
}

TEST(MeasurementLog, RequiredColumnsAreConfigurable) {
  const std::string text = "t,s,v,tau,theta\n0,0,20,100,0\n0.1,2,20,100,0\n";
  EXPECT_TRUE(ThrowsInputError([&] { ParseLog(text, kFile, kDriverIdentificationColumns); }, kFile,
                               1, 0,
                               "column 'p' is missing (the log needs t,s,v,tau,theta,p,vref)"));
  EXPECT_EQ(ParseLog(text, kFile, {}).rows(), 2u);
}

TEST(MeasurementLog, UniformStepToleranceIsRelative) {
  // Steps within kUniformStepTolerance (1e-6 relative) of the first pass; 2e-6 does not.
  EXPECT_EQ(Parse(std::string(kHeader) + "0,0,20,0,0\n0.1,1,20,0,0\n0.20000005,2,20,0,0\n").rows(),
            3u);
  EXPECT_TRUE(ThrowsInputError(
      [] { Parse(std::string(kHeader) + "0,0,20,0,0\n0.1,1,20,0,0\n0.2000002,2,20,0,0\n"); }, kFile,
      4, 1, "time step 0.1000002 differs from the first step 0.1"));
}

// --- One test per validation rule. ------------------------------------------------------------

TEST(MeasurementLogErrors, MissingRequiredColumn) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("t,s,v,theta\n0,0,20,0\n0.1,2,20,0\n"); }, kFile, 1, 0,
                               "column 'tau' is missing (the log needs t,s,v,tau,theta)"));
}

TEST(MeasurementLogErrors, NonNumericField) {
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,100,0\n0.1,abc,20,100,0\n"); },
                       kFile, 3, 2, "'abc' is not a number (column 's')"));
  // A number followed by junk is not a number either.
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,100,0\n0.1,2,20,100 Nm,0\n"); },
                       kFile, 3, 4, "'100 Nm' is not a number"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,,100,0\n0.1,2,20,100,0\n"); },
                               kFile, 2, 3, "the field is empty"));
}

TEST(MeasurementLogErrors, NonFiniteField) {
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,100,0\n0.1,2,20,nan,0\n"); },
                       kFile, 3, 4, "value is not finite (nan)"));
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,-inf,0\n0.1,2,20,1,0\n"); }, kFile,
                       2, 4, "value is not finite (-inf)"));
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,1e999,20,1,0\n0.1,2,20,1,0\n"); },
                       kFile, 2, 2, "value is not finite (1e999 overflows a double)"));
}

TEST(MeasurementLogErrors, RowWithTooFewFields) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,100,0\n0.1,2,20,100\n"); },
                               kFile, 3, 5,
                               "the row has 4 fields but the header has 5 (no value for 'theta')"));
}

TEST(MeasurementLogErrors, RowWithTooManyFields) {
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,100,0,7\n0.1,2,20,100,0\n"); },
                       kFile, 2, 6, "the row has 6 fields but the header has 5"));
}

TEST(MeasurementLogErrors, TimeNotStrictlyIncreasing) {
  EXPECT_TRUE(ThrowsInputError(
      [] { Parse(std::string(kHeader) + "12.3,0,20,0,0\n12.4,1,20,0,0\n12.3,2,20,0,0\n"); }, kFile,
      4, 1, "t is not strictly increasing (12.3 after 12.4)"));
  EXPECT_TRUE(ThrowsInputError([] { Parse("s,t,v,tau,theta\n0,5,20,0,0\n1,5,20,0,0\n"); }, kFile, 3,
                               2, "t is not strictly increasing (5 after 5)"));
}

TEST(MeasurementLogErrors, NonUniformTimeStep) {
  EXPECT_TRUE(ThrowsInputError(
      [] { Parse(std::string(kHeader) + "0,0,20,0,0\n0.1,1,20,0,0\n0.3,2,20,0,0\n"); }, kFile, 4, 1,
      "time step 0.2 differs from the first step 0.1 (the log must be sampled uniformly"));
}

TEST(MeasurementLogErrors, EmptyFile) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(""); }, kFile, 0, 0, "the file is empty"));
  EXPECT_TRUE(ThrowsInputError([] { Parse("\n  \r\n\t\n"); }, kFile, 0, 0, "the file is empty"));
  EXPECT_TRUE(ThrowsInputError([] { Parse("# only a comment\n"); }, kFile, 0, 0,
                               "the file has only comments"));
}

TEST(MeasurementLogErrors, HeaderOnly) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("# comment\nt,s,v,tau,theta\n\n"); }, kFile, 2, 0,
                               "the log has a header but no data rows"));
}

TEST(MeasurementLogErrors, OneDataRow) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,0,0\n"); }, kFile, 2, 0,
                               "the log has only one data row"));
}

TEST(MeasurementLogErrors, DuplicateColumn) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("t,s,v,tau,theta,v\n0,0,20,0,0,1\n0.1,1,20,0,0,1\n"); },
                               kFile, 1, 6, "duplicate column 'v' (columns 3 and 6)"));
}

TEST(MeasurementLogErrors, EmptyColumnName) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("t,s,,v,tau,theta\n"); }, kFile, 1, 3,
                               "header column 3 has no name"));
}

TEST(MeasurementLogErrors, MissingHeader) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("0,0,20,0,0\n0.1,1,20,0,0\n"); }, kFile, 1, 1,
                               "the first line is numbers, not a header"));
}

TEST(MeasurementLogErrors, ThetaOutOfRange) {
  // 0.7 rad is 40°: the value was surely written in degrees or percent.
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,20,0,0.01\n0.1,1,20,0,0.7\n"); },
                       kFile, 3, 5, "theta 0.7 is out of range (|theta| <= 0.5 rad)"));
}

TEST(MeasurementLogErrors, SpeedOutOfRange) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(std::string(kHeader) + "0,0,80,0,0\n0.1,1,80,0,0\n"); },
                               kFile, 2, 3, "v 80 is out of range (-5 <= v <= 70 m/s)"));
}

TEST(MeasurementLogErrors, MissingFile) {
  ScratchFolder folder;
  const std::filesystem::path path = folder.path() / "absent.csv";
  EXPECT_TRUE(ThrowsInputError([&] { ReadLog(path); }, path.string(), 0, 0, "cannot open"));
}

TEST(MeasurementLog, ColumnAccessAndProgrammingErrors) {
  MeasurementLog log;
  log.set_source("memory");
  log.AddColumn("t", {0.0});
  EXPECT_THROW(log.AddColumn("t", {1.0}), std::invalid_argument);
  EXPECT_THROW(log.AddColumn("s", {1.0, 2.0}), std::invalid_argument);
  EXPECT_TRUE(ThrowsInputError([&] { log.Column("tau"); }, "memory", 0, 0,
                               "the log has no column 'tau' (its columns: t)"));
  EXPECT_TRUE(ThrowsInputError([&] { log.dt(); }, "memory", 0, 0, "it needs at least two"));
  log.MutableColumn("t")[0] = 3.0;
  EXPECT_EQ(log.Column("t")[0], 3.0);
  EXPECT_TRUE(log.Has("t"));
  EXPECT_FALSE(log.Has("s"));
}

// --- Writing. ---------------------------------------------------------------------------------

TEST(MeasurementLogWrite, IntoMissingFolderThrowsAndLeavesNothing) {
  ScratchFolder folder;
  const std::filesystem::path missing = folder.path() / "no_such_folder";
  const std::filesystem::path path = missing / "log.csv";
  EXPECT_TRUE(ThrowsInputError([&] { WriteLog(path, AwkwardLog(3)); }, path.string(), 0, 0,
                               "does not exist"));
  EXPECT_FALSE(std::filesystem::exists(missing));
  EXPECT_EQ(folder.EntryCount(), 0u);
}

TEST(MeasurementLogWrite, OverAnExistingFileReplacesItWhole) {
  ScratchFolder folder;
  const std::filesystem::path path = folder.path() / "log.csv";
  WriteLog(path, AwkwardLog(200), {"the long one"});
  const MeasurementLog small = AwkwardLog(4);
  WriteLog(path, small);
  EXPECT_EQ(ReadWholeFile(path), FormatLog(small));  // nothing of the longer file remains
  ExpectBitIdentical(small, ReadLog(path));
  EXPECT_EQ(folder.EntryCount(), 1u);  // no temporary left beside it
}

// A noise-free drive sampled as VECTO samples it (issue 21): over each 1 s step a constant
// acceleration a_k, v[k] the step's mean speed and s[k] the position at its end, so
// s[k] − s[k−1] = Δt·v[k] exactly. The acceleration changes every step (a launch, then a
// shift), so the three readings of the positions differ by Δt·|Δv|/2 ≈ 0.1–0.5 m per step.
std::string VectoLikeText(const std::string& sampling_line) {
  std::string text = sampling_line.empty() ? "" : sampling_line + "\n";
  text += kHeader;
  double v_start = 0.0, s_end = 0.0;
  for (int k = 0; k < 12; ++k) {
    const double a = k < 6 ? 1.0 : (k % 2 == 0 ? -0.3 : 0.4);
    const double mean = v_start + 0.5 * a;
    s_end += mean;
    text +=
        std::to_string(k) + "," + std::to_string(s_end) + "," + std::to_string(mean) + ",1000,0\n";
    v_start += a;
  }
  return text;
}

TEST(LogSampling, DefaultIsInstantAndTheLineRoundTrips) {
  EXPECT_EQ(Parse(std::string(kHeader) + "0,0,20,100,0\n0.1,2,20,100,0\n").sampling(),
            LogSampling{});
  const MeasurementLog vecto = Parse(VectoLikeText("# sampling: v=step_mean, s=step_end"));
  EXPECT_EQ(vecto.sampling().speed, SpeedSampling::kStepMean);
  EXPECT_EQ(vecto.sampling().position, PositionSampling::kStepEnd);
  // Spaces instead of the comma, and extra blanks, read the same.
  EXPECT_EQ(Parse(VectoLikeText("#sampling:  s=step_end   v=step_mean")).sampling(),
            vecto.sampling());
  // Written with its line after the comments; read back the same, bit for bit.
  const std::string written = FormatLog(vecto, {"from a test"});
  EXPECT_NE(written.find("# from a test\n# sampling: v=step_mean, s=step_end\nt,"),
            std::string::npos);
  const MeasurementLog again = Parse(written);
  EXPECT_EQ(again.sampling(), vecto.sampling());
  ExpectBitIdentical(vecto, again);
  // The default writes no line (logs written before issue 21 keep their bytes).
  EXPECT_EQ(FormatLog(AwkwardLog(3)).find("sampling"), std::string::npos);
  EXPECT_THROW(FormatLog(vecto, {"sampling: v=instant, s=instant"}), std::invalid_argument);
}

TEST(LogSamplingErrors, UnknownKeysAndValuesAreLocated) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=average, s=step_end")); },
                               kFile, 1, 15,
                               "unknown sampling v='average' (allowed: instant, "
                               "step_mean)"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=step_mean, s=middle")); },
                               kFile, 1, 28, "unknown sampling s='middle'"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=step_mean, x=1")); }, kFile,
                               1, 26, "unknown sampling key 'x'"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=step_mean")); }, kFile, 1,
                               12, "the sampling line lacks s="));
  EXPECT_TRUE(ThrowsInputError(
      [] { Parse(VectoLikeText("# sampling: v=step_mean, v=instant, s=step_end")); }, kFile, 1, 26,
      "gives v twice"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=instant, s=step_end")); },
                               kFile, 1, 26, "v=instant takes s=instant"));
  EXPECT_TRUE(ThrowsInputError(
      [] {
        Parse("# sampling: v=step_mean, s=step_end\n# sampling: v=step_mean, s=step_end\n" +
              VectoLikeText(""));
      },
      kFile, 2, 1, "a second sampling line (the first is line 1)"));
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(VectoLikeText("") + "# sampling: v=step_mean, s=step_end\n"); },
                       kFile, 14, 1, "comes after the header"));
}

// The positions of the VECTO-like drive follow s=step_end to rounding; every other statement
// is contradicted at its s= value, and the right one passes.
TEST(LogSamplingErrors, PositionsThatContradictTheLineAreLocated) {
  EXPECT_NO_THROW(Parse(VectoLikeText("# sampling: v=step_mean, s=step_end")));
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=instant, s=instant")); },
                               kFile, 1, 24,
                               "the positions contradict the sampling line 'v=instant, "
                               "s=instant': they follow v=step_mean, s=step_end"));
  EXPECT_TRUE(
      ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=step_mean, s=step_start")); }, kFile,
                       1, 26, "they follow v=step_mean, s=step_end"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(VectoLikeText("# sampling: v=step_mean, s=instant")); },
                               kFile, 1, 26, "they follow v=step_mean, s=step_end"));
  // Without the line the log is read as instantaneous, unchecked (as before issue 21).
  EXPECT_EQ(Parse(VectoLikeText("")).sampling(), LogSampling{});
}

// Forward Euler data (constructed logs: s[k+1] = s[k] + Δt·v[k]) are an instantaneous log, and
// noisy positions contradict nothing: white noise adds the same to every reading's residual.
TEST(LogSampling, EulerDataAreInstantaneousAndNoiseContradictsNothing) {
  std::string euler = "# sampling: v=instant, s=instant\n" + std::string(kHeader);
  std::string noisy = "# sampling: v=step_mean, s=step_start\n" + std::string(kHeader);
  double s = 0.0, v = 0.0;
  for (int k = 0; k < 40; ++k) {
    const double noise = 7.0 * std::sin(12.9898 * k);  // a deterministic ±7 m "noise"
    euler += std::to_string(k) + "," + std::to_string(s) + "," + std::to_string(v) + ",1,0\n";
    noisy +=
        std::to_string(k) + "," + std::to_string(s + noise) + "," + std::to_string(v) + ",1,0\n";
    s += v;
    v += (k % 3 == 0 ? 0.8 : -0.2);
  }
  EXPECT_NO_THROW(Parse(euler));
  EXPECT_NO_THROW(Parse(noisy));
}

}  // namespace
}  // namespace longhaul
