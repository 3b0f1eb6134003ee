// The memory budget of the commands (apps/size_limits.h).
#include "apps/size_limits.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "apps/commands.h"
#include "formats/errors.h"

namespace longhaul::apps {

double MemoryBudgetBytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page_size = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page_size <= 0) return 1024.0 * 1024.0 * 1024.0;
  return 0.5 * static_cast<double>(pages) * static_cast<double>(page_size);
}

void CheckMemory(double bytes, const std::string& what, const std::string& hint) {
  const double budget = MemoryBudgetBytes();
  if (std::isfinite(bytes) && bytes <= budget) return;
  constexpr double kGigabyte = 1e9;
  throw OptionError(what + " needs about " + FormatNumber(bytes / kGigabyte, 3) +
                    " GB of memory; the limit is " + FormatNumber(budget / kGigabyte, 3) +
                    " GB (half this machine's memory); " + hint);
}

void CheckStarts(double range, double every) {
  const double starts = std::max(range, 0.0) / every + 1.0;
  CheckMemory(starts * kBytesPerStart,
              "--every " + FormatNumber(every) + " m over " + FormatNumber(range) + " m (" +
                  FormatNumber(starts, 3) + " starts)",
              "use a larger --every or a shorter range (--from-s, --to-s)");
}

void CheckPlannedTime(double repetitions, double seconds_each, const std::string& what,
                      const std::string& hint) {
  const double seconds = repetitions * seconds_each;
  if (std::isfinite(seconds) && seconds <= kMaxPlannedSeconds) return;
  throw OptionError(what + ": " + FormatNumber(repetitions, 6) + " repetitions of " +
                    FormatNumber(seconds_each, 3) + " s each take about " +
                    FormatNumber(seconds, 3) + " s; the limit is " +
                    FormatNumber(kMaxPlannedSeconds) + " s; " + hint);
}

}  // namespace longhaul::apps
