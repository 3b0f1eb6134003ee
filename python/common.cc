#include "python/common.h"

#include <cmath>

#include "formats/errors.h"

namespace longhaul::python {

std::vector<double> RealVector(const py::handle& values, const std::string& what) {
  py::array array = py::array::ensure(values);
  if (!array) {
    throw py::type_error(what + ": not an array of numbers (got " +
                         std::string(py::str(py::type::handle_of(values).attr("__name__"))) + ")");
  }
  const char kind = array.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    throw py::type_error(what + ": dtype " + std::string(py::str(array.dtype())) +
                         " is not a real number type; pass float64 values");
  }
  if (array.ndim() != 1) {
    throw py::value_error(what + ": shape " + std::string(py::str(array.attr("shape"))) +
                          " is not one-dimensional (n,)");
  }
  const auto doubles =
      py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(array);
  if (!doubles) throw py::type_error(what + ": cannot be converted to float64");
  return std::vector<double>(doubles.data(), doubles.data() + doubles.size());
}

py::array_t<double> View(const std::vector<double>& values, const py::handle& owner) {
  py::array_t<double> array({static_cast<py::ssize_t>(values.size())},
                            {static_cast<py::ssize_t>(sizeof(double))}, values.data(), owner);
  py::detail::array_proxy(array.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return array;
}

py::array_t<double> Copy(const std::vector<double>& values) {
  py::array_t<double> array(static_cast<py::ssize_t>(values.size()));
  std::copy(values.begin(), values.end(), array.mutable_data());
  return array;
}

py::object ToPython(const nlohmann::json& value) {
  return py::module_::import("json").attr("loads")(
      value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

nlohmann::json FromPython(const py::handle& value, const std::string& what) {
  std::string text;
  try {
    text = py::str(py::module_::import("json").attr("dumps")(value, py::arg("allow_nan") = false));
  } catch (py::error_already_set& error) {
    throw py::type_error(what + ": not JSON-serializable (" + std::string(error.what()) + ")");
  }
  return nlohmann::json::parse(text);
}

bool IsPath(const py::handle& value) {
  return py::isinstance<py::str>(value) ||
         py::isinstance(value, py::module_::import("os").attr("PathLike"));
}

std::string PathString(const py::handle& path, const std::string& what) {
  if (!IsPath(path)) throw py::type_error(what + ": expected a path (str or os.PathLike)");
  return py::str(py::module_::import("os").attr("fspath")(path));
}

TruckFile AsTruck(const py::handle& truck) {
  if (truck.is_none()) return DefaultTruck();
  if (py::isinstance<TruckFile>(truck)) return truck.cast<TruckFile>();
  if (IsPath(truck)) return ReadTruck(PathString(truck, "truck"));
  if (py::isinstance<py::dict>(truck)) {
    return ParseTruck(FromPython(truck, "truck").dump(), "truck (dict)");
  }
  throw py::type_error("truck: expected None, a longhaul.Truck, a path or a dict");
}

Road AsRoad(const py::handle& road) {
  if (py::isinstance<Road>(road)) return road.cast<Road>();
  if (IsPath(road)) return ReadRoad(PathString(road, "road"));
  if (py::isinstance<py::dict>(road)) {
    const py::dict d = road.cast<py::dict>();
    Road r;
    for (const char* key : {"s", "vlim", "alt"}) {
      if (!d.contains(key))
        throw py::value_error(std::string("road: the dict needs '") + key + "'");
    }
    r.s = RealVector(d["s"], "road['s']");
    r.vlim = RealVector(d["vlim"], "road['vlim']");
    r.alt = RealVector(d["alt"], "road['alt']");
    r.stop = d.contains("stop") ? RealVector(d["stop"], "road['stop']")
                                : std::vector<double>(r.s.size(), 0.0);
    if (r.vlim.size() != r.s.size() || r.alt.size() != r.s.size() || r.stop.size() != r.s.size()) {
      throw py::value_error("road: s, vlim, alt and stop must have the same length");
    }
    // Checked by the reader: the text the writer makes reads back to the same values.
    return ParseRoad(FormatRoadCsv(r), "road (dict)");
  }
  throw py::type_error("road: expected a longhaul.Road, a path or a dict of arrays");
}

prediction::DriverFile AsDriverFile(const py::handle& driver_file, int driver) {
  if (driver_file.is_none()) {
    prediction::DriverFile file;
    file.driver = driver;
    return file;
  }
  if (py::isinstance<prediction::DriverFile>(driver_file)) {
    return driver_file.cast<prediction::DriverFile>();
  }
  if (IsPath(driver_file))
    return prediction::ReadDriverFile(PathString(driver_file, "driver_file"));
  if (py::isinstance<py::dict>(driver_file)) {
    return prediction::ParseDriverFile(FromPython(driver_file, "driver_file").dump(),
                                       "driver_file (dict)");
  }
  throw py::type_error("driver_file: expected None, a longhaul.DriverFile, a path or a dict");
}

MeasurementLog AsLog(const py::handle& log, const std::vector<std::string>& required) {
  MeasurementLog out;
  if (py::isinstance<MeasurementLog>(log)) {
    const MeasurementLog& given = log.cast<const MeasurementLog&>();
    for (const std::string& name : required) given.Column(name);  // InputError if missing
    return given;
  }
  if (IsPath(log)) return ReadLog(PathString(log, "log"), required);
  py::object columns;
  if (py::isinstance<py::dict>(log)) {
    columns = py::reinterpret_borrow<py::object>(log).attr("keys")();
  } else if (py::hasattr(log, "columns")) {
    columns = log.attr("columns");
  } else {
    throw py::type_error("log: expected a longhaul.Log, a path, a dict of arrays or a DataFrame");
  }
  for (const py::handle name : columns) {
    if (!py::isinstance<py::str>(name)) throw py::type_error("log: column names must be strings");
    const std::string key = name.cast<std::string>();
    std::vector<double> values = RealVector(log[name], "log column '" + key + "'");
    if (out.names().size() > 0 && values.size() != out.rows()) {
      throw py::value_error("log: column '" + key + "' has " + std::to_string(values.size()) +
                            " values, column '" + out.names().front() + "' " +
                            std::to_string(out.rows()));
    }
    out.AddColumn(key, std::move(values));
  }
  out.set_source("log (arrays)");
  ValidateLog(out, required);
  return out;
}

LogArgument::LogArgument(const py::handle& log, const std::vector<std::string>& required) {
  if (py::isinstance<MeasurementLog>(log)) {
    log_ = &log.cast<const MeasurementLog&>();
    for (const std::string& name : required) log_->Column(name);  // InputError if missing
    return;
  }
  owned_ = AsLog(log, required);
  log_ = &owned_;
}

std::vector<TruckParameter> AsEstimated(const py::handle& estimate) {
  std::string list;
  if (py::isinstance<py::str>(estimate)) {
    list = estimate.cast<std::string>();
  } else {
    for (const py::handle name : estimate) {
      if (!py::isinstance<py::str>(name)) throw py::type_error("estimate: names must be strings");
      list += (list.empty() ? "" : ",") + name.cast<std::string>();
    }
  }
  return ParseParameterList(list);
}

namespace {

double FiniteNumber(const py::handle& value, const std::string& what) {
  if (!py::isinstance<py::float_>(value) && !py::isinstance<py::int_>(value) &&
      !py::hasattr(value, "__float__")) {
    throw py::type_error(what + ": not a number");
  }
  const double x = value.cast<double>();
  if (!std::isfinite(x)) throw OptionError(what + " must be a finite number");
  return x;
}

}  // namespace

ParameterVector PerParameter(const py::handle& values, const std::vector<TruckParameter>& estimated,
                             const ParameterVector& fallback, const std::string& what) {
  ParameterVector out = fallback;
  if (values.is_none()) return out;
  if (!py::isinstance<py::dict>(values)) {
    return out.setConstant(FiniteNumber(values, what));
  }
  for (const auto& [key, value] : values.cast<py::dict>()) {
    const std::string name = py::str(key);
    bool found = false;
    for (std::size_t j = 0; j < estimated.size(); ++j) {
      if (name == ParameterName(estimated[j])) {
        out(static_cast<int>(j)) = FiniteNumber(value, what + " " + name);
        found = true;
      }
    }
    if (!found) throw OptionError(what + " names " + name + ", which is not estimated");
  }
  return out;
}

NoiseDeviations AsSigma(const py::handle& sigma) {
  NoiseDeviations out;
  if (sigma.is_none()) return out;
  if (!py::isinstance<py::dict>(sigma)) throw py::type_error("sigma: expected {s, v, tau, theta}");
  for (const auto& [key, value] : sigma.cast<py::dict>()) {
    const std::string name = py::str(key);
    const double x = FiniteNumber(value, "sigma " + name);
    if (!(x > 0.0)) throw OptionError("sigma " + name + " must be positive");
    if (name == "s") {
      out.s = x;
    } else if (name == "v") {
      out.v = x;
    } else if (name == "tau") {
      out.tau = x;
    } else if (name == "theta") {
      out.theta = x;
    } else {
      throw OptionError("sigma: unknown key '" + name + "' (allowed: s, v, tau, theta)");
    }
  }
  return out;
}

py::list Names(const std::vector<TruckParameter>& estimated) {
  py::list names;
  for (TruckParameter p : estimated) names.append(ParameterName(p));
  return names;
}

}  // namespace longhaul::python
