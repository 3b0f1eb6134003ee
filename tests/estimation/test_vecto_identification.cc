// C_roll and CdAf together, m known, on VECTO's reference traces (issue 21's targets; skipped with
// a message where ../shared is absent). The log is VECTO's trace as a measurement log with
// τ = P_wheel·r_dyn/v (0 where the truck stands, where P_wheel is 0) and VECTO's sampling line
// (v=step_mean, s=step_end: v_act the mean over each 1 s step, dist at its end), so every
// estimator reads it through the standstill rule and the mapping of step means
// (problems/model_sampling.h).
//
// Target (issue 21): each estimate within 6 % of the trace's effective value (reference loading
// 0.005903, 7.34 m²; full loading 0.005806, 7.30 m²), for the MHE (RTI), EKF, UKF and batch. The
// effective values are VECTO's time-weighted Proll/(m g cos θ v) and Pair/(½ρ v³); a constant CdAf
// cannot fit VECTO's crosswind-corrected CdA(v) (7.96 m² below 60 km/h, 7.30 m² at 85 km/h) to
// better than about 5 % (least squares of VECTO's own balance: +4.7 % / −4.3 % on full loading),
// so 6 % is the target's tolerance and the test's. No default was tuned on these traces: the
// estimators run with the defaults of Table 6.2/6.3 and the truck files' values as start.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "estimation/baseline_estimators.h"
#include "formats/truck_file.h"
#include "formats/vecto_trace.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

struct Trace {
  const char* file;     // under v3.0.1/reference_results
  const char* truck;    // under data/trucks
  double C_roll, CdAf;  // the effective values (issue 21)
};
const Trace kTraces[] = {
    {"40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod", "vecto-40t-reference.json", 0.005903,
     7.34},
    {"40t_Long_Haul_Truck_Long_Haul_Full Loading.vmod", "vecto-40t-full.json", 0.005806, 7.30},
};
constexpr double kTolerance = 0.06;  // the target, see above

MeasurementLog VectoLog(const VectoTrace& trace, double r_wheel) {
  MeasurementLog log = VectoTraceToLog(trace);
  std::vector<double> tau(log.rows(), 0.0);
  for (std::size_t k = 0; k < log.rows(); ++k) {
    const double v = log.Column("v")[k];
    if (v > 0.0) tau[k] = log.Column("p")[k] * r_wheel / v;
  }
  log.AddColumn("tau", std::move(tau));
  log.set_sampling({SpeedSampling::kStepMean, PositionSampling::kStepEnd});
  return log;
}

TEST(VectoIdentification, CrollAndCdAfTogetherWithinSixPercentOnBothTraces) {
  const fs::path folder = fs::path(LONGHAUL_VECTO_DIR) / "v3.0.1/reference_results";
  if (!fs::is_directory(folder)) GTEST_SKIP() << "the VECTO traces " << folder << " are absent";
  const std::vector<TruckParameter> both = {TruckParameter::kRollingResistance,
                                            TruckParameter::kDragArea};
  for (const Trace& t : kTraces) {
    const TruckFile truck = ReadTruck(fs::path(LONGHAUL_SOURCE_DIR) / "data/trucks" / t.truck);
    const MeasurementLog log = VectoLog(ReadVectoTrace(folder / t.file), truck.params.r_wheel);
    for (EstimatorMethod method : {EstimatorMethod::kMhe, EstimatorMethod::kEkf,
                                   EstimatorMethod::kUkf, EstimatorMethod::kBatch}) {
      EstimatorConfig config;
      config.method = method;
      config.SetCommon(both, ParameterVector(), ParameterVector(), NoiseDeviations{});
      const MheResult result = RunEstimator(config, log, truck.params);
      const MheSample& last = result.samples.back();
      const double truth[2] = {t.C_roll, t.CdAf};
      for (int j = 0; j < 2; ++j) {
        const double error = last.estimate(j) / truth[j] - 1.0;
        std::printf("%s %s %s: %.6g (%+.1f %%, std %.3g, error/std %.1f)\n", t.truck,
                    EstimatorMethodName(method), ParameterName(both[j]), last.estimate(j),
                    100.0 * error, last.deviation(j),
                    (last.estimate(j) - truth[j]) / last.deviation(j));
        EXPECT_LT(std::abs(error), kTolerance)
            << t.file << " " << EstimatorMethodName(method) << " " << ParameterName(both[j]);
      }
    }
  }
}

}  // namespace
}  // namespace longhaul
