#include "estimation/study.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "formats/atomic_file.h"
#include "formats/errors.h"
#include "formats/json_text.h"
#include "problems/worker_threads.h"

extern char** environ;

namespace longhaul {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Limits on what a spec may ask for (the memory and time they imply): a log of 10⁷ rows is
// ~400 MB of columns; 10⁶ runs of even the fastest estimator is hours.
constexpr double kMaxRows = 1e7;
constexpr std::size_t kMaxRuns = 1000000;

// Line and column (1-based) of the first occurrence of `needle` in `text` (0, 0 if none).
void Locate(const std::string& text, const std::string& needle, std::size_t* line,
            std::size_t* column) {
  const std::size_t at = text.find(needle);
  *line = *column = 0;
  if (at == std::string::npos) return;
  *line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + at, '\n'));
  const std::size_t start = text.rfind('\n', at);
  *column = at - (start == std::string::npos ? 0 : start + 1) + 1;
}

class SpecReader {
 public:
  SpecReader(const std::string& text, const std::filesystem::path& source)
      : text_(text), source_(source) {}

  // An InputError at the first occurrence of `needle` (a quoted key or value).
  [[noreturn]] void Fail(const std::string& needle, const std::string& message) const {
    std::size_t line, column;
    Locate(text_, needle, &line, &column);
    throw InputError(source_.string(), line, column, message);
  }
  static std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

  void AllowOnly(const json& object, const std::vector<std::string>& keys,
                 const std::string& where) const {
    for (const auto& [key, value] : object.items()) {
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        std::string allowed;
        for (const auto& k : keys) allowed += (allowed.empty() ? "" : ", ") + k;
        Fail(Quoted(key), "unknown key '" + key + "' in " + where + " (allowed: " + allowed + ")");
      }
    }
  }
  const json& Object(const json& parent, const std::string& key, const std::string& where) const {
    if (!parent.contains(key)) Fail("{", where + " needs the key '" + key + "'");
    if (!parent[key].is_object()) Fail(Quoted(key), "'" + key + "' must be an object");
    return parent[key];
  }
  double Number(const json& value, const std::string& key) const {
    if (!value.is_number() || !std::isfinite(value.get<double>())) {
      Fail(Quoted(key), "'" + key + "' must be a finite number");
    }
    return value.get<double>();
  }
  std::string String(const json& value, const std::string& key) const {
    if (!value.is_string()) Fail(Quoted(key), "'" + key + "' must be a string");
    return value.get<std::string>();
  }
  int Integer(const json& value, const std::string& key, int low, int high) const {
    if (!value.is_number_integer() || value.get<long long>() < low ||
        value.get<long long>() > high) {
      Fail(Quoted(key), "'" + key + "' must be an integer in [" + std::to_string(low) + ", " +
                            std::to_string(high) + "]");
    }
    return value.get<int>();
  }
  // {name: value} over the estimated parameters (or one number for all), `fallback` elsewhere.
  ParameterVector PerParameter(const json& value, const std::string& key,
                               const std::vector<TruckParameter>& estimated,
                               double fallback) const {
    ParameterVector out = ParameterVector::Constant(static_cast<int>(estimated.size()), fallback);
    if (value.is_number()) return out.setConstant(Number(value, key));
    if (!value.is_object()) Fail(Quoted(key), "'" + key + "' must be a number or {name: value}");
    for (const auto& [name, v] : value.items()) {
      bool found = false;
      for (std::size_t j = 0; j < estimated.size(); ++j) {
        if (name == ParameterName(estimated[j])) {
          out(static_cast<int>(j)) = Number(v, name);
          found = true;
        }
      }
      if (!found) Fail(Quoted(name), "'" + key + "' names " + name + ", which is not estimated");
    }
    return out;
  }
  std::filesystem::path Path(const std::string& given) const {
    const std::filesystem::path p(given);
    return p.is_absolute() ? p : source_.parent_path() / p;
  }
  // A command's program: a path with a '/' from the spec's folder (it must exist); a bare name
  // is the spec folder's file of that name if there is one, else left to the PATH.
  std::string Program(const std::string& given) const {
    std::error_code error;
    if (given.find('/') == std::string::npos) {
      const std::filesystem::path beside = source_.parent_path() / given;
      return std::filesystem::is_regular_file(beside, error) ? beside.string() : given;
    }
    const std::filesystem::path path = Path(given);
    if (!std::filesystem::exists(path, error)) {
      Fail(Quoted(given), "the program '" + given + "' does not exist (" + path.string() +
                              ": a relative path is taken from the spec's folder)");
    }
    return path.string();
  }

 private:
  const std::string& text_;
  std::filesystem::path source_;
};

