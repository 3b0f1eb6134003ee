// Bindings of estimation/: every estimator over a whole log (`estimate`: the MHE and the
// baselines of estimation/baseline_estimators.h) and the study runner (estimation/study.h), with
// estimators written in Python run in process and scored as the built-in ones.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <stdlib.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include "estimation/baseline_estimators.h"
#include "estimation/innovation_check.h"
#include "estimation/mhe_runner.h"
#include "estimation/study.h"
#include "formats/errors.h"
#include "python/common.h"

namespace longhaul::python {
namespace {

using namespace pybind11::literals;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// {name: value} of the estimated parameters.
py::dict Named(const std::vector<TruckParameter>& estimated, const ParameterVector& values) {
  py::dict out;
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    out[ParameterName(estimated[j])] = values(static_cast<int>(j));
  }
  return out;
}

// {"cov_<a>_<b>": value} for a ≤ b in the order of `estimated` (docs/formats.md).
py::dict CovarianceKeys(const std::vector<TruckParameter>& estimated, const ParameterMatrix& p) {
  py::dict out;
  const int np = static_cast<int>(estimated.size());
  for (int a = 0; a < np; ++a) {
    for (int b = a; b < np; ++b) {
      out[py::str(CovarianceColumnName(estimated[a], estimated[b]))] =
          p.rows() == np ? p(a, b) : kNaN;
    }
  }
  return out;
}

// The arrays of a result: one row per output sample, no per-row Python work.
py::dict ResultArrays(const MheResult& result, const std::vector<TruckParameter>& estimated) {
  const auto k = static_cast<py::ssize_t>(result.samples.size());
  const auto np = static_cast<py::ssize_t>(estimated.size());
  py::array_t<double> t(k), estimates({k, np}), deviation({k, np}), covariance({k, np, np}),
      step_time(k);
  py::array_t<bool> failed(k);
  auto tv = t.mutable_unchecked<1>();
  auto ev = estimates.mutable_unchecked<2>();
  auto dv = deviation.mutable_unchecked<2>();
  auto cv = covariance.mutable_unchecked<3>();
  auto sv = step_time.mutable_unchecked<1>();
  auto fv = failed.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < k; ++i) {
    const MheSample& s = result.samples[static_cast<std::size_t>(i)];
    tv(i) = s.t;
    sv(i) = s.step_time_us;
    fv(i) = !(s.status == SolverStatus::kConverged || s.status == SolverStatus::kMaxIterations);
    const bool has_covariance = s.covariance.rows() == np && s.covariance.cols() == np;
    for (py::ssize_t a = 0; a < np; ++a) {
      ev(i, a) = s.estimate(a);
      dv(i, a) = s.deviation.size() == np ? s.deviation(a) : kNaN;
      for (py::ssize_t b = 0; b < np; ++b) cv(i, a, b) = has_covariance ? s.covariance(a, b) : kNaN;
    }
  }
  py::dict out;
  out["names"] = Names(estimated);
  out["t"] = t;
  out["estimates"] = estimates;
  out["std"] = deviation;
  out["covariance"] = covariance;
  out["failed"] = failed;
  out["step_time_us"] = step_time;
  return out;
}

