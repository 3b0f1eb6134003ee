#include "estimation/study.h"

#include <spawn.h>
#include <sys/wait.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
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
  r.AllowOnly(e, keys, where);
  if (out.method == "command") {
    if (!e.contains("command") || !e["command"].is_array() || e["command"].empty()) {
      r.Fail(SpecReader::Quoted(out.name), where + " needs 'command': [program, arguments...]");
    }
    for (const json& a : e["command"]) out.command.push_back(r.String(a, "command"));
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
  NoiseDeviations sigma;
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

// Runs an external estimator: writes the log if it is constructed, spawns the program (no shell)
// and reads its CSV (t, each name, std_<name>).
MheResult RunCommand(const StudyEstimator& estimator, const StudySpec& spec,
                     const MeasurementLog& log, const std::filesystem::path& log_path,
                     const std::filesystem::path& scratch, std::size_t index) {
  std::filesystem::path data = log_path;
  if (data.empty()) {
    data = scratch / ("run" + std::to_string(index) + "_data.csv");
    WriteLog(data, log);
  }
  const std::filesystem::path out = scratch / ("run" + std::to_string(index) + "_estimates.csv");
  std::string names;
  for (TruckParameter p : spec.estimated)
    names += (names.empty() ? "" : ",") + std::string(ParameterName(p));
  std::vector<std::string> args;
  for (std::string a : estimator.command) {
    for (const auto& [key, value] : {std::pair<std::string, std::string>{"{data}", data.string()},
                                     {"{out}", out.string()},
                                     {"{estimate}", names}}) {
      for (std::size_t at = a.find(key); at != std::string::npos;
           at = a.find(key, at + value.size())) {
        a.replace(at, key.size(), value);
      }
    }
    args.push_back(a);
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto begin = std::chrono::steady_clock::now();
  pid_t pid;
  if (posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) {
    throw std::runtime_error("cannot start '" + args[0] + "'");
  }
  int status = 0;
  waitpid(pid, &status, 0);
  const double elapsed =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("'" + args[0] + "' exited with status " +
                             std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1));
  }
  std::vector<std::string> columns = {"t"};
  for (TruckParameter p : spec.estimated) {
    columns.push_back(ParameterName(p));
    columns.push_back(std::string("std_") + ParameterName(p));
  }
  const MeasurementLog estimates = ReadLog(out, columns);
  const int np = static_cast<int>(spec.estimated.size());
  MheResult result;
  result.total_time_us = elapsed;
  for (std::size_t k = 0; k < estimates.rows(); ++k) {
    MheSample s;
    s.t = estimates.Column("t")[k];
    s.estimate.resize(np);
    s.deviation.resize(np);
    for (int j = 0; j < np; ++j) {
      s.estimate(j) = estimates.Column(ParameterName(spec.estimated[j]))[k];
      s.deviation(j) = estimates.Column(std::string("std_") + ParameterName(spec.estimated[j]))[k];
    }
    s.covariance = s.deviation.cwiseAbs2().asDiagonal();
    s.status = SolverStatus::kConverged;
    s.step_time_us = elapsed / static_cast<double>(estimates.rows());
    result.samples.push_back(s);
  }
  std::filesystem::remove(out);
  if (log_path.empty()) std::filesystem::remove(data);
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
  try {
    MeasurementLog log;
    if (data.constructed) {
      ConstructOptions options = spec.construct;
      options.seed = data.seed;
      log = ConstructData(truth_truck, options);
    } else {
      log = ReadLog(data.log, kTruckEstimationColumns);
    }
    const MheResult result =
        estimator.method == "command"
            ? RunCommand(estimator, spec, log,
                         data.constructed ? std::filesystem::path() : data.log, scratch, index)
            : RunEstimator(estimator.config, log, spec.truck.params);
    score = ScoreRun(result, truth);
  } catch (const std::exception& error) {
    score = RunScore();
    score.status = "error";
    score.message = error.what();
    score.final_error.assign(np, kNaN);
    score.final_std.assign(np, kNaN);
    score.mean_error_last_third.assign(np, kNaN);
    score.rmse_last_third.assign(np, kNaN);
    score.nees_last_third = score.coverage_2sigma = kNaN;
  }
  score.index = index;
  score.estimator = estimator.name;
  score.data = data.label;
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