StudyEstimator ParseEstimator(const SpecReader& r, const json& e, const StudySpec& spec,
                              const NoiseDeviations& sigma) {
  if (!e.is_object()) r.Fail("\"estimators\"", "each estimator must be an object");
  if (!e.contains("name") || !e.contains("method")) {
    r.Fail("\"estimators\"", "each estimator needs 'name' and 'method'");
  }
  StudyEstimator out;
  out.name = r.String(e["name"], "name");
  out.method = r.String(e["method"], "method");
  const std::vector<std::string> methods = {"mhe", "ekf", "ukf", "rls", "batch", "command"};
  if (std::find(methods.begin(), methods.end(), out.method) == methods.end()) {
    r.Fail(SpecReader::Quoted(out.method),
           "unknown method '" + out.method + "' (allowed: mhe, ekf, ukf, rls, batch, command)");
  }
  const std::string where = "estimator '" + out.name + "' (" + out.method + ")";
  std::vector<std::string> keys = {"name", "method", "arrival_weight"};
  if (out.method == "mhe") {
    keys.insert(keys.end(), {"solver", "kkt", "horizon", "iterations", "arrival", "random_walk"});
  } else if (out.method == "ekf" || out.method == "ukf") {
    keys.insert(keys.end(), {"random_walk", "alpha", "beta", "kappa"});
  } else if (out.method == "rls") {
    keys.insert(keys.end(), {"window", "forgetting"});
  } else if (out.method == "batch") {
    keys.insert(keys.end(), {"solver", "kkt"});
  } else {
    keys = {"name", "method", "command"};
  }
  keys.push_back("timeout");
  r.AllowOnly(e, keys, where);
  if (e.contains("timeout")) {
    out.timeout = r.Number(e["timeout"], "timeout");
    if (!(out.timeout > 0.0))
      r.Fail("\"timeout\"", "'timeout' must be a positive number of seconds");
  }
  if (out.method == "command") {
    if (!e.contains("command") || !e["command"].is_array() || e["command"].empty()) {
      r.Fail(SpecReader::Quoted(out.name), where + " needs 'command': [program, arguments...]");
    }
    for (const json& a : e["command"]) out.command.push_back(r.String(a, "command"));
    out.command.front() = r.Program(out.command.front());
    return out;
  }
  const ParameterVector weight =
      e.contains("arrival_weight")
          ? r.PerParameter(e["arrival_weight"], "arrival_weight", spec.estimated, 0.5)
          : ParameterVector::Constant(static_cast<int>(spec.estimated.size()), 0.5);
  EstimatorConfig& c = out.config;
  c.method = ParseEstimatorMethod(out.method);
  c.SetCommon(spec.estimated, spec.initial, weight, sigma);
  try {
    if (out.method == "mhe") {
      const std::string solver = e.contains("solver") ? r.String(e["solver"], "solver") : "rti";
      if (solver == "sqp") {
        c.mhe.converge = true;
      } else if (solver != "rti") {
        c.mhe.window_solver = ParseWindowSolver(solver);
      }
      if (e.contains("kkt")) c.mhe.kkt = ParseKktBackend(r.String(e["kkt"], "kkt"));
      c.mhe.window_solver_options.sqp.kkt = c.mhe.kkt;
      if (e.contains("horizon")) c.mhe.horizon = r.Integer(e["horizon"], "horizon", 1, 1000000);
      if (e.contains("iterations")) {
        c.mhe.iterations = r.Integer(e["iterations"], "iterations", 1, 1000);
      }
      if (e.contains("arrival"))
        c.mhe.arrival = ParseArrivalMode(r.String(e["arrival"], "arrival"));
      if (e.contains("random_walk")) {
        c.mhe.random_walk = r.PerParameter(e["random_walk"], "random_walk", spec.estimated, 0.0);
      }
    } else if (out.method == "ekf" || out.method == "ukf") {
      if (e.contains("random_walk")) {
        c.kalman.random_walk = r.PerParameter(e["random_walk"], "random_walk", spec.estimated, 0.0);
      }
      if (e.contains("alpha")) c.kalman.alpha = r.Number(e["alpha"], "alpha");
      if (e.contains("beta")) c.kalman.beta = r.Number(e["beta"], "beta");
      if (e.contains("kappa")) c.kalman.kappa = r.Number(e["kappa"], "kappa");
    } else if (out.method == "rls") {
      if (e.contains("window")) c.rls.window = r.Integer(e["window"], "window", 1, 1000000);
      if (e.contains("forgetting")) {
        c.rls.forgetting = r.PerParameter(e["forgetting"], "forgetting", spec.estimated, 1.0);
      }
    } else {
      if (e.contains("solver")) c.batch.solver = ParseWindowSolver(r.String(e["solver"], "solver"));
      if (e.contains("kkt"))
        c.batch.solver_options.sqp.kkt = ParseKktBackend(r.String(e["kkt"], "kkt"));
    }
  } catch (const OptionError& error) {
    r.Fail(SpecReader::Quoted(out.name), where + ": " + error.what());
  }
  std::string why;
  const bool valid = out.method == "mhe"     ? c.mhe.IsValid(&why)
                     : out.method == "rls"   ? c.rls.IsValid(&why)
                     : out.method == "batch" ? c.batch.IsValid(&why)
                                             : c.kalman.IsValid(&why);
  if (!valid) r.Fail(SpecReader::Quoted(out.name), where + ": " + why);
  return out;
}

}  // namespace

