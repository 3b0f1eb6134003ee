// Sizes a user sets (--samples, --duration, --horizon, a road's length over --ds), checked against
// the memory they imply before anything is allocated (architecture.md, "every size a user sets
// checked against the memory/time it implies"; issue 15). A size over the budget is bad usage:
// OptionError, one `longhaul: error:` line, exit 2.
//
// The estimates are upper bounds per unit, counted from what the commands hold: the per-step or
// per-row arrays (8 bytes per value) and the text of the output file (at most 25 bytes per
// "%.17g" number and its separator). They need not be tight; they keep a typo (--samples 1e12,
// --ds 1e-6 on a 65 km road) from exhausting the machine.
#pragma once

#include <cstddef>
#include <string>

namespace longhaul::apps {

// Bytes per road plan step of `predict` and `uncertainty`: the plan (s, vlim, alt, theta), the
// prediction's or the bands' columns (at most 12) and their text in the output CSV.
inline constexpr double kBytesPerPlanStep = 8.0 * (4 + 12) + 25.0 * 12;
// Bytes per Monte Carlo sample: the final v and tau, and their row in --finals.
inline constexpr double kBytesPerSample = 8.0 * 2 + 25.0 * 2;
// (The Monte Carlo's worker threads: prediction::MonteCarloFootprint, uncertainty.h.)
// Bytes per logged time step of `construct` and `simulate`: at most 16 columns and their text.
inline constexpr double kBytesPerLogRow = 8.0 * 16 + 25.0 * 16;

// Bytes per start of `evaluate` and `fit-predictor`: its position, its row of figures (at most 16
// values) and their text in --out.
inline constexpr double kBytesPerStart = 8.0 * (1 + 16) + 25.0 * 16;

// The time a command may plan to take for repetitions a user asks for (solve-window --repeat):
// ten minutes. A benchmark's repetitions beyond it are a typo, not a measurement.
inline constexpr double kMaxPlannedSeconds = 600.0;

// The memory a command may plan to use [bytes]: half the machine's physical memory (so that the
// machine stays usable), or 1 GiB when the system does not tell.
double MemoryBudgetBytes();

// Throws OptionError when `bytes` (not finite counts as too much) exceeds MemoryBudgetBytes():
// "WHAT needs about X GB of memory; the limit is Y GB (half this machine's memory); HINT".
void CheckMemory(double bytes, const std::string& what, const std::string& hint);

// Starts every `every` metres over `range` metres (at most range/every + 1 of them), checked
// against the memory they take before they are laid out (evaluate --every 1e-9 reached 8.7 GB):
// OptionError as CheckMemory, "--every E m over R m (N starts) needs ...".
void CheckStarts(double range, double every);

// Throws OptionError where `repetitions` of a run that took `seconds_each` would take more than
// kMaxPlannedSeconds: "WHAT: R repetitions of S s each take about T s; the limit is 600 s; HINT".
void CheckPlannedTime(double repetitions, double seconds_each, const std::string& what,
                      const std::string& hint);

}  // namespace longhaul::apps
