// Sizes a user sets, checked against the memory they imply before anything is allocated
// (apps/size_limits.h, issue 15): each case asks for far more than any machine holds (1e10 to 1e15
// steps, rows, samples or thread-steps: terabytes or more), must exit 2 with one `longhaul: error:`
// line naming the option and write no file -- quickly, so that nothing was allocated or computed
// first.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/support/cli_testing.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

using testing::Q;
using testing::RunCli;

const std::string kRoad = std::string(LONGHAUL_SOURCE_DIR) + "/data/roads/default.csv";

// A finite road of 1e12 m (a billion km): valid data, but no drive along it fits in memory.
fs::path LongRoad(const fs::path& folder) {
  const fs::path path = folder / "long.csv";
  std::ofstream(path) << "s,vlim,alt\n0,20,0\n1e12,20,0\n";
  return path;
}

struct Case {
  std::string arguments;
  std::string fragment;  // in the error line
};

void ExpectRefused(const Case& c, const fs::path& out) {
  const auto start = std::chrono::steady_clock::now();
  const testing::CliResult r = RunCli(c.arguments + " --out " + Q(out));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.code, 2) << c.arguments << ": " << r.err;
  testing::ExpectOneErrorLine(r, c.fragment);
  testing::ExpectOneErrorLine(r, "GB of memory; the limit is");
  EXPECT_FALSE(fs::exists(out)) << c.arguments;
  // Refused before any work: well under the time of the smallest real run (a generous bound
  // for a loaded machine; the allocation it prevents would take hours or fail).
  EXPECT_LT(seconds, 30.0) << c.arguments;
}

TEST(SizeLimitsCli, HorizonOverStepBeyondMemoryIsRefused) {
  const fs::path folder = testing::Scratch("size_horizon");
  const std::string road = " --road " + Q(LongRoad(folder));
  // 1e9 m of horizon at 1e-6 m: 1e15 steps.
  ExpectRefused({"predict" + road + " --v0 20 --horizon 1e9 --ds 1e-6", "--horizon"},
                folder / "p.csv");
  ExpectRefused(
      {"uncertainty" + road + " --v0 20 --horizon 1e9 --ds 1e-6 --summary " + Q(folder / "u.json"),
       "--ds"},
      folder / "u.csv");
  EXPECT_FALSE(fs::exists(folder / "u.json"));
}

TEST(SizeLimitsCli, RoadLengthOverStepBeyondMemoryIsRefused) {
  const fs::path folder = testing::Scratch("size_road");
  // The default road is 65 km: at --ds 1e-10 m its horizon (the whole road) is 6.5e14 steps.
  ExpectRefused({"predict --road '" + kRoad + "' --v0 20 --horizon 1e12 --ds 1e-10", "steps on"},
                folder / "p.csv");
}

TEST(SizeLimitsCli, SamplesBeyondMemoryAreRefused) {
  const fs::path folder = testing::Scratch("size_samples");
  ExpectRefused(
      {"uncertainty --road '" + kRoad +
           "' --s0 20000 --v0 23 --p0 80000 --horizon 2000 --samples 1000000000000000 --summary " +
           Q(folder / "u.json"),
       "--samples 1000000000000000"},
      folder / "u.csv");
}

TEST(SizeLimitsCli, MonteCarloThreadsBeyondMemoryAreRefused) {
  const fs::path folder = testing::Scratch("size_threads");
  // 1e7 samples fit (0.7 GB), but 1e6 worker threads, each with its sums over the 60 000 plan
  // steps, would need 1e13 bytes.
  ExpectRefused({"uncertainty --road '" + kRoad +
                     "' --s0 0 --v0 23 --p0 80000 --horizon 60000 --ds 1 --samples 10000000 "
                     "--threads 1000000 --summary " +
                     Q(folder / "u.json"),
                 "--threads 1000000"},
                folder / "u.csv");
  EXPECT_FALSE(fs::exists(folder / "u.json"));
}

TEST(SizeLimitsCli, DurationBeyondMemoryIsRefused) {
  const fs::path folder = testing::Scratch("size_duration");
  ExpectRefused({"construct --kind rich --duration 1e6 --dt 1e-4", "--duration"}, folder / "c.csv");
  ExpectRefused({"construct --kind driver2 --duration 1e6 --dt 1e-4", "--dt"}, folder / "d.csv");
}

TEST(SizeLimitsCli, SimulatedDriveBeyondMemoryIsRefused) {
  const fs::path folder = testing::Scratch("size_simulate");
  ExpectRefused({"simulate --road " + Q(LongRoad(folder)), "driving"}, folder / "s.csv");
}

TEST(SizeLimitsCli, DenseKktHorizonBeyondMemoryIsRefused) {
  const fs::path folder = testing::Scratch("size_mhe");
  const fs::path log = folder / "log.csv";
  ASSERT_EQ(RunCli("construct --kind rich --duration 20 --out " + Q(log)).code, 0);
  // N = 100 000: the dense KKT matrix alone is 1.2e6 squared doubles, 11 TB.
  ExpectRefused({"mhe --data " + Q(log) + " --horizon 100000 --kkt dense", "--kkt dense"},
                folder / "e.csv");
}

}  // namespace
}  // namespace longhaul