StudySpec ParseStudySpec(const std::string& text, const std::filesystem::path& source) {
  const SpecReader r(text, source);
  json root = json_text::ParseJsonObject(
      text, source.string(),
      {"study spec", "a study spec needs a few",
       "{\"estimate\": [\"C_roll\"], \"data\": {\"logs\": [\"log.csv\"]}, "
       "\"estimators\": [{\"name\": \"ekf\", \"method\": \"ekf\"}]}",
       ""});
  r.AllowOnly(root, {"description", "estimate", "init", "truck", "sigma", "data", "estimators"},
              "the spec");
  StudySpec spec;
  spec.source = source;
  if (!root.contains("estimate")) r.Fail("{", "the spec needs 'estimate' (a list of names)");
  if (!root["estimate"].is_array() || root["estimate"].empty()) {
    r.Fail("\"estimate\"", "'estimate' must be a non-empty list of m, C_roll, CdAf, W");
  }
  std::string list;
  for (const json& name : root["estimate"])
    list += (list.empty() ? "" : ",") + r.String(name, "estimate");
  try {
    spec.estimated = ParseParameterList(list);
  } catch (const OptionError& error) {
    r.Fail("\"estimate\"", error.what());
  }
  spec.truck = DefaultTruck();
  if (root.contains("truck")) spec.truck = ReadTruck(r.Path(r.String(root["truck"], "truck")));
  const int np = static_cast<int>(spec.estimated.size());
  spec.initial.resize(np);
  for (int j = 0; j < np; ++j)
    spec.initial(j) = ParameterField(spec.truck.params, spec.estimated[j]);
  if (root.contains("init")) {
    if (!root["init"].is_object()) r.Fail("\"init\"", "'init' must be {name: value}");
    spec.initial = r.PerParameter(root["init"], "init", spec.estimated, 0.0);
    for (int j = 0; j < np; ++j) {
      if (!root["init"].contains(ParameterName(spec.estimated[j]))) {
        spec.initial(j) = ParameterField(spec.truck.params, spec.estimated[j]);
      }
    }
  }
  NoiseDeviations& sigma = spec.sigma;
  if (root.contains("sigma")) {
    const json& s = root["sigma"];
    if (!s.is_object()) r.Fail("\"sigma\"", "'sigma' must be {s, v, tau, theta}");
    r.AllowOnly(s, {"s", "v", "tau", "theta"}, "'sigma'");
    for (const auto& [key, value] : s.items()) {
      const double x = r.Number(value, key);
      if (!(x > 0.0)) r.Fail(SpecReader::Quoted(key), "'sigma' " + key + " must be positive");
      (key == "s" ? sigma.s : key == "v" ? sigma.v : key == "tau" ? sigma.tau : sigma.theta) = x;
    }
  }
  // The data.
  const json& data = r.Object(root, "data", "the spec");
  r.AllowOnly(data, {"logs", "constructed"}, "'data'");
  if (data.contains("logs") == data.contains("constructed")) {
    r.Fail("\"data\"", "'data' needs exactly one of 'logs' and 'constructed'");
  }
  if (data.contains("constructed")) {
    const json& c = r.Object(data, "constructed", "'data'");
    r.AllowOnly(c, {"kind", "duration", "dt", "seeds", "mass"}, "'constructed'");
    if (c.contains("mass")) {
      spec.constructed_mass = r.Number(c["mass"], "mass");
      if (!(spec.constructed_mass > 0.0)) {
        r.Fail("\"mass\"", "'mass' (the constructed data's payload mass) must be positive [kg]");
      }
    }
    if (c.contains("kind")) {
      const std::string kind = r.String(c["kind"], "kind");
      if (kind != "rich" && kind != "poor") {
        r.Fail(SpecReader::Quoted(kind), "'kind' must be rich or poor, not '" + kind + "'");
      }
      spec.construct.kind = kind == "rich" ? ConstructedKind::kRich : ConstructedKind::kPoor;
    }
    if (c.contains("duration")) spec.construct.duration = r.Number(c["duration"], "duration");
    if (c.contains("dt")) spec.construct.dt = r.Number(c["dt"], "dt");
    std::string why;
    if (!spec.construct.IsValid(&why)) r.Fail("\"constructed\"", "'constructed': " + why);
    if (spec.construct.duration / spec.construct.dt > kMaxRows) {
      r.Fail("\"duration\"", "'duration'/'dt' asks for more than 1e7 rows per log");
    }
    if (!c.contains("seeds")) r.Fail("\"constructed\"", "'constructed' needs 'seeds'");
    const json& seeds = c["seeds"];
    std::vector<long long> list;
    if (seeds.is_array()) {
      for (const json& s : seeds) {
        if (!s.is_number_integer() || s.get<long long>() < 0) {
          r.Fail("\"seeds\"", "'seeds' must hold non-negative integers");
        }
        list.push_back(s.get<long long>());
      }
    } else if (seeds.is_object()) {
      r.AllowOnly(seeds, {"from", "to"}, "'seeds'");
      if (!seeds.contains("from") || !seeds.contains("to") || !seeds["from"].is_number_integer() ||
          !seeds["to"].is_number_integer() || seeds["from"].get<long long>() < 0) {
        r.Fail("\"seeds\"", "'seeds' as a range is {\"from\": A, \"to\": B}, 0 <= A <= B");
      }
      const long long from = seeds["from"].get<long long>(), to = seeds["to"].get<long long>();
      if (to - from >= static_cast<long long>(kMaxRuns)) r.Fail("\"seeds\"", "too many seeds");
      for (long long s = from; s <= to; ++s) list.push_back(s);
    } else {
      r.Fail("\"seeds\"", "'seeds' must be a list of integers or {\"from\": A, \"to\": B}");
    }
    if (list.empty()) r.Fail("\"seeds\"", "'seeds' is empty: name at least one seed");
    for (long long s : list) {
      StudyData d;
      d.constructed = true;
      d.seed = static_cast<std::uint64_t>(s);
      d.label = "seed=" + std::to_string(s);
      spec.data.push_back(d);
    }
  } else {
    const json& logs = data["logs"];
    if (!logs.is_array() || logs.empty()) r.Fail("\"logs\"", "'logs' must be a non-empty list");
    for (const json& entry : logs) {
      const std::string given = r.String(entry, "logs");
      StudyData d;
      d.constructed = false;
      d.log = r.Path(given);
      d.label = given;
      // Read now: a missing file or a log without the truth is an error before any run.
      MeasurementLog log;
      try {
        log = ReadLog(d.log, kTruckEstimationColumns);
      } catch (const InputError& error) {
        r.Fail(SpecReader::Quoted(given), std::string("log '") + given + "': " + error.what());
      }
      for (const char* column : {"s_true", "v_true"}) {
        if (!log.Has(column)) {
          r.Fail(SpecReader::Quoted(given),
                 "log '" + given + "' has no truth column " + column +
                     ": the metrics need the truth (a constructed or simulated log, whose "
                     "parameters are the spec's truck)");
        }
      }
      spec.data.push_back(d);
    }
  }
  // The estimators.
  if (!root.contains("estimators") || !root["estimators"].is_array() ||
      root["estimators"].empty()) {
    r.Fail("\"estimators\"", "the spec needs 'estimators': a non-empty list");
  }
  for (const json& e : root["estimators"]) {
    spec.estimators.push_back(ParseEstimator(r, e, spec, sigma));
    for (std::size_t i = 0; i + 1 < spec.estimators.size(); ++i) {
      if (spec.estimators[i].name == spec.estimators.back().name) {
        r.Fail(SpecReader::Quoted(spec.estimators.back().name),
               "two estimators are named '" + spec.estimators.back().name + "'");
      }
    }
  }
  if (spec.runs() > kMaxRuns) r.Fail("\"estimators\"", "more than 1e6 runs");
  return spec;
}