py::dict Estimate(const py::object& log_argument, const std::string& method,
                  const py::object& estimate, const py::object& init, const py::object& sigma,
                  const py::object& arrival_weight, const py::object& truck_argument,
                  const py::dict& options) {
  const std::vector<TruckParameter> estimated = AsEstimated(estimate);
  const TruckFile truck = AsTruck(truck_argument);
  const int np = static_cast<int>(estimated.size());
  ParameterVector initial(np);
  for (int j = 0; j < np; ++j) initial(j) = ParameterField(truck.params, estimated[j]);
  initial = PerParameter(init, estimated, initial, "init");
  const NoiseDeviations deviations = AsSigma(sigma);
  // The estimator as a study spec names it: the same options, checks and messages.
  nlohmann::json object = FromPython(options, "options");
  object["name"] = method;
  object["method"] = method;
  if (!arrival_weight.is_none())
    object["arrival_weight"] = FromPython(arrival_weight, "arrival_weight");
  if (method == "command" || method == "python") {
    throw OptionError("method '" + method + "' runs in a study only (longhaul.study)");
  }
  const StudyEstimator estimator = ParseStudyEstimator(object, estimated, initial, deviations);
  const LogArgument argument(log_argument, kTruckEstimationColumns);
  const MeasurementLog& log = argument.get();
  MheResult result;
  double run_time_us = 0.0;
  {
    py::gil_scoped_release release;
    const auto begin = std::chrono::steady_clock::now();
    result = RunEstimator(estimator.config, log, truck.params);
    run_time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
  }
  py::dict out = ResultArrays(result, estimated);
  py::dict summary;
  summary["method"] = method;
  summary["data"] = log.source();
  summary["steps"] = result.samples.size();
  summary["failed_steps"] = result.failed_steps;
  summary["failed_arrival_updates"] = result.failed_arrival;
  summary["total_time_us"] = result.total_time_us;
  // The library call's wall time (total_time_us and what the estimator does outside its own
  // timer: building the result, freeing its solver): the baseline of the binding's overhead.
  summary["run_time_us"] = run_time_us;
  const TimeStatistics times = StepTimeStatistics(result);
  summary["step_time_us"] =
      py::dict("median"_a = times.median, "p90"_a = times.p90, "max"_a = times.max);
  if (!result.first_failure.empty()) summary["first_failure"] = result.first_failure;
  if (!result.samples.empty()) {
    const MheSample& last = result.samples.back();
    summary["estimates"] = Named(estimated, last.estimate);
    summary["std"] = Named(estimated, last.deviation);
    summary["covariance"] = CovarianceKeys(estimated, last.covariance);
    models::TruckParams final_truck = truck.params;
    for (int j = 0; j < np; ++j) {
      if (std::isfinite(last.estimate(j)))
        ParameterField(final_truck, estimated[j]) = last.estimate(j);
    }
    const InnovationCheck check = CheckInnovations(log, final_truck, deviations);
    summary["innovation_rms_over_sigma"] = py::dict("s"_a = check.s_ratio, "v"_a = check.v_ratio);
  }
  out["summary"] = summary;
  return out;
}

// ---- Python estimators in a study --------------------------------------------------------

// A Python callable kept by the study's estimators; released with the GIL held, whichever thread
// drops the last copy.
std::shared_ptr<py::object> Hold(const py::object& callable) {
  return std::shared_ptr<py::object>(new py::object(callable), [](py::object* o) {
    py::gil_scoped_acquire gil;
    delete o;
  });
}

py::object Field(const py::handle& result, const char* name) {
  if (py::isinstance<py::dict>(result)) {
    const py::dict d = py::reinterpret_borrow<py::dict>(result);
    return d.contains(name) ? py::reinterpret_borrow<py::object>(d[name]) : py::none();
  }
  return py::hasattr(result, name) ? result.attr(name) : py::object(py::none());
}

// An array of real numbers with exactly `shape`, as float64; ValueError/TypeError otherwise.
py::array_t<double> Shaped(const py::handle& value, const std::vector<py::ssize_t>& shape,
                           const std::string& what) {
  py::array array = py::array::ensure(value);
  if (!array) throw py::type_error(what + " is not an array of numbers");
  const char kind = array.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    throw py::type_error(what + " has dtype " + std::string(py::str(array.dtype())) +
                         ", not a real number type");
  }
  std::vector<py::ssize_t> given(array.shape(), array.shape() + array.ndim());
  if (given != shape) {
    std::string expected, got;
    for (py::ssize_t n : shape) expected += (expected.empty() ? "" : ", ") + std::to_string(n);
    for (py::ssize_t n : given) got += (got.empty() ? "" : ", ") + std::to_string(n);
    throw py::value_error(what + " has shape (" + got + "), expected (" + expected + ")");
  }
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(array);
}

