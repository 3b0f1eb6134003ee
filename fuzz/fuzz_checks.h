// Shared by the fuzz targets (fuzz/README.md): what every target asserts about one input.
//
// A target hands the input to a reader; the reader must either return a result or throw the
// project's InputError naming the source. Anything else -- another exception, a crash, a hang, a
// sanitizer report -- is a bug: an exception escapes LLVMFuzzerTestOneInput, which libFuzzer (and
// the replay driver, fuzz/replay_main.cc) reports as a crash. A result must also survive the
// writer: written and read again, it must give the same values (Check aborts otherwise).
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "formats/errors.h"

namespace longhaul::fuzz {

// The name the targets give the input, so an InputError can be checked to name it.
inline constexpr const char* kSource = "fuzz-input";

[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz check failed: %s\n", what.c_str());
  std::abort();
}

inline void Check(bool condition, const std::string& what) {
  if (!condition) Fail(what);
}

// Bitwise equality of two columns.
inline void CheckSameBits(const std::vector<double>& a, const std::vector<double>& b,
                          const std::string& what) {
  Check(a.size() == b.size(), what + ": lengths differ after the round trip");
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::uint64_t>(a[i]) != std::bit_cast<std::uint64_t>(b[i])) {
      Fail(what + "[" + std::to_string(i) + "] changed in the round trip");
    }
  }
}

// Runs `read` on the input; an InputError must name the source (its location, where the reader
// knows one, is part of its message). Returns true when `read` returned normally.
template <typename Read>
bool AcceptsOrRefuses(Read&& read) {
  try {
    read();
    return true;
  } catch (const InputError& error) {
    Check(error.file() == kSource, std::string("InputError without the source: ") + error.what());
    Check(!error.message().empty(), "InputError without a message");
    return false;
  }
}

inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace longhaul::fuzz
