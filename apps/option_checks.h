// Number options checked where CLI11 does not (issue 25), for every command at once: main() calls
// CheckNumberOptions on the application after registering the commands.
// - A floating-point option (CLI11's FLOAT) takes a finite number only: CLI11 reads "nan" and
//   "inf", and its range checks let NaN through (every comparison with NaN is false).
// - An unsigned one (UINT: --seed, counts) takes decimal digits within its type: CLI11 reads "-1"
//   by strtoull as 2^64 - 1 and saturates "99999999999999999999" to the same value, so two seeds
//   gave one output.
// - A signed one (INT) takes an optional sign and decimal digits within 64 bits (strtoll
//   saturates beyond; CLI11 catches the narrower types' overflow itself).
// A refused value is bad usage: CLI11's ValidationError, one `longhaul: error:` line, exit 2.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace longhaul::apps {

void CheckNumberOptions(CLI::App& app);

// The checks themselves, for tests: "" where `value` is acceptable, the reason otherwise.
std::string CheckFiniteNumber(const std::string& value);
std::string CheckUnsignedInteger(const std::string& value);
std::string CheckSignedInteger(const std::string& value);

}  // namespace longhaul::apps
