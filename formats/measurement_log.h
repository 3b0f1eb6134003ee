// The measurement log: a CSV file sampled in time (docs/formats.md, "Measurement log").
//
// Comma separated; lines starting with '#' are comments; the first other line is the header.
// Column order is free and unknown columns are kept but not required. `t` is strictly increasing
// with a uniform step (relative tolerance kUniformStepTolerance); estimators take dt from it.
// Constructed and simulated logs add the truth: s_true, v_true, tau_true, theta_true, and where
// they exist p_true, I_true, gear, engine_speed.
#pragma once

#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace longhaul {

// Relative tolerance on the uniformity of the time step: |Δt_k − Δt_0| ≤ tol·Δt_0.
inline constexpr double kUniformStepTolerance = 1e-6;

// The columns each consumer needs.
inline const std::vector<std::string> kTruckEstimationColumns = {"t", "s", "v", "tau", "theta"};
inline const std::vector<std::string> kDriverIdentificationColumns = {"t",     "s", "v",   "tau",
                                                                      "theta", "p", "vref"};

class MeasurementLog {
 public:
  MeasurementLog() = default;

  // Adds a column; all columns must have the same length. Throws std::invalid_argument on a
  // duplicate name or a length mismatch (a programming error, not bad input).
  void AddColumn(std::string name, std::vector<double> values);

  bool Has(std::string_view name) const;
  // The column called `name`; throws InputError naming the log's source if there is none.
  const std::vector<double>& Column(std::string_view name) const;
  std::vector<double>& MutableColumn(std::string_view name);

  const std::vector<std::string>& names() const { return names_; }
  std::size_t rows() const { return columns_.empty() ? 0 : columns_.front().size(); }
  // The uniform time step of column t (t[1] − t[0]); requires at least two rows and a t column.
  double dt() const;

  // Where the log came from, for messages ("" for a log built in memory).
  const std::string& source() const { return source_; }
  void set_source(std::string source) { source_ = std::move(source); }

 private:
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;
  std::string source_;
};

// Parses a log from text; `source` names it in errors. Validates: a header, the `required`
// columns, no duplicate column names, every field a finite number, the same number of fields in
// every row, at least two rows, t strictly increasing with a uniform step, and sane ranges
// (|theta| ≤ 0.5 rad, −5 ≤ v ≤ 70 m/s where present). Throws InputError with file, line, column.
MeasurementLog ParseLog(std::string_view text, const std::string& source,
                        const std::vector<std::string>& required = kTruckEstimationColumns);
MeasurementLog ReadLog(const std::filesystem::path& path,
                       const std::vector<std::string>& required = kTruckEstimationColumns);

// Checks a log built in memory (from arrays: the Python module) as ParseLog checks a file: the
// `required` columns, column names a file can hold, at least two rows, every value finite, t
// strictly increasing with a uniform step, and the same sane ranges. Throws InputError naming the
// log's source and "row R (of the data, 1-based), column 'NAME'" otherwise.
void ValidateLog(const MeasurementLog& log, const std::vector<std::string>& required = {});

// Writes the log as CSV (columns in their order, numbers with 17 significant digits so they read
// back exactly), with optional '#' comment lines first; written beside and renamed.
void WriteLog(const std::filesystem::path& path, const MeasurementLog& log,
              const std::vector<std::string>& comments = {});
std::string FormatLog(const MeasurementLog& log, const std::vector<std::string>& comments = {});

}  // namespace longhaul