StudyEstimator ParseStudyEstimator(const nlohmann::json& estimator,
                                   const std::vector<TruckParameter>& estimated,
                                   const ParameterVector& initial, const NoiseDeviations& sigma) {
  const std::string text = estimator.dump();
  const SpecReader r(text, "estimator");
  StudySpec spec;
  spec.estimated = estimated;
  spec.initial = initial;
  spec.sigma = sigma;
  try {
    return ParseEstimator(r, estimator, spec, sigma);
  } catch (const InputError& error) {
    throw OptionError(error.message());
  }
}

void SelectStudySeeds(StudySpec* spec, long long from, long long to) {
  if (spec->data.empty() || !spec->data.front().constructed) {
    throw OptionError("--seeds applies to a spec of constructed data, not to one of logs");
  }
  if (from < 0 || to < from) {
    throw OptionError("--seeds A..B needs 0 <= A <= B, not " + std::to_string(from) + ".." +
                      std::to_string(to));
  }
  if (static_cast<double>(to - from + 1) * static_cast<double>(spec->estimators.size()) >
      static_cast<double>(kMaxRuns)) {
    throw OptionError("--seeds " + std::to_string(from) + ".." + std::to_string(to) +
                      " asks for more than 1e6 runs");
  }
  spec->data.clear();
  for (long long s = from; s <= to; ++s) {
    StudyData d;
    d.constructed = true;
    d.seed = static_cast<std::uint64_t>(s);
    d.label = "seed=" + std::to_string(s);
    spec->data.push_back(d);
  }
}

void SelectStudyEstimators(StudySpec* spec, const std::vector<std::string>& names) {
  std::string known;
  for (const StudyEstimator& e : spec->estimators) known += (known.empty() ? "" : ", ") + e.name;
  for (const std::string& name : names) {
    const bool found = std::any_of(spec->estimators.begin(), spec->estimators.end(),
                                   [&](const StudyEstimator& e) { return e.name == name; });
    if (!found) {
      throw OptionError("--estimators names '" + name + "', which the spec does not have (" +
                        known + ")");
    }
  }
  if (names.empty()) throw OptionError("--estimators is empty");
  std::vector<StudyEstimator> kept;
  for (StudyEstimator& e : spec->estimators) {
    if (std::find(names.begin(), names.end(), e.name) != names.end()) kept.push_back(std::move(e));
  }
  spec->estimators = std::move(kept);
}

void CheckStudySize(const StudySpec& spec) {
  if (spec.runs() > kMaxRuns) throw OptionError("the study has more than 1e6 runs");
  if (spec.runs() == 0) throw OptionError("the study has no run");
}

MeasurementLog WithoutTruth(const MeasurementLog& log) {
  MeasurementLog out;
  const std::string suffix = "_true";
  for (const std::string& name : log.names()) {
    const bool truth = name.size() > suffix.size() &&
                       name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
    if (!truth) out.AddColumn(name, log.Column(name));
  }
  out.set_source(log.source());
  return out;
}

bool CheckReportedCovariance(const ParameterMatrix& covariance, std::string* why) {
  if (covariance.rows() != covariance.cols()) {
    if (why) *why = "the covariance is not square";
    return false;
  }
  double largest = 0.0;
  for (int a = 0; a < covariance.rows(); ++a) {
    for (int b = 0; b < covariance.cols(); ++b) {
      const double x = covariance(a, b);
      if (std::isinf(x)) {
        if (why) *why = "an entry is infinite (NaN marks an unavailable covariance)";
        return false;
      }
      if (std::isfinite(x)) largest = std::max(largest, std::abs(x));
    }
  }
  for (int a = 0; a < covariance.rows(); ++a) {
    for (int b = a + 1; b < covariance.cols(); ++b) {
      const double d = std::abs(covariance(a, b) - covariance(b, a));
      if (d > kCovarianceSymmetryTolerance * largest) {
        if (why) {
          *why = "the covariance is not symmetric (entries (" + std::to_string(a) + ", " +
                 std::to_string(b) + ") and (" + std::to_string(b) + ", " + std::to_string(a) +
                 ") differ)";
        }
        return false;
      }
    }
  }
  return true;
}

