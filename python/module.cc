// The `longhaul` Python module's native part (`longhaul._longhaul`): one binding file per library
// folder (formats_py.cc, problems_py.cc, estimation_py.cc, prediction_py.cc), the errors
// translated here. python/longhaul/__init__.py wraps the results as objects with named fields.
//
// Errors: InputError (bad data: a file, a log, a road; "FILE:LINE:COLUMN: ...") becomes
// longhaul.InputError, OptionError (a bad option value) longhaul.OptionError, both subclasses of
// ValueError, with the one-line message the command line prints after "longhaul: error: ";
// another failed computation (std::runtime_error) becomes RuntimeError, bad_alloc MemoryError.
#include <pybind11/pybind11.h>

#include <string>

#include "formats/errors.h"

namespace longhaul::python {

namespace py = pybind11;

void BindFormats(py::module_& m);
void BindProblems(py::module_& m);
void BindEstimation(py::module_& m);
void BindPrediction(py::module_& m);

namespace {

std::string OneLine(const char* what) {
  std::string line = what;
  for (char& c : line) {
    if (c == '\n') c = ' ';
  }
  return line;
}

}  // namespace
}  // namespace longhaul::python

PYBIND11_MODULE(_longhaul, m) {
  namespace py = pybind11;
  using longhaul::python::OneLine;
  m.doc() =
      "longhaul's library: file formats, constructed data and the plant, estimators and the "
      "study runner, prediction and its uncertainty (import longhaul, not this module).";
  static py::exception<longhaul::InputError> input_error(m, "InputError", PyExc_ValueError);
  static py::exception<longhaul::OptionError> option_error(m, "OptionError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr pointer) {
    try {
      if (pointer) std::rethrow_exception(pointer);
    } catch (const longhaul::InputError& error) {
      PyErr_SetString(input_error.ptr(), OneLine(error.what()).c_str());
    } catch (const longhaul::OptionError& error) {
      PyErr_SetString(option_error.ptr(), OneLine(error.what()).c_str());
    }
  });
  longhaul::python::BindFormats(m);
  longhaul::python::BindProblems(m);
  longhaul::python::BindEstimation(m);
  longhaul::python::BindPrediction(m);
}
