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
//
// Every estimator gets the same inputs: the log without its truth columns (every column whose name
// ends in `_true`), the spec's estimated names, ρ̄ (`init`), truck, σ and the data's seed; a
// `command` gets them as {data}, {estimate}, {init}, {truck}, {sigma}, {seed} (StudyRunInput) and
// an in-process estimator (the Python module's) as arguments. Every result is scored by ScoreRun
// with the covariance it reports (a command's `cov_<a>_<b>` columns; diag(std²) without them).
#pragma once

#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimation/baseline_estimators.h"
#include "formats/truck_file.h"
#include "problems/constructed.h"

namespace longhaul {

struct StudySpec;

// What an estimator of a run is given.
struct StudyRunInput {
  std::size_t index = 0;              // the run's number
  const StudySpec* spec = nullptr;    // estimated names, ρ̄, truck, σ
  MeasurementLog log;                 // the data set without its truth columns (*_true)
  std::optional<std::uint64_t> seed;  // the constructed data's seed (none for a given log)
};

// An estimator that runs in the study's process (the Python module's callables): returns per
// output sample t, ρ̂ and its covariance. Throws to fail the run (EstimatorFailure to add details).
using InProcessEstimator = std::function<MheResult(const StudyRunInput&)>;

// A run's failure with details kept beside the one-line message (a traceback), stored in the
// run's `stderr_text`.
class EstimatorFailure : public std::runtime_error {
 public:
  EstimatorFailure(const std::string& message, std::string details)
      : std::runtime_error(message), details_(std::move(details)) {}
  const std::string& details() const { return details_; }

 private:
  std::string details_;
};

// One named estimator of the spec.
struct StudyEstimator {
  std::string name;
  std::string method;      // mhe, ekf, ukf, rls, batch, command (or "python": in_process)
  EstimatorConfig config;  // the built-in methods
  // method "command": the program and its arguments; {data}, {out}, {estimate}, {init},
  // {truck}, {sigma} and {seed} are replaced per run (docs/formats.md, "Study spec"). The
  // program: a path with a '/' is taken from the spec's folder when relative; a bare name is the
  // spec folder's file of that name if there is one, else found on the PATH.
  std::vector<std::string> command;
  // Set by the caller instead of a method the spec names (the Python module).
  InProcessEstimator in_process;
  // Seconds per run (0: none). A command is killed past it; a built-in or in-process estimator
  // cannot be interrupted, and its run is an error row when it took longer.
  double timeout = 0.0;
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
  NoiseDeviations sigma;         // the deviations every estimator assumes (Table 6.3 by default)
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

// One estimator object of a spec ({"name", "method", options...}) as ParseStudySpec reads it,
// for `estimated`, ρ̄ and σ (the Python module's `estimate`); OptionError with the spec reader's
// message (without a location) otherwise.
StudyEstimator ParseStudyEstimator(const nlohmann::json& estimator,
                                   const std::vector<TruckParameter>& estimated,
                                   const ParameterVector& initial, const NoiseDeviations& sigma);

// `study --seeds A..B`: the constructed data's seeds A..B instead of the spec's (OptionError for a
// spec of logs, A > B, a negative A or more than the limit of runs).
void SelectStudySeeds(StudySpec* spec, long long from, long long to);
// `study --estimators a,b`: only the named estimators, in the spec's order (OptionError for a name
// the spec does not have).
void SelectStudyEstimators(StudySpec* spec, const std::vector<std::string>& names);
// OptionError if the spec asks for more than the limit of runs (1e6).
void CheckStudySize(const StudySpec& spec);

// The run's log as its estimators see it: the data set without its truth columns.
MeasurementLog WithoutTruth(const MeasurementLog& log);

// True if `covariance` is a usable report: square, every entry finite or NaN (unavailable), and
// symmetric to within kCovarianceSymmetryTolerance of its largest entry; else says why.
inline constexpr double kCovarianceSymmetryTolerance = 1e-9;
bool CheckReportedCovariance(const ParameterMatrix& covariance, std::string* why);

// The scores of one run.
struct RunScore {
  std::size_t index = 0;
  std::string estimator;
  std::string data;
  std::string status = "ok";  // ok, failed (every step failed) or error
  std::string message;
  std::string stderr_text;  // a command's standard error, an in-process failure's details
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

// runs.csv: one row per run (docs/formats.md, "runs.csv"); the time columns last, the only ones
// that differ between repeated runs of the same spec.
std::string FormatStudyRuns(const StudySpec& spec, const std::vector<RunScore>& scores);

// What summary.json says of each estimator (docs/formats.md, "summary.json"), and for the report
// the ok runs and the NEES band of each (in the spec's order).
struct EstimatorDigest {
  std::vector<const RunScore*> ok;  // runs with status ok
  int runs = 0;
  double nees_average = std::numeric_limits<double>::quiet_NaN();
  double band_low = std::numeric_limits<double>::quiet_NaN();
  double band_high = std::numeric_limits<double>::quiet_NaN();
  double within_fraction = std::numeric_limits<double>::quiet_NaN();
  std::string first_message;  // of the first run that was not ok
};
nlohmann::json SummarizeStudy(const StudySpec& spec, const std::vector<RunScore>& scores,
                              std::vector<EstimatorDigest>* digests = nullptr);

// The χ² quantile (Wilson–Hilferty), and the two-sided 95 % band of an average of `count`
// independent χ²(dof) variables: [χ²_{0.025}(count·dof), χ²_{0.975}(count·dof)]/count.
double ChiSquareQuantile(double dof, double z);
void AverageNeesBand(int dof, int count, double* low, double* high);

// Mean and the half width of its 95 % confidence interval (Student t) of finite values.
void MeanWithInterval(const std::vector<double>& values, double* mean, double* half_width);

// The nearest-rank q-quantile of the finite values (NaN if none), for the figures' bands.
double Quantile(std::vector<double> values, double q);

}  // namespace longhaul