StudySpec ReadStudySpec(const std::filesystem::path& path) {
  return ParseStudySpec(ReadWholeFile(path), path);
}

RunScore ScoreRun(const MheResult& result, const ParameterVector& truth) {
  RunScore score;
  const int np = static_cast<int>(truth.size());
  const std::size_t count = result.samples.size();
  score.steps = static_cast<int>(count);
  score.failed_steps = result.failed_steps;
  score.total_time_us = result.total_time_us;
  const TimeStatistics times = StepTimeStatistics(result);
  score.step_time_median_us = times.median;
  score.step_time_p90_us = times.p90;
  score.step_time_max_us = times.max;
  score.final_error.assign(np, kNaN);
  score.final_std.assign(np, kNaN);
  score.mean_error_last_third.assign(np, kNaN);
  score.rmse_last_third.assign(np, kNaN);
  if (count == 0) {
    score.status = "failed";
    score.message = "no samples";
    return score;
  }
  if (result.failed_steps == static_cast<int>(count)) {
    score.status = "failed";
    score.message = result.first_failure;
  }
  auto nees = [&](const MheSample& s) {
    const ParameterVector e = s.estimate - truth;
    ParameterMatrix p = s.covariance;
    if (p.rows() != np || !p.allFinite()) return kNaN;
    const Eigen::LDLT<ParameterMatrix> ldlt(p);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0.0).all()) return kNaN;
    return e.dot(ldlt.solve(e));
  };
  const MheSample& last = result.samples.back();
  bool within = true;
  for (int j = 0; j < np; ++j) {
    score.final_error[j] = last.estimate(j) - truth(j);
    score.final_std[j] = last.deviation(j);
    within = within && std::abs(score.final_error[j]) <= 3.0 * last.deviation(j);
  }
  score.within_3sigma = within;
  const std::size_t from = 2 * count / 3;
  double nees_sum = 0.0;
  int nees_count = 0, covered = 0, pairs = 0;
  for (int j = 0; j < np; ++j) {
    double sum = 0.0, squares = 0.0;
    for (std::size_t k = from; k < count; ++k) {
      const double e = result.samples[k].estimate(j) - truth(j);
      sum += e;
      squares += e * e;
    }
    score.mean_error_last_third[j] = sum / static_cast<double>(count - from);
    score.rmse_last_third[j] = std::sqrt(squares / static_cast<double>(count - from));
  }
  for (std::size_t k = from; k < count; ++k) {
    const MheSample& s = result.samples[k];
    const double n = nees(s);
    if (std::isfinite(n)) {
      nees_sum += n;
      ++nees_count;
    }
    for (int j = 0; j < np; ++j) {
      ++pairs;
      if (std::abs(s.estimate(j) - truth(j)) <= 2.0 * s.deviation(j)) ++covered;
    }
  }
  score.nees_last_third = nees_count > 0 ? nees_sum / nees_count : kNaN;
  score.coverage_2sigma = pairs > 0 ? static_cast<double>(covered) / pairs : kNaN;
  // The trace: kTraceSamples points at equal steps through the samples.
  score.trace_error.assign(np, {});
  for (int i = 0; i < kTraceSamples; ++i) {
    const std::size_t k = std::min(count - 1, (count - 1) * static_cast<std::size_t>(i) /
                                                  static_cast<std::size_t>(kTraceSamples - 1));
    score.trace_t.push_back(result.samples[k].t);
    for (int j = 0; j < np; ++j)
      score.trace_error[j].push_back(result.samples[k].estimate(j) - truth(j));
    score.trace_nees.push_back(nees(result.samples[k]));
  }
  return score;
}

namespace {

// "NAME=VAL,..." of the estimated parameters' values, 17 significant digits (they read back to the
// same bits).
std::string NamedList(const std::vector<std::pair<std::string, double>>& values) {
  std::string out;
  for (const auto& [name, value] : values) {
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    out += (out.empty() ? "" : ",") + name + "=" + buffer;
  }
  return out;
}

std::string ReadText(const std::filesystem::path& path, std::size_t limit) {
  std::ifstream in(path, std::ios::binary);
  std::string text(limit, '\0');
  in.read(text.data(), static_cast<std::streamsize>(limit));
  text.resize(static_cast<std::size_t>(in.gcount()));
  return text;
}

// A command's standard error kept per run, at most this much (the start of it).
constexpr std::size_t kMaxStderrBytes = 1 << 20;

// Spawns argv (no shell; stderr into `stderr_path`) and waits for it, killing it past `timeout`
// seconds (0: none). Returns the wait status; throws if it cannot start or timed out.
int Spawn(std::vector<std::string> args, const std::filesystem::path& stderr_path, double timeout) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  pid_t pid;
  const int started = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (started != 0) {
    throw std::runtime_error("cannot start '" + args[0] + "' (" + std::strerror(started) +
                             "; a bare name is looked up in the spec's folder, then on the PATH)");
  }
  int status = 0;
  if (timeout <= 0.0) {
    waitpid(pid, &status, 0);
    return status;
  }
  // Polled every millisecond at most (the wait adds no more than that to the measured time).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  auto pause = std::chrono::microseconds(50);
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      throw std::runtime_error("'" + args[0] + "' was killed after the timeout of " +
                               std::to_string(timeout) + " s");
    }
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(1000));
  }
  return status;
}

