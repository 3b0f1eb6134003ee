// Fuzz target: the measurement log reader (formats/measurement_log.h) and its writer's round
// trip. No column is required, so every input with a header reaches the row checks.
#include <cstddef>
#include <cstdint>

#include "formats/measurement_log.h"
#include "fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
  MeasurementLog log;
  if (!fuzz::AcceptsOrRefuses(
          [&] { log = ParseLog(fuzz::AsText(data, size), fuzz::kSource, {}); })) {
    return 0;
  }
  MeasurementLog back;
  if (!fuzz::AcceptsOrRefuses([&] { back = ParseLog(FormatLog(log), fuzz::kSource, {}); })) {
    fuzz::Fail("the log's own output is refused by its reader");
  }
  fuzz::Check(back.names() == log.names(), "column names changed in the round trip");
  for (const std::string& name : log.names()) {
    fuzz::CheckSameBits(log.Column(name), back.Column(name), "column " + name);
  }
  return 0;
}
