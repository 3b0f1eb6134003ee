// Fuzz target: the road loader (formats/road.h) and the CSV writer's round trip. Built three
// times, once per format: LONGHAUL_FUZZ_ROAD_PREFIX (a CSV header, "Road_Matrix = [" or a VECTO
// header) is put before the input, so the fuzzer spends its time inside one format's parser.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "formats/road.h"
#include "fuzz/fuzz_checks.h"

#ifndef LONGHAUL_FUZZ_ROAD_PREFIX
#define LONGHAUL_FUZZ_ROAD_PREFIX ""
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
  const std::string text = LONGHAUL_FUZZ_ROAD_PREFIX + std::string(fuzz::AsText(data, size));
  Road road;
  if (!fuzz::AcceptsOrRefuses([&] { road = ParseRoad(text, fuzz::kSource); })) return 0;
  fuzz::Check(road.size() >= 2, "a road with fewer than two points was accepted");
  fuzz::Check(std::isfinite(road.length()), "a road of infinite length was accepted");
  Road back;
  if (!fuzz::AcceptsOrRefuses([&] { back = ParseRoad(FormatRoadCsv(road), fuzz::kSource); })) {
    fuzz::Fail("the road's own CSV is refused by its reader");
  }
  fuzz::CheckSameBits(road.s, back.s, "s");
  fuzz::CheckSameBits(road.vlim, back.vlim, "vlim");
  fuzz::CheckSameBits(road.alt, back.alt, "alt");
  fuzz::CheckSameBits(road.stop, back.stop, "stop");
  return 0;
}