// Reads a command's estimates CSV: t, each name, std_<name>, and cov_<a>_<b> for a ≤ b (all or
// none; without them the covariance is diag(std²)).
MheResult ReadCommandEstimates(const std::filesystem::path& out, const StudySpec& spec) {
  const int np = static_cast<int>(spec.estimated.size());
  std::vector<std::string> columns = {"t"};
  for (TruckParameter p : spec.estimated) {
    columns.push_back(ParameterName(p));
    columns.push_back(std::string("std_") + ParameterName(p));
  }
  const MeasurementLog estimates = ReadLog(out, columns);
  std::vector<std::string> missing;
  int present = 0;
  for (int a = 0; a < np; ++a) {
    for (int b = a; b < np; ++b) {
      const std::string name = CovarianceColumnName(spec.estimated[a], spec.estimated[b]);
      if (estimates.Has(name)) {
        ++present;
      } else {
        missing.push_back(name);
      }
    }
  }
  if (present > 0 && !missing.empty()) {
    throw InputError(out.string(), 0, 0,
                     "the estimates have some covariance columns but not " + missing.front() +
                         " (write every cov_<a>_<b>, a <= b in the order of {estimate}, or none)");
  }
  MheResult result;
  for (std::size_t k = 0; k < estimates.rows(); ++k) {
    MheSample s;
    s.t = estimates.Column("t")[k];
    s.estimate.resize(np);
    s.deviation.resize(np);
    s.covariance.resize(np, np);
    for (int a = 0; a < np; ++a) {
      s.estimate(a) = estimates.Column(ParameterName(spec.estimated[a]))[k];
      s.deviation(a) = estimates.Column(std::string("std_") + ParameterName(spec.estimated[a]))[k];
    }
    if (present > 0) {
      for (int a = 0; a < np; ++a) {
        for (int b = a; b < np; ++b) {
          s.covariance(a, b) = s.covariance(b, a) =
              estimates.Column(CovarianceColumnName(spec.estimated[a], spec.estimated[b]))[k];
        }
      }
      s.deviation = s.covariance.diagonal().cwiseSqrt();
    } else {
      s.covariance = s.deviation.cwiseAbs2().asDiagonal();
    }
    s.status = SolverStatus::kConverged;
    result.samples.push_back(s);
  }
  return result;
}

// Runs an external estimator: writes the run's log (without the truth) and truck, spawns the
// program (no shell) with its standard error into a file, and reads its CSV. The time of every
// sample is the process's wall time (start-up included) over the rows it wrote.
MheResult RunCommand(const StudyEstimator& estimator, const StudyRunInput& input,
                     const std::filesystem::path& scratch, std::string* stderr_text) {
  const StudySpec& spec = *input.spec;
  const std::string run = "run" + std::to_string(input.index);
  const std::filesystem::path data = scratch / (run + "_data.csv");
  const std::filesystem::path truck = scratch / (run + "_truck.json");
  const std::filesystem::path out = scratch / (run + "_estimates.csv");
  const std::filesystem::path errors = scratch / (run + ".stderr");
  WriteLog(data, input.log,
           {"the data set of study run " + std::to_string(input.index) +
            " (without its truth columns)"});
  WriteTruck(truck, spec.truck);
  std::string names;
  std::vector<std::pair<std::string, double>> initial;
  for (std::size_t j = 0; j < spec.estimated.size(); ++j) {
    names += (names.empty() ? "" : ",") + std::string(ParameterName(spec.estimated[j]));
    initial.emplace_back(ParameterName(spec.estimated[j]), spec.initial(static_cast<int>(j)));
  }
  const std::string sigma = NamedList({{"s", spec.sigma.s},
                                       {"v", spec.sigma.v},
                                       {"tau", spec.sigma.tau},
                                       {"theta", spec.sigma.theta}});
  const std::vector<std::pair<std::string, std::string>> fields = {
      {"{data}", data.string()},
      {"{out}", out.string()},
      {"{estimate}", names},
      {"{init}", NamedList(initial)},
      {"{truck}", truck.string()},
      {"{sigma}", sigma},
      {"{seed}", input.seed ? std::to_string(*input.seed) : std::string("none")}};
  std::vector<std::string> args;
  for (std::string a : estimator.command) {
    for (const auto& [key, value] : fields) {
      for (std::size_t at = a.find(key); at != std::string::npos;
           at = a.find(key, at + value.size())) {
        a.replace(at, key.size(), value);
      }
    }
    args.push_back(a);
  }
  const auto begin = std::chrono::steady_clock::now();
  int status = 0;
  try {
    status = Spawn(args, errors, estimator.timeout);
  } catch (...) {
    *stderr_text = ReadText(errors, kMaxStderrBytes);
    throw;
  }
  const double elapsed =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
  *stderr_text = ReadText(errors, kMaxStderrBytes);
  std::error_code ignored;
  std::filesystem::remove(errors, ignored);
  std::filesystem::remove(data, ignored);
  std::filesystem::remove(truck, ignored);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::filesystem::remove(out, ignored);
    const std::string how = WIFSIGNALED(status)
                                ? "was killed by signal " + std::to_string(WTERMSIG(status))
                                : "exited with status " + std::to_string(WEXITSTATUS(status));
    throw std::runtime_error("'" + args[0] + "' " + how +
                             (stderr_text->empty() ? "" : " (its stderr: runs/<n>.stderr)"));
  }
  MheResult result = ReadCommandEstimates(out, spec);
  std::filesystem::remove(out, ignored);
  result.total_time_us = elapsed;
  for (MheSample& s : result.samples) {
    s.step_time_us = elapsed / static_cast<double>(result.samples.size());
  }
  return result;
}

}  // namespace

