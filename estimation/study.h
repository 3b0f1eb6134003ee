// The study runner (`longhaul study`): every named estimator over every data set, scored against
// the truth (docs/formats.md, "Study spec").
//
// A run is one (estimator, data set) pair; runs are numbered data-major (data set d, estimator e
// → d·E + e) and their results stored by number, so the results do not depend on the order in
// which threads (or MPI ranks) finish them. Per run, with e_k = ρ̂_k − ρ and P_k the reported
// covariance at the k-th output sample, and "the last third" the samples k ≥ ⌊2K/3⌋ of K:
//   final_error_<p> = e_K(p), final_std_<p> = √P_K(p,p),
//   mean_error_last_third_<p>, rmse_last_third_<p>: mean and root mean square of e_k(p) there,
//   nees_k = e_kᵀ P_k⁻¹ e_k (Bar-Shalom's normalized estimation error squared), nees_last_third:
//   its mean there, coverage_2sigma: the fraction of (k, p) there with |e_k(p)| ≤ 2√P_k(p,p),
//   within_3sigma: |e_K(p)| ≤ 3√P_K(p,p) for every p, step times (median, p90, max).
// A run that throws or fails every step is a row with its status and message, never a lost study.
#pragma once

#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "estimation/baseline_estimators.h"
#include "formats/truck_file.h"
#include "problems/constructed.h"

namespace longhaul {

// One named estimator of the spec.
struct StudyEstimator {
  std::string name;
  std::string method;      // mhe, ekf, ukf, rls, batch or command
  EstimatorConfig config;  // the built-in methods
  // method "command": the program and its arguments; {data}, {out} and {estimate} are replaced
  // per run by the log's path, the estimates CSV to write and the comma-separated names.
  std::vector<std::string> command;
};

// One data set: a constructed log (by seed) or a given log file.
struct StudyData {
  std::string label;  // "seed=7" or the log's path
  bool constructed = true;
  std::uint64_t seed = 1;
  std::filesystem::path log;
};

struct StudySpec {
  std::vector<TruckParameter> estimated;
  ParameterVector initial;     // ρ̄ per estimated parameter
  TruckFile truck;             // the truth of the parameters and the fixed values
  ConstructOptions construct;  // kind, duration, dt (seed set per data set)
  // 'constructed' {'mass': M}: the constructed data's mass [kg], a payload that differs from the
  // truck file's m (issue 21); NaN: the truck file's m. The estimators still start from the truck
  // file (m there is the fleet's guess); the truth of m is M.
  double constructed_mass = std::numeric_limits<double>::quiet_NaN();
  std::vector<StudyData> data;
  std::vector<StudyEstimator> estimators;
  std::filesystem::path source;  // the spec file, for messages

  std::size_t runs() const { return data.size() * estimators.size(); }
  // The truck that wrote the constructed data and whose parameters the runs are scored against:
  // the truck file with m = constructed_mass when that is set.
  models::TruckParams TruthTruck() const {
    models::TruckParams params = truck.params;
    if (!std::isnan(constructed_mass)) params.m = constructed_mass;
    return params;
  }
};

// Parses and validates a spec; every error is an InputError naming the file, and the line and
// column of the offending key or value (the first occurrence of the key in the text), e.g. an
// unknown key, an unknown method, an empty seed list, a missing log, a log without truth columns.
// Relative paths in the spec are taken from the spec's folder.
StudySpec ParseStudySpec(const std::string& text, const std::filesystem::path& source);
StudySpec ReadStudySpec(const std::filesystem::path& path);

// The scores of one run.
struct RunScore {
  std::size_t index = 0;
  std::string estimator;
  std::string data;
  std::string status = "ok";  // ok, failed (every step failed) or error
  std::string message;
  std::vector<double> final_error, final_std, mean_error_last_third, rmse_last_third;
  double nees_last_third = 0.0;
  double coverage_2sigma = 0.0;
  bool within_3sigma = false;
  int steps = 0;
  int failed_steps = 0;
  double step_time_median_us = 0.0, step_time_p90_us = 0.0, step_time_max_us = 0.0;
  double total_time_us = 0.0;
  // For the figures: at kTraceSamples times spread over the log, the error of each parameter,
  // and the NEES (NaN where no sample is available).
  std::vector<double> trace_t;
  std::vector<std::vector<double>> trace_error;  // [parameter][point]
  std::vector<double> trace_nees;
};
inline constexpr int kTraceSamples = 200;

// Scores a result against the truth ρ.
RunScore ScoreRun(const MheResult& result, const ParameterVector& truth);

// Runs number `index` of the spec (data-major) and scores it; never throws (an error is a row).
// `scratch` is a folder for the logs and outputs of command estimators.
RunScore RunOneStudyRun(const StudySpec& spec, std::size_t index,
                        const std::filesystem::path& scratch);

// Every run on `threads` threads (WorkerThreads(threads, runs): 0 is one per core, and no more
// threads than runs; dynamic: each thread takes the next run number). `progress`
// is called (from the threads, serialized) after each run with (runs done, runs in all, score).
std::vector<RunScore> RunStudy(
    const StudySpec& spec, int threads, const std::filesystem::path& scratch,
    const std::function<void(std::size_t, std::size_t, const RunScore&)>& progress = {});

// The χ² quantile (Wilson–Hilferty), and the two-sided 95 % band of an average of `count`
// independent χ²(dof) variables: [χ²_{0.025}(count·dof), χ²_{0.975}(count·dof)]/count.
double ChiSquareQuantile(double dof, double z);
void AverageNeesBand(int dof, int count, double* low, double* high);

// Mean and the half width of its 95 % confidence interval (Student t) of finite values.
void MeanWithInterval(const std::vector<double>& values, double* mean, double* half_width);

// The nearest-rank q-quantile of the finite values (NaN if none), for the figures' bands.
double Quantile(std::vector<double> values, double q);

}  // namespace longhaul
