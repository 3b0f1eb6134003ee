// What every solve returns instead of throwing: a termination status, the iterations, the cost
// before and after, and the measured time, with back-end details in a nested struct.
#pragma once

#include <string>
#include <vector>

namespace longhaul {

enum class SolverStatus {
  kConverged,         // the convergence test passed
  kMaxIterations,     // stopped at the iteration limit (RTI: the requested steps were taken)
  kSingularKkt,       // the KKT system could not be solved
  kNonFinite,         // a NaN or infinity appeared (e.g. speed near zero in the model)
  kLineSearchFailed,  // no step length decreased the merit function
  kBackendFailure,    // an external solver (Ceres, Ipopt) reported failure; see details
};

const char* SolverStatusName(SolverStatus status);

struct SolverSummary {
  std::string solver;          // "sqp", "rti", "ceres", ...
  SolverStatus status = SolverStatus::kMaxIterations;
  int iterations = 0;
  double initial_cost = 0.0;   // J of (3.13) at the start
  double final_cost = 0.0;     // J at the end
  double max_defect = 0.0;     // largest dynamics violation at the end
  double last_step = 0.0;      // ‖Δz‖∞ of the last step, scaled as in the convergence test
  double time_us = 0.0;        // wall time of the whole solve [µs]
  double linearize_us = 0.0;   // of which: building the subproblems [µs]
  double kkt_us = 0.0;         // of which: solving the KKT systems [µs]
  std::string message;         // what went wrong, if anything

  struct Backend {
    std::string name;          // e.g. "riccati", "SPARSE_NORMAL_CHOLESKY", "mumps"
    int status_code = 0;       // the back end's own status, where it has one
    std::string status_text;
  } backend;

  bool converged() const { return status == SolverStatus::kConverged; }
  bool usable() const {
    return status == SolverStatus::kConverged || status == SolverStatus::kMaxIterations;
  }
  // One line: solver, status, iterations, cost, time.
  std::string BriefReport() const;
  // Several lines with every field.
  std::string FullReport() const;
};

// Median, 90th percentile (nearest rank) and maximum of measured times [µs]; zeros for none.
struct TimeStatistics {
  double median = 0.0;
  double p90 = 0.0;
  double max = 0.0;
};
TimeStatistics SummarizeTimes(std::vector<double> times);

}  // namespace longhaul
