// What the binding files of the `longhaul` Python module share (python/README.md): conversions
// between NumPy arrays and the library's vectors with the checks a Python caller needs (dtype,
// shape, finite values), JSON objects to and from Python dicts, and the truck, road and driver
// arguments that accept a path, an object or a dict. No numerics: every computation is the
// library's.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "formats/driver_file.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "formats/truck_file.h"
#include "problems/measurement_noise.h"
#include "problems/mhe_window.h"
#include "problems/truck_parameters.h"

namespace longhaul::python {

namespace py = pybind11;

// The values of a one-dimensional array of real numbers (any integer or floating dtype) as
// doubles; TypeError naming `what` for another dtype (object, str, complex, bool) or a shape that
// is not (n,).
std::vector<double> RealVector(const py::handle& values, const std::string& what);

// A read-only NumPy view of `values`, kept alive by `owner` (no copy).
py::array_t<double> View(const std::vector<double>& values, const py::handle& owner);
// A NumPy array holding a copy of `values`.
py::array_t<double> Copy(const std::vector<double>& values);

// JSON ↔ Python objects (through Python's json module: exact for numbers, null ↔ None).
py::object ToPython(const nlohmann::json& value);
nlohmann::json FromPython(const py::handle& value, const std::string& what);

// `truck`: None (Table 6.1), a longhaul.Truck, a path (str or os.PathLike) or a dict of the truck
// file's keys. Errors as the truck file reader's.
TruckFile AsTruck(const py::handle& truck);
// `road`: a longhaul.Road, a path or a dict {s, vlim, alt[, stop]} of arrays.
Road AsRoad(const py::handle& road);
// `driver_file`: None (the defaults of `driver`), a longhaul.DriverFile, a path or a dict.
prediction::DriverFile AsDriverFile(const py::handle& driver_file, int driver);
// `log`: a longhaul.Log, a dict of arrays or anything with `columns` and `__getitem__` (a pandas
// DataFrame); built logs are checked as the log reader checks a file (ValidateLog).
MeasurementLog AsLog(const py::handle& log, const std::vector<std::string>& required);

// The same without a copy where `log` is a longhaul.Log (kept alive by the caller's argument).
class LogArgument {
 public:
  LogArgument(const py::handle& log, const std::vector<std::string>& required);
  const MeasurementLog& get() const { return *log_; }

 private:
  MeasurementLog owned_;
  const MeasurementLog* log_ = nullptr;
};

// A path argument (str or os.PathLike) as a string; TypeError otherwise.
std::string PathString(const py::handle& path, const std::string& what);
bool IsPath(const py::handle& value);

// `estimate`: a list of names or a comma-separated string → the parameters (OptionError as
// ParseParameterList).
std::vector<TruckParameter> AsEstimated(const py::handle& estimate);
// {name: value} over `estimated` (a number sets all), `fallback` elsewhere; OptionError naming
// `what` for a name not estimated or a value that is not a finite number.
ParameterVector PerParameter(const py::handle& values, const std::vector<TruckParameter>& estimated,
                             const ParameterVector& fallback, const std::string& what);
// {s, v, tau, theta} (each optional, positive) over Table 6.3.
NoiseDeviations AsSigma(const py::handle& sigma);
// The names of `estimated`.
py::list Names(const std::vector<TruckParameter>& estimated);

}  // namespace longhaul::python
