#include "estimation/solver_summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace longhaul {

const char* SolverStatusName(SolverStatus status) {
  switch (status) {
    case SolverStatus::kConverged:
      return "converged";
    case SolverStatus::kMaxIterations:
      return "iteration limit";
    case SolverStatus::kSingularKkt:
      return "singular KKT system";
    case SolverStatus::kNonFinite:
      return "non-finite values";
    case SolverStatus::kLineSearchFailed:
      return "line search failed";
    case SolverStatus::kBackendFailure:
      break;
  }
  return "back-end failure";
}

std::string SolverSummary::BriefReport() const {
  char line[256];
  std::snprintf(line, sizeof line, "%s: %s after %d iterations, cost %.6g -> %.6g, %.1f us",
                solver.c_str(), SolverStatusName(status), iterations, initial_cost, final_cost,
                time_us);
  std::string report = line;
  if (!message.empty()) report += " (" + message + ")";
  return report;
}

std::string SolverSummary::FullReport() const {
  char text[1024];
  std::snprintf(text, sizeof text,
                "solver        %s\nstatus        %s\niterations    %d\ninitial cost  %.17g\n"
                "final cost    %.17g\nmax defect    %.3g\nlast step     %.3g\ntime          %.1f us "
                "(linearize %.1f us, KKT %.1f us)\nback end      %s (%d: %s)\n",
                solver.c_str(), SolverStatusName(status), iterations, initial_cost, final_cost,
                max_defect, last_step, time_us, linearize_us, kkt_us, backend.name.c_str(),
                backend.status_code, backend.status_text.c_str());
  std::string report = text;
  if (!message.empty()) report += "message       " + message + "\n";
  return report;
}

TimeStatistics SummarizeTimes(std::vector<double> times) {
  TimeStatistics statistics;
  if (times.empty()) return statistics;
  std::sort(times.begin(), times.end());
  auto rank = [&](double fraction) {
    const auto index = static_cast<std::size_t>(std::ceil(fraction * times.size()));
    return times[std::min(times.size() - 1, index == 0 ? 0 : index - 1)];
  };
  statistics.median = rank(0.5);
  statistics.p90 = rank(0.9);
  statistics.max = times.back();
  return statistics;
}

}  // namespace longhaul