// The result a Python estimator returns (a dict or an object with t, estimates and covariance,
// or std instead of covariance) as the study scores it.
MheResult ResultFromPython(const py::handle& returned, int np) {
  const py::object t_value = Field(returned, "t");
  if (t_value.is_none())
    throw py::value_error(
        "the result has no 't' (a dict or an object with t, estimates, covariance)");
  const std::vector<double> t = RealVector(t_value, "t");
  const auto k = static_cast<py::ssize_t>(t.size());
  if (k == 0) throw py::value_error("the result has no rows (t is empty)");
  const py::object e_value = Field(returned, "estimates");
  if (e_value.is_none()) throw py::value_error("the result has no 'estimates'");
  const py::array_t<double> estimates = Shaped(e_value, {k, np}, "estimates");
  const py::object c_value = Field(returned, "covariance");
  const py::object s_value = Field(returned, "std");
  if (c_value.is_none() && s_value.is_none()) {
    throw py::value_error("the result has neither 'covariance' (K, n, n) nor 'std' (K, n)");
  }
  py::array_t<double> covariance, deviation;
  if (!c_value.is_none()) {
    covariance = Shaped(c_value, {k, np, np}, "covariance");
  } else {
    deviation = Shaped(s_value, {k, np}, "std");
  }
  MheResult result;
  result.samples.resize(static_cast<std::size_t>(k));
  const auto ev = estimates.unchecked<2>();
  for (py::ssize_t i = 0; i < k; ++i) {
    MheSample& s = result.samples[static_cast<std::size_t>(i)];
    if (!std::isfinite(t[static_cast<std::size_t>(i)])) {
      throw py::value_error("t[" + std::to_string(i) + "] is not finite");
    }
    s.t = t[static_cast<std::size_t>(i)];
    s.estimate.resize(np);
    s.covariance.resize(np, np);
    for (int a = 0; a < np; ++a) {
      s.estimate(a) = ev(i, a);
      if (!std::isfinite(s.estimate(a))) {
        throw py::value_error("estimates[" + std::to_string(i) + ", " + std::to_string(a) +
                              "] is not finite");
      }
    }
    if (!c_value.is_none()) {
      const auto cv = covariance.unchecked<3>();
      for (int a = 0; a < np; ++a) {
        for (int b = 0; b < np; ++b) s.covariance(a, b) = cv(i, a, b);
      }
    } else {
      const auto dv = deviation.unchecked<2>();
      s.covariance.setZero();
      for (int a = 0; a < np; ++a) s.covariance(a, a) = dv(i, a) * dv(i, a);
    }
    std::string why;
    if (!CheckReportedCovariance(s.covariance, &why)) {
      throw py::value_error("covariance at row " + std::to_string(i) + ": " + why);
    }
    s.deviation = s.covariance.diagonal().cwiseSqrt();
    s.status = SolverStatus::kConverged;
  }
  return result;
}

std::string PythonErrorText(py::error_already_set& error, std::string* traceback) {
  const std::string type = py::str(error.type().attr("__name__"));
  const std::string message = py::str(error.value());
  try {
    const py::list lines =
        py::module_::import("traceback")
            .attr("format_exception")(error.type(), error.value(), error.trace());
    for (const py::handle line : lines) *traceback += line.cast<std::string>();
  } catch (py::error_already_set&) {
    *traceback = type + ": " + message + "\n";
  }
  std::string one_line = type + ": " + message;
  for (char& c : one_line) {
    if (c == '\n') c = ' ';
  }
  return one_line;
}

