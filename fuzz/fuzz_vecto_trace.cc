// Fuzz target: the VECTO modal trace reader (formats/vecto_trace.h).
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "formats/vecto_trace.h"
#include "fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
  VectoTrace trace;
  if (!fuzz::AcceptsOrRefuses(
          [&] { trace = ParseVectoTrace(fuzz::AsText(data, size), fuzz::kSource); })) {
    return 0;
  }
  fuzz::Check(trace.time.size() >= 2, "a trace with fewer than two rows was accepted");
  for (const auto* column :
       {&trace.time, &trace.distance, &trace.speed, &trace.gear, &trace.wheel_power}) {
    fuzz::Check(column->size() == trace.time.size(), "columns of different lengths");
    for (double value : *column) fuzz::Check(std::isfinite(value), "a non-finite value accepted");
  }
  return 0;
}
