// Bindings of formats/: measurement logs, roads, truck files and driver files (their readers,
// which validate and name file, line and column, and their writers, which write beside and
// rename). Docstrings from the headers.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "formats/atomic_file.h"
#include "formats/driver_file.h"
#include "formats/measurement_log.h"
#include "formats/road.h"
#include "formats/truck_file.h"
#include "python/common.h"

namespace longhaul::python {
namespace {

void BindLog(py::module_& m) {
  py::class_<MeasurementLog>(m, "Log", R"doc(
A measurement log sampled in time (docs/formats.md, "Measurement log"): named columns of equal
length, t strictly increasing with a uniform step. Built by read_log, parse_log, construct and
simulate, or from a dict of arrays: Log({"t": t, "s": s, ...}), which is checked as the reader
checks a file (finite values, uniform t, |theta| <= 0.5 rad, -5 <= v <= 70 m/s).
log["v"] is a read-only NumPy view of the column (no copy).)doc")
      .def(py::init([](const py::dict& columns, const std::string& source) {
             MeasurementLog log = AsLog(columns, {});
             log.set_source(source);
             return log;
           }),
           py::arg("columns"), py::arg("source") = "log (arrays)")
      .def_property_readonly("names", &MeasurementLog::names, "the column names, in order")
      .def_property_readonly("rows", &MeasurementLog::rows, "the number of rows")
      .def_property_readonly("dt", &MeasurementLog::dt, "the uniform time step t[1] - t[0] [s]")
      .def_property_readonly("source", &MeasurementLog::source, "where the log came from")
      .def("__len__", &MeasurementLog::rows)
      .def("__contains__", &MeasurementLog::Has)
      .def("__getitem__",
           [](const py::object& self, const std::string& name) {
             const MeasurementLog& log = self.cast<const MeasurementLog&>();
             if (!log.Has(name)) {
               std::string names;
               for (const std::string& n : log.names()) names += (names.empty() ? "" : ", ") + n;
               throw py::key_error("the log has no column '" + name + "' (its columns: " + names +
                                   ")");
             }
             return View(log.Column(name), self);
           })
      .def(
          "to_dict",
          [](const py::object& self) {
            const MeasurementLog& log = self.cast<const MeasurementLog&>();
            py::dict out;
            for (const std::string& name : log.names())
              out[py::str(name)] = View(log.Column(name), self);
            return out;
          },
          "the columns as {name: read-only array view}")
      .def("__repr__", [](const MeasurementLog& log) {
        std::string names;
        for (const std::string& n : log.names()) names += (names.empty() ? "" : ", ") + n;
        return "<longhaul.Log " + std::to_string(log.rows()) + " rows: " + names + ">";
      });

  m.def(
      "read_log",
      [](const py::object& path, const std::vector<std::string>& required) {
        const std::string file = PathString(path, "path");
        py::gil_scoped_release release;
        return ReadLog(file, required);
      },
      py::arg("path"), py::arg("required") = std::vector<std::string>{},
      R"doc(Reads a measurement log (CSV; '#' comments; the first other line is the header).
Validates the header, the `required` columns, every field a finite number, the same number of
fields in every row, at least two rows, t strictly increasing with a uniform step and sane ranges
(|theta| <= 0.5 rad, -5 <= v <= 70 m/s). Raises InputError naming file, line and column.)doc");
  m.def(
      "parse_log",
      [](const std::string& text, const std::string& source,
         const std::vector<std::string>& required) { return ParseLog(text, source, required); },
      py::arg("text"), py::arg("source") = "log (text)",
      py::arg("required") = std::vector<std::string>{}, "As read_log, from the file's text.");
  m.def(
      "write_log",
      [](const py::object& path, const py::object& log, const std::vector<std::string>& comments) {
        const std::string file = PathString(path, "path");
        const MeasurementLog l = AsLog(log, {});
        py::gil_scoped_release release;
        WriteLog(file, l, comments);
      },
      py::arg("path"), py::arg("log"), py::arg("comments") = std::vector<std::string>{},
      R"doc(Writes the log as CSV (columns in their order, 17 significant digits so that it reads
back to the same bits), with '#' comment lines first; written beside and renamed.)doc");
  m.def(
      "format_log",
      [](const py::object& log, const std::vector<std::string>& comments) {
        return FormatLog(AsLog(log, {}), comments);
      },
      py::arg("log"), py::arg("comments") = std::vector<std::string>{},
      "The text write_log writes.");
}

void BindRoad(py::module_& m) {
  py::class_<Road>(m, "Road", R"doc(
A road sampled in position (docs/formats.md, "Road"): s [m] strictly increasing, vlim [m/s] the
speed limit from each point on (0 only at a stop), alt [m], stop [s] the stop time at each point.
Read from any of the three formats (CSV s,vlim,alt; the thesis Road_Matrix; VECTO .vdri), or
Road(s, vlim, alt, stop=None), checked as the reader checks a file.)doc")
      .def(py::init([](const py::object& s, const py::object& vlim, const py::object& alt,
                       const py::object& stop) {
             py::dict d;
             d["s"] = s;
             d["vlim"] = vlim;
             d["alt"] = alt;
             if (!stop.is_none()) d["stop"] = stop;
             return AsRoad(d);
           }),
           py::arg("s"), py::arg("vlim"), py::arg("alt"), py::arg("stop") = py::none())
      .def_property_readonly(
          "s", [](const Road& r) { return Copy(r.s); }, "positions [m]")
      .def_property_readonly(
          "vlim", [](const Road& r) { return Copy(r.vlim); }, "speed limits [m/s]")
      .def_property_readonly(
          "alt", [](const Road& r) { return Copy(r.alt); }, "altitudes [m]")
      .def_property_readonly(
          "stop", [](const Road& r) { return Copy(r.stop); }, "stop times [s] (0: no stop)")
      .def_property_readonly("source", [](const Road& r) { return r.source; })
      .def_property_readonly("length", &Road::length, "s[-1] - s[0] [m]")
      .def("__len__", &Road::size)
      .def("__repr__", [](const Road& r) {
        return "<longhaul.Road " + std::to_string(r.size()) + " points, " +
               std::to_string(r.length()) + " m: " + r.source + ">";
      });
  m.def(
      "read_road", [](const py::object& path) { return ReadRoad(PathString(path, "path")); },
      py::arg("path"),
      "Reads a road in any of the three formats, told apart by content; InputError naming file, "
      "line and column.");
  m.def("parse_road", &ParseRoad, py::arg("text"), py::arg("source") = "road (text)",
        "As read_road, from the file's text.");
  m.def(
      "write_road",
      [](const py::object& path, const py::object& road) {
        WriteRoadCsv(PathString(path, "path"), AsRoad(road));
      },
      py::arg("path"), py::arg("road"),
      "Writes the road as CSV s,vlim,alt (and stop when the road has one); beside and renamed.");
  m.def(
      "format_road", [](const py::object& road) { return FormatRoadCsv(AsRoad(road)); },
      py::arg("road"), "The text write_road writes.");
}

void BindTruck(py::module_& m) {
  py::class_<TruckFile>(m, "Truck", R"doc(
A truck parameter file (docs/formats.md, "Truck parameters"): m [kg], J_wheel [kg m^2],
r_wheel [m], CdAf = C_d A_f [m^2], C_roll [-], rho_a [kg/m^3], g [m/s^2], W [m/s], defaults of
Table 6.1. Truck(**keys) checks the keys and ranges as the reader does (an unknown key is an
error: it catches typos).)doc")
      .def(py::init([](const py::kwargs& keys) {
        return ParseTruck(FromPython(keys, "Truck").dump(), "Truck(...)");
      }))
      .def_property_readonly(
          "m", [](const TruckFile& t) { return t.params.m; }, "mass [kg]")
      .def_property_readonly(
          "J_wheel", [](const TruckFile& t) { return t.params.J_wheel; },
          "lumped wheel inertia [kg m^2]")
      .def_property_readonly(
          "r_wheel", [](const TruckFile& t) { return t.params.r_wheel; }, "wheel radius [m]")
      .def_property_readonly(
          "CdAf", [](const TruckFile& t) { return t.params.CdAf; }, "drag area [m^2]")
      .def_property_readonly(
          "C_roll", [](const TruckFile& t) { return t.params.C_roll; }, "rolling resistance [-]")
      .def_property_readonly(
          "rho_a", [](const TruckFile& t) { return t.params.rho_a; }, "air density [kg/m^3]")
      .def_property_readonly(
          "g", [](const TruckFile& t) { return t.params.g; }, "gravitational acceleration [m/s^2]")
      .def_property_readonly(
          "W", [](const TruckFile& t) { return t.params.W; }, "wind [m/s]")
      .def_property_readonly(
          "A_f", [](const TruckFile& t) { return t.A_f; }, "front area [m^2]")
      .def_property_readonly(
          "C_d", [](const TruckFile& t) { return t.C_d; }, "drag coefficient")
      .def_property_readonly("description", [](const TruckFile& t) { return t.description; })
      .def_property_readonly("source", [](const TruckFile& t) { return t.source; })
      .def_property_readonly("has_powertrain",
                             [](const TruckFile& t) { return !t.powertrain.is_null(); })
      .def(
          "to_dict",
          [](const TruckFile& t) { return ToPython(nlohmann::json::parse(FormatTruck(t))); },
          "every key, as write_truck writes them")
      .def("__repr__", [](const TruckFile& t) {
        return "<longhaul.Truck " + FormatTruck(t).substr(0, 200) + ">";
      });
  m.def("default_truck", &DefaultTruck, "The Table 6.1 truck.");
  m.def(
      "read_truck", [](const py::object& path) { return ReadTruck(PathString(path, "path")); },
      py::arg("path"), "Reads a truck file; InputError naming file, line and column.");
  m.def("parse_truck", &ParseTruck, py::arg("text"), py::arg("source") = "truck (text)",
        "As read_truck, from the file's text.");
  m.def(
      "write_truck",
      [](const py::object& path, const py::object& truck) {
        WriteTruck(PathString(path, "path"), AsTruck(truck));
      },
      py::arg("path"), py::arg("truck"),
      "Writes every key (CdAf included), so the file reads back to the same parameters.");
  m.def(
      "format_truck", [](const py::object& truck) { return FormatTruck(AsTruck(truck)); },
      py::arg("truck"), "The text write_truck writes.");
}

void BindDriverFile(py::module_& m) {
  using prediction::DriverFile;
  py::class_<DriverFile>(m, "DriverFile", R"doc(
A driver file (docs/formats.md, "Driver file"): the closed loop's driver (1, 2 or 3) and its
parameters (Kp, Ki, Kb, pmax; driver #3 also overspeed, preview_distance, ...), as fit_predictor
writes it and predict, evaluate and uncertainty read it.)doc")
      .def(py::init([](const py::kwargs& keys) {
        return prediction::ParseDriverFile(FromPython(keys, "DriverFile").dump(),
                                           "DriverFile(...)");
      }))
      .def_property_readonly("driver", [](const DriverFile& f) { return f.driver; })
      .def_property_readonly("description", [](const DriverFile& f) { return f.description; })
      .def_property_readonly("source", [](const DriverFile& f) { return f.source; })
      .def_property_readonly(
          "fit", [](const DriverFile& f) { return ToPython(nlohmann::json::parse(f.fit.dump())); },
          "what the fit reports (None unless fitted)")
      .def(
          "to_dict",
          [](const DriverFile& f) {
            return ToPython(nlohmann::json::parse(prediction::FormatDriverFile(f)));
          },
          "every key, as write_driver_file writes them")
      .def("__repr__", [](const DriverFile& f) {
        return "<longhaul.DriverFile " + prediction::FormatDriverFile(f).substr(0, 200) + ">";
      });
  m.def(
      "read_driver_file",
      [](const py::object& path) { return prediction::ReadDriverFile(PathString(path, "path")); },
      py::arg("path"), "Reads a driver file; InputError naming file, line and column.");
  m.def("parse_driver_file", &prediction::ParseDriverFile, py::arg("text"),
        py::arg("source") = "driver file (text)", "As read_driver_file, from the file's text.");
  m.def(
      "write_driver_file",
      [](const py::object& path, const py::object& file) {
        const std::string text = prediction::FormatDriverFile(AsDriverFile(file, 1));
        WriteFileAtomically(PathString(path, "path"), [&](std::ostream& out) { out << text; });
      },
      py::arg("path"), py::arg("driver_file"), "Writes the driver file; beside and renamed.");
  m.def(
      "format_driver_file",
      [](const py::object& file) { return prediction::FormatDriverFile(AsDriverFile(file, 1)); },
      py::arg("driver_file"), "The text write_driver_file writes.");
}

}  // namespace

void BindFormats(py::module_& m) {
  BindLog(m);
  BindRoad(m);
  BindTruck(m);
  BindDriverFile(m);
}

}  // namespace longhaul::python
