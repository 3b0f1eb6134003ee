// Number options checked where CLI11 does not (apps/option_checks.h).
#include "apps/option_checks.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>

namespace longhaul::apps {
namespace {

// The digits of `value` after an optional sign (`allow_minus`: '-' too), or "" if it is not one.
std::string_view Digits(const std::string& value, bool allow_minus) {
  std::string_view text(value);
  if (!text.empty() && (text.front() == '+' || (allow_minus && text.front() == '-'))) {
    text.remove_prefix(1);
  }
  if (text.empty()) return {};
  for (char c : text) {
    if (c < '0' || c > '9') return {};
  }
  return text;
}

void AddChecks(CLI::App& command) {
  for (CLI::Option* option : command.get_options({})) {
    // CLI11's type name, less the validators' descriptions it appends (":FLOAT in [0 - 10]").
    const std::string full = option->get_type_name();
    const std::string type = full.substr(0, full.find(':'));
    if (type == "FLOAT") {
      option->check(CLI::Validator([](std::string& value) { return CheckFiniteNumber(value); }, "",
                                   "FINITE"));
    } else if (type == "UINT") {
      option->check(CLI::Validator([](std::string& value) { return CheckUnsignedInteger(value); },
                                   "", "UNSIGNED"));
    } else if (type == "INT") {
      option->check(CLI::Validator([](std::string& value) { return CheckSignedInteger(value); }, "",
                                   "SIGNED"));
    }
  }
  for (CLI::App* subcommand : command.get_subcommands({})) AddChecks(*subcommand);
}

}  // namespace

std::string CheckFiniteNumber(const std::string& value) {
  char* end = nullptr;
  const double number = std::strtod(value.c_str(), &end);
  if (end == value.c_str() || *end != '\0') return {};  // not a number: CLI11 says so
  if (std::isfinite(number)) return {};
  return "'" + value + "' is not a finite number";
}

std::string CheckUnsignedInteger(const std::string& value) {
  const std::string_view digits = Digits(value, false);
  std::uint64_t number = 0;
  if (digits.empty() ||
      std::from_chars(digits.data(), digits.data() + digits.size(), number).ec != std::errc()) {
    return "'" + value + "' is not a whole number from 0 to 18446744073709551615";
  }
  return {};
}

std::string CheckSignedInteger(const std::string& value) {
  const std::string_view digits = Digits(value, true);
  std::int64_t number = 0;
  const bool negative = !value.empty() && value.front() == '-';
  const std::string text = (negative ? "-" : "") + std::string(digits);
  if (digits.empty() ||
      std::from_chars(text.data(), text.data() + text.size(), number).ec != std::errc()) {
    return "'" + value + "' is not a whole number within 64 bits";
  }
  return {};
}

void CheckNumberOptions(CLI::App& app) { AddChecks(app); }

}  // namespace longhaul::apps
