// Errors for bad user input.
//
// Three tiers (see docs/method.md, "Errors"): an assert for internal assumptions, an always-on
// check for invariants, and InputError for input a user can fix. A numerical failure is never
// an exception: solvers return a status in their summary.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace longhaul {

// Bad input data: a file that cannot be read or that violates its format. The message says what
// is wrong and how to fix it; file, line and column (1-based, 0 = unknown) say where.
// what() reads "FILE:LINE:COLUMN: MESSAGE" (the parts that are known).
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::size_t line, std::size_t column, const std::string& message);
  explicit InputError(const std::string& message) : InputError("", 0, 0, message) {}

  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  std::size_t column() const { return column_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  std::size_t line_;
  std::size_t column_;
  std::string message_;
};

// An option or setting out of its valid range (bad usage rather than bad data).
class OptionError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace longhaul
