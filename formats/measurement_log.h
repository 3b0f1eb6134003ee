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

// How the samples of a log were taken (issue 21): one comment line before the header,
//
//   # sampling: v=<speed>, s=<position>
//
//   v=instant     v[k] is the speed at the instant t[k], and tau[k], theta[k] the inputs held
//                 from t[k] to t[k+1] (the thesis's forward Euler (2.5); the default, and what
//                 a log without the line is read as).
//   v=step_mean   v[k] is the mean speed over the step [t[k] − Δt/2, t[k] + Δt/2] (t[k] its
//                 middle), and tau[k], theta[k] the means over the same step (VECTO's 1 s
//                 traces: v_act, and τ from Pwheel; under a constant acceleration within a step
//                 the mean speed is the speed at the step's middle).
//   s=instant     s[k] is the position at t[k] (the only position v=instant allows).
//   s=step_end    s[k] is the position at the end of step k, t[k] + Δt/2: s[k] − s[k−1] =
//                 Δt·v[k] exactly (VECTO's dist).
//   s=step_start  s[k] is the position at the start of step k, t[k] − Δt/2: s[k+1] − s[k] =
//                 Δt·v[k].
// The pairs are separated by commas or spaces, each key once. The reader checks the positions
// against the stated sampling (see ParseLog). The estimators take any sampling through
// problems/model_sampling.h.
enum class SpeedSampling { kInstant, kStepMean };
enum class PositionSampling { kInstant, kStepStart, kStepEnd };
struct LogSampling {
  SpeedSampling speed = SpeedSampling::kInstant;
  PositionSampling position = PositionSampling::kInstant;
  bool operator==(const LogSampling&) const = default;
};
// "v=step_mean, s=step_end": the text after "# sampling: " that ParseSamplingLine reads back.
std::string FormatSampling(const LogSampling& sampling);

// The key of the sampling line: a comment whose text (after '#' and blanks) starts with it.
inline constexpr std::string_view kSamplingKey = "sampling:";

// The text after "sampling:" (e.g. " v=step_mean, s=step_end") parsed; `source`, `line` and
// `column` (of the text's first character) locate errors. Throws InputError at the offending
// key or value: an unknown key or value (naming the allowed ones), a key given twice, a missing
// key, or v=instant with a position other than s=instant.
LogSampling ParseSampling(std::string_view text, const std::string& source, std::size_t line,
                          std::size_t column);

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

  // How the samples were taken (the `# sampling:` line; v=instant, s=instant without one).
  const LogSampling& sampling() const { return sampling_; }
  void set_sampling(const LogSampling& sampling) { sampling_ = sampling; }

  // Where the log came from, for messages ("" for a log built in memory).
  const std::string& source() const { return source_; }
  void set_source(std::string source) { source_ = std::move(source); }

 private:
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;
  std::string source_;
  LogSampling sampling_;
};

// Parses a log from text; `source` names it in errors. Validates: a header, the `required`
// columns, no duplicate column names, every field a finite number, the same number of fields in
// every row, at least two rows, t strictly increasing with a uniform step, and sane ranges
// (|theta| ≤ 0.5 rad, −5 ≤ v ≤ 70 m/s where present). Throws InputError with file, line, column.
// A `# sampling:` line (at most one, before the header) is parsed by ParseSampling and, where the
// log has t, s and v, checked against the positions: with d_k = s[k] − s[k−1], the readings
//   end:   d_k = Δt·v[k]   (s=step_end)           start: d_k = Δt·v[k−1]   (s=step_start)
//   mid:   d_k = Δt·(v[k−1] + v[k])/2  (s=instant, of either speed sampling)
// have residuals R = RMS_k(d_k − reading). v=instant reads as mid or start (start is the forward
// Euler form (2.5) of an instantaneous log: constructed data) and is contradicted by end;
// s=step_end by start and mid; s=step_start by end and mid; v=step_mean, s=instant by end and
// start. The log contradicts its line when R_stated > kSamplingContradiction·R_other +
// 1e-6·RMS(d) + 1e-9 m (the last two: the rounding of the written numbers) for a contradicting
// reading: an InputError at the line's s= value. The readings differ by about Δt·|Δv|/2 per step,
// white noise on s or v adds the same to every R, so only a log whose positions are more exact
// than that (a simulation's, VECTO's) can contradict its line; a noisy log passes.
MeasurementLog ParseLog(std::string_view text, const std::string& source,
                        const std::vector<std::string>& required = kTruckEstimationColumns);
MeasurementLog ReadLog(const std::filesystem::path& path,
                       const std::vector<std::string>& required = kTruckEstimationColumns);

// Checks a log built in memory (from arrays: the Python module) as ParseLog checks a file: the
// `required` columns, column names a file can hold, at least two rows, every value finite, t
// strictly increasing with a uniform step, and the same sane ranges. Throws InputError naming the
// log's source and "row R (of the data, 1-based), column 'NAME'" otherwise.
void ValidateLog(const MeasurementLog& log, const std::vector<std::string>& required = {});
// How much larger the stated reading's residual must be than another's to contradict it: by
// a factor 2 the stated one is off by more than √3 times the other's noise and bias together,
// which noise alone does not do over more than a handful of steps.
inline constexpr double kSamplingContradiction = 2.0;

// Writes the log as CSV (columns in their order, numbers with 17 significant digits so they read
// back exactly), with optional '#' comment lines first; written beside and renamed. A log whose
// sampling is not the default gets its `# sampling: ...` line after the comments (a comment
// that starts with "sampling:" is refused: std::invalid_argument).
void WriteLog(const std::filesystem::path& path, const MeasurementLog& log,
              const std::vector<std::string>& comments = {});
std::string FormatLog(const MeasurementLog& log, const std::vector<std::string>& comments = {});

}  // namespace longhaul