MheResult CallPython(const std::shared_ptr<py::object>& callable, const StudyRunInput& input) {
  py::gil_scoped_acquire gil;
  const StudySpec& spec = *input.spec;
  const int np = static_cast<int>(spec.estimated.size());
  const auto begin = std::chrono::steady_clock::now();
  try {
    py::dict log;
    for (const std::string& name : input.log.names())
      log[py::str(name)] = Copy(input.log.Column(name));
    py::dict sigma("s"_a = spec.sigma.s, "v"_a = spec.sigma.v, "tau"_a = spec.sigma.tau,
                   "theta"_a = spec.sigma.theta);
    py::object seed = py::none();
    if (input.seed) seed = py::int_(*input.seed);
    const py::object returned = (*callable)(
        log, "estimate"_a = Names(spec.estimated), "init"_a = Named(spec.estimated, spec.initial),
        "truck"_a = spec.truck, "sigma"_a = sigma, "seed"_a = seed);
    MheResult result = ResultFromPython(returned, np);
    const double elapsed =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
    result.total_time_us = elapsed;
    for (MheSample& s : result.samples)
      s.step_time_us = elapsed / static_cast<double>(result.samples.size());
    return result;
  } catch (py::error_already_set& error) {
    std::string traceback;
    const std::string message = PythonErrorText(error, &traceback);
    throw EstimatorFailure("the estimator raised " + message, traceback);
  } catch (const py::builtin_exception& error) {
    throw EstimatorFailure(std::string("the estimator's result: ") + error.what(), "");
  }
}

// Text that need not be UTF-8 (a command's stderr), invalid bytes replaced.
py::str Text(const std::string& text) {
  return py::reinterpret_steal<py::str>(
      PyUnicode_DecodeUTF8(text.data(), static_cast<Py_ssize_t>(text.size()), "replace"));
}

py::dict Study(const std::string& text, const std::string& source, const py::dict& estimators,
               int threads, const py::object& seeds, const py::object& select) {
  StudySpec spec = ParseStudySpec(text, source);
  if (!seeds.is_none()) {
    const auto range = seeds.cast<std::pair<long long, long long>>();
    SelectStudySeeds(&spec, range.first, range.second);
  }
  if (!select.is_none()) SelectStudyEstimators(&spec, select.cast<std::vector<std::string>>());
  for (const auto& [key, value] : estimators) {
    const std::string name = py::str(key);
    if (!PyCallable_Check(value.ptr())) {
      throw py::type_error("estimators['" + name + "'] is not callable");
    }
    for (const StudyEstimator& e : spec.estimators) {
      if (e.name == name) throw OptionError("two estimators are named '" + name + "'");
    }
    StudyEstimator e;
    e.name = name;
    e.method = "python";
    const std::shared_ptr<py::object> held = Hold(py::reinterpret_borrow<py::object>(value));
    e.in_process = [held](const StudyRunInput& input) { return CallPython(held, input); };
    spec.estimators.push_back(std::move(e));
  }
  CheckStudySize(spec);
  std::string pattern = (std::filesystem::temp_directory_path() / "longhaul-py-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr)
    throw std::runtime_error("cannot create a scratch folder");
  const std::filesystem::path scratch(pattern);
  std::vector<RunScore> scores;
  {
    py::gil_scoped_release release;
    scores = RunStudy(spec, threads, scratch);
    std::error_code ignored;
    std::filesystem::remove_all(scratch, ignored);
  }
  py::dict stderr_texts;
  for (const RunScore& s : scores) {
    if (!s.stderr_text.empty()) stderr_texts[py::int_(s.index)] = Text(s.stderr_text);
  }
  py::dict out;
  out["runs_csv"] = Text(FormatStudyRuns(spec, scores));
  // summary.json's object, as `longhaul study` writes it (but its wall time and spec path).
  nlohmann::json summary = {{"runs", scores.size()},
                            {"threads", threads},
                            {"mpi_ranks", 1},
                            {"estimate", nlohmann::json::array()},
                            {"estimators", SummarizeStudy(spec, scores)}};
  for (TruckParameter p : spec.estimated) summary["estimate"].push_back(ParameterName(p));
  out["summary"] = ToPython(summary);
  out["stderr"] = stderr_texts;
  out["estimate"] = Names(spec.estimated);
  return out;
}

}  // namespace

void BindEstimation(py::module_& m) {
  m.def("_estimate", &Estimate, py::arg("log"), py::arg("method"), py::arg("estimate"),
        py::arg("init"), py::arg("sigma"), py::arg("arrival_weight"), py::arg("truck"),
        py::arg("options"));
  m.def("_study", &Study, py::arg("text"), py::arg("source"), py::arg("estimators"),
        py::arg("threads"), py::arg("seeds"), py::arg("select"));
}

}  // namespace longhaul::python
