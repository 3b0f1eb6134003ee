// Fuzz target: the driver file reader (formats/driver_file.h) and the writer's round trip:
// what FormatDriverFile writes reads back to the same driver and the same parameter values, and
// writing that again gives the same text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "formats/driver_file.h"
#include "fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
  const std::string text(fuzz::AsText(data, size));
  prediction::DriverFile file;
  if (!fuzz::AcceptsOrRefuses([&] { file = prediction::ParseDriverFile(text, fuzz::kSource); })) {
    return 0;
  }
  prediction::DriverFile back;
  if (!fuzz::AcceptsOrRefuses([&] {
        back = prediction::ParseDriverFile(prediction::FormatDriverFile(file), fuzz::kSource);
      })) {
    fuzz::Fail("the driver file's own text is refused by its reader");
  }
  fuzz::Check(back.driver == file.driver, "driver changed in the round trip");
  // The writer writes every parameter of the driver (defaults included), so `given` may grow;
  // the values may not change.
  const auto& a = file.basic;
  const auto& b = back.basic;
  fuzz::CheckSameBits({a.Kp, a.Ki, a.Kb, a.pmax}, {b.Kp, b.Ki, b.Kb, b.pmax}, "driver");
  fuzz::Check(prediction::FormatDriverFile(back) == prediction::FormatDriverFile(file),
              "the written text changed in the round trip");
  return 0;
}