RunScore RunOneStudyRun(const StudySpec& spec, std::size_t index,
                        const std::filesystem::path& scratch) {
  const std::size_t ne = spec.estimators.size();
  const StudyData& data = spec.data[index / ne];
  const StudyEstimator& estimator = spec.estimators[index % ne];
  const int np = static_cast<int>(spec.estimated.size());
  ParameterVector truth(np);
  const models::TruckParams truth_truck = spec.TruthTruck();
  for (int j = 0; j < np; ++j) truth(j) = ParameterField(truth_truck, spec.estimated[j]);
  RunScore score;
  std::string stderr_text;
  try {
    MeasurementLog log;
    if (data.constructed) {
      ConstructOptions options = spec.construct;
      options.seed = data.seed;
      log = ConstructData(truth_truck, options);
    } else {
      log = ReadLog(data.log, kTruckEstimationColumns);
    }
    const auto begin = std::chrono::steady_clock::now();
    MheResult result;
    if (estimator.method == "command" || estimator.in_process) {
      StudyRunInput input;
      input.index = index;
      input.spec = &spec;
      input.log = WithoutTruth(log);
      if (data.constructed) input.seed = data.seed;
      result = estimator.in_process ? estimator.in_process(input)
                                    : RunCommand(estimator, input, scratch, &stderr_text);
    } else {
      result = RunEstimator(estimator.config, log, spec.truck.params);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    if (estimator.timeout > 0.0 && seconds > estimator.timeout) {
      throw std::runtime_error("the run took " + std::to_string(seconds) +
                               " s, past the timeout of " + std::to_string(estimator.timeout) +
                               " s");
    }
    score = ScoreRun(result, truth);
  } catch (const std::exception& error) {
    score = RunScore();
    score.status = "error";
    score.message = error.what();
    if (const auto* failure = dynamic_cast<const EstimatorFailure*>(&error)) {
      stderr_text = failure->details();
    }
    score.final_error.assign(np, kNaN);
    score.final_std.assign(np, kNaN);
    score.mean_error_last_third.assign(np, kNaN);
    score.rmse_last_third.assign(np, kNaN);
    score.nees_last_third = score.coverage_2sigma = kNaN;
  }
  score.index = index;
  score.estimator = estimator.name;
  score.data = data.label;
  score.stderr_text = std::move(stderr_text);
  return score;
}

std::vector<RunScore> RunStudy(
    const StudySpec& spec, int threads, const std::filesystem::path& scratch,
    const std::function<void(std::size_t, std::size_t, const RunScore&)>& progress) {
  const std::size_t runs = spec.runs();
  std::vector<RunScore> scores(runs);
  std::atomic<std::size_t> next{0};
  std::size_t done = 0;
  std::mutex mutex;
  auto worker = [&] {
    for (std::size_t i = next++; i < runs; i = next++) {
      RunScore score = RunOneStudyRun(spec, i, scratch);
      const std::lock_guard<std::mutex> lock(mutex);
      scores[i] = std::move(score);
      ++done;
      if (progress) progress(done, runs, scores[i]);
    }
  };
  const int count = WorkerThreads(threads, runs);
  std::vector<std::thread> pool;
  for (int i = 1; i < count; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return scores;
}

namespace {

std::string CsvNumber(double value) {
  if (!std::isfinite(value)) return "nan";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

// A text field of runs.csv: no separator, line break or quote.
std::string CsvText(std::string text) {
  for (char& c : text) {
    if (c == ',' || c == '\n' || c == '\r' || c == '"') c = ';';
  }
  return text;
}

json JsonValue(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

json MeanObject(const std::vector<double>& values) {
  double mean, half;
  MeanWithInterval(values, &mean, &half);
  return {{"mean", JsonValue(mean)}, {"ci95", JsonValue(half)}};
}

}  // namespace

std::string FormatStudyRuns(const StudySpec& spec, const std::vector<RunScore>& scores) {
  std::ostringstream csv;
  csv << "run,estimator,data,status";
  const std::vector<std::string> per = {"final_error_", "final_std_", "mean_error_last_third_",
                                        "rmse_last_third_"};
  for (const std::string& prefix : per) {
    for (TruckParameter p : spec.estimated) csv << ',' << prefix << ParameterName(p);
  }
  csv << ",nees_last_third,coverage_2sigma,within_3sigma,steps,failed_steps,message,"
         "step_time_median_us,step_time_p90_us,step_time_max_us,total_time_us\n";
  for (const RunScore& s : scores) {
    csv << s.index << ',' << CsvText(s.estimator) << ',' << CsvText(s.data) << ',' << s.status;
    for (const auto* values :
         {&s.final_error, &s.final_std, &s.mean_error_last_third, &s.rmse_last_third}) {
      for (double v : *values) csv << ',' << CsvNumber(v);
    }
    csv << ',' << CsvNumber(s.nees_last_third) << ',' << CsvNumber(s.coverage_2sigma) << ','
        << (s.within_3sigma ? 1 : 0) << ',' << s.steps << ',' << s.failed_steps << ','
        << CsvText(s.message) << ',' << CsvNumber(s.step_time_median_us) << ','
        << CsvNumber(s.step_time_p90_us) << ',' << CsvNumber(s.step_time_max_us) << ','
        << CsvNumber(s.total_time_us) << '\n';
  }
  return csv.str();
}

nlohmann::json SummarizeStudy(const StudySpec& spec, const std::vector<RunScore>& scores,
                              std::vector<EstimatorDigest>* digests_out) {
  json estimators = json::object();
  const int np = static_cast<int>(spec.estimated.size());
  std::vector<EstimatorDigest> digests(spec.estimators.size());
  for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
    EstimatorDigest& d = digests[e];
    int within = 0;
    std::vector<double> nees, coverage, time;
    std::vector<std::vector<double>> final_error(np), abs_error(np), final_std(np), rmse(np);
    for (const RunScore& s : scores) {
      if (s.estimator != spec.estimators[e].name) continue;
      ++d.runs;
      if (s.status != "ok") {
        if (d.first_message.empty()) d.first_message = s.status + ": " + s.message;
        continue;
      }
      d.ok.push_back(&s);
      within += s.within_3sigma ? 1 : 0;
      nees.push_back(s.nees_last_third);
      coverage.push_back(s.coverage_2sigma);
      time.push_back(s.step_time_median_us);
      for (int j = 0; j < np; ++j) {
        final_error[j].push_back(s.final_error[j]);
        abs_error[j].push_back(std::abs(s.final_error[j]));
        final_std[j].push_back(s.final_std[j]);
        rmse[j].push_back(s.rmse_last_third[j]);
      }
    }
    json object = {
        {"method", spec.estimators[e].method}, {"runs", d.runs}, {"ok_runs", d.ok.size()}};
    for (const auto& [key, values] : {std::pair{"final_error", &final_error},
                                      {"abs_final_error", &abs_error},
                                      {"final_std", &final_std},
                                      {"rmse_last_third", &rmse}}) {
      json per = json::object();
      for (int j = 0; j < np; ++j) per[ParameterName(spec.estimated[j])] = MeanObject((*values)[j]);
      object[key] = per;
    }
    object["nees_last_third"] = MeanObject(nees);
    object["coverage_2sigma"] = MeanObject(coverage);
    object["step_time_median_us"] = MeanObject(time);
    double mean, half;
    MeanWithInterval(nees, &mean, &half);
    const int count = static_cast<int>(nees.size());
    if (count > 0) {
      AverageNeesBand(np, count, &d.band_low, &d.band_high);
      d.nees_average = mean;
    }
    d.within_fraction = d.ok.empty() ? kNaN : static_cast<double>(within) / d.ok.size();
    object["nees_band"] = {
        {"dof", np},
        {"runs", count},
        {"low", JsonValue(d.band_low)},
        {"high", JsonValue(d.band_high)},
        {"average_nees_last_third", JsonValue(d.nees_average)},
        {"inside", d.nees_average >= d.band_low && d.nees_average <= d.band_high}};
    object["within_3sigma_fraction"] = JsonValue(d.within_fraction);
    if (!d.first_message.empty()) object["first_failure"] = d.first_message;
    estimators[spec.estimators[e].name] = object;
  }
  if (digests_out != nullptr) *digests_out = std::move(digests);
  return estimators;
}

double ChiSquareQuantile(double dof, double z) {
  const double c = 2.0 / (9.0 * dof);
  return dof * std::pow(std::max(0.0, 1.0 - c + z * std::sqrt(c)), 3);
}

void AverageNeesBand(int dof, int count, double* low, double* high) {
  constexpr double kZ975 = 1.959963984540054;
  const double total = static_cast<double>(dof) * count;
  *low = ChiSquareQuantile(total, -kZ975) / count;
  *high = ChiSquareQuantile(total, kZ975) / count;
}

void MeanWithInterval(const std::vector<double>& values, double* mean, double* half_width) {
  std::vector<double> finite;
  for (double v : values) {
    if (std::isfinite(v)) finite.push_back(v);
  }
  *mean = *half_width = kNaN;
  if (finite.empty()) return;
  double sum = 0.0;
  for (double v : finite) sum += v;
  *mean = sum / finite.size();
  if (finite.size() < 2) return;
  double squares = 0.0;
  for (double v : finite) squares += (v - *mean) * (v - *mean);
  const double sd = std::sqrt(squares / (finite.size() - 1));
  // Student t 97.5 % quantiles for 1..30 degrees of freedom, then the normal's.
  static const double kT[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                              2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                              2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                              2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  const std::size_t dof = finite.size() - 1;
  const double t = dof <= 30 ? kT[dof - 1] : 1.96;
  *half_width = t * sd / std::sqrt(static_cast<double>(finite.size()));
}

double Quantile(std::vector<double> values, double q) {
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double x) { return !std::isfinite(x); }),
      values.end());
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const std::size_t rank =
      std::min(values.size() - 1, static_cast<std::size_t>(std::ceil(q * values.size())) - 1);
  return values[q <= 0.0 ? 0 : rank];
}

}  // namespace longhaul
