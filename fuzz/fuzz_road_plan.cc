// Fuzz target: the road plan (prediction/road_plan.h) on a fuzzed road and fuzzed options. The
// first line holds "s0 horizon ds" (read with strtod; missing ones take the defaults), the rest
// is a road in any format. The plan's size is the caller's to bound (the commands check it
// against memory, apps/size_limits.h), so horizons over 1e5 steps are skipped here.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "formats/road.h"
#include "fuzz/fuzz_checks.h"
#include "prediction/road_plan.h"

namespace {
constexpr double kMaxFuzzSteps = 1e5;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
  const std::string text(fuzz::AsText(data, size));
  const std::size_t newline = text.find('\n');
  if (newline == std::string::npos) return 0;
  const std::string first = text.substr(0, newline);
  prediction::RoadPlanOptions options;
  const char* cursor = first.c_str();
  double* fields[] = {&options.s0, &options.horizon, &options.ds};
  for (double* field : fields) {
    char* end = nullptr;
    const double value = std::strtod(cursor, &end);
    if (end == cursor) break;
    *field = value;
    cursor = end;
  }
  if (options.IsValid(nullptr) && std::round(options.horizon / options.ds) > kMaxFuzzSteps) {
    return 0;
  }
  Road road;
  if (!fuzz::AcceptsOrRefuses([&] { road = ParseRoad(text.substr(newline + 1), fuzz::kSource); })) {
    return 0;
  }
  prediction::RoadPlan plan;
  std::string why;
  const prediction::RoadPlanStatus status = prediction::BuildRoadPlan(road, options, &plan, &why);
  if (status != prediction::RoadPlanStatus::kOk) {
    fuzz::Check(!why.empty(), "a refused plan without a reason");
    fuzz::Check(plan.s.empty() && plan.segments.empty(), "a refused plan kept its contents");
    return 0;
  }
  const std::size_t n = plan.steps();
  fuzz::Check(plan.s.size() == n + 1 && plan.vlim.size() == n + 1 && plan.alt.size() == n + 1,
              "the plan's grids have inconsistent lengths");
  for (std::size_t i = 0; i <= n; ++i) {
    fuzz::Check(std::isfinite(plan.s[i]) && std::isfinite(plan.alt[i]), "non-finite grid point");
    fuzz::Check(i == 0 || plan.s[i] > plan.s[i - 1], "grid positions not increasing");
    fuzz::Check(plan.vlim[i] >= 0.0, "negative speed limit in the plan");
  }
  for (std::size_t i = 0; i < n; ++i) {
    fuzz::Check(std::isfinite(plan.theta[i]), "non-finite slope angle");
  }
  fuzz::Check(n == 0 || !plan.segments.empty(), "a plan with steps but no segments");
  for (std::size_t k = 0; k < plan.segments.size(); ++k) {
    const prediction::RoadSegment& segment = plan.segments[k];
    fuzz::Check(segment.end > segment.start, "an empty or reversed segment");
    fuzz::Check(k == 0 || segment.start == plan.segments[k - 1].end, "segments not contiguous");
    fuzz::Check(std::isfinite(segment.cos_theta) && std::isfinite(segment.sin_theta),
                "non-finite segment angle");
  }
  return 0;
}
