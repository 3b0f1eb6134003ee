// The demo's comparison of the window solvers (issue 4): one MHE window (3.17) solved to
// convergence by the SQP, Ceres single and multiple shooting and Ipopt, against one RTI step; the
// same at N = 50, 70, 140; and from initial guesses far from the truth.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "estimation/sqp.h"
#include "estimation/window_solver.h"
#include "problems/constructed.h"
#include "problems/mhe_window.h"

namespace longhaul::apps {
namespace {

constexpr int kFirstSample = 1000;  // the window starts 100 s into the log
constexpr int kRepetitions = 5;     // solves per timing; the median is reported

const std::vector<TruckParameter> kAll = {TruckParameter::kRollingResistance,
                                          TruckParameter::kDragArea, TruckParameter::kWind};

MheWindow Window(const MeasurementLog& log, const models::TruckParams& truck, int horizon,
                 const ParameterVector& prior) {
  MheWindow window(truck, kAll, horizon, log.dt(), NoiseDeviations{});
  window.SetMeasurements(log, kFirstSample);
  window.SetArrival(ArrivalCost::OnParameters(prior, ParameterVector::Constant(3, 0.5)));
  return window;
}

ParameterVector Truth(const models::TruckParams& truck) {
  ParameterVector truth(3);
  for (int j = 0; j < 3; ++j) truth(j) = ParameterField(truck, kAll[j]);
  return truth;
}

struct Solved {
  SolverSummary summary;
  MheVariables z;
  double median_us = 0.0;
};

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

// `repetitions` solves from the measurements with ρ_0 = `start`.
Solved Solve(const MheWindow& window, WindowSolverKind kind, const ParameterVector& start,
             int repetitions) {
  const auto solver = MakeWindowSolver(kind, window.horizon(), 3);
  Solved solved;
  std::vector<double> times;
  for (int r = 0; r < repetitions; ++r) {
    solved.z = window.InitialGuess();
    solved.z.rho = start;
    solved.summary = solver->Solve(window, &solved.z);
    times.push_back(solved.summary.time_us);
  }
  solved.median_us = Median(times);
  return solved;
}

double RtiStepUs(const MheWindow& window, const ParameterVector& start) {
  SqpSolver solver(window.horizon(), 3);
  std::vector<double> times;
  for (int r = 0; r < 101; ++r) {
    MheVariables z = window.InitialGuess();
    z.rho = start;
    times.push_back(solver.Iterate(window, &z, 1).time_us);
  }
  return Median(times);
}

double RelativeDifference(const ParameterVector& a, const ParameterVector& b) {
  return ((a - b).cwiseAbs().array() / b.cwiseAbs().array()).maxCoeff();
}

// Times and ratios: whole numbers from 100 up, three significant digits below.
std::string Rounded(double value) {
  return value >= 100.0 ? FormatNumber(std::round(value), 12) : FormatNumber(value, 3);
}

std::string Status(const SolverSummary& summary) {
  return summary.converged() ? "converged" : SolverStatusName(summary.status);
}

// 2. Scaling with the horizon (rich data, nominal start): the table's Markdown.
std::string ScalingTable(const MeasurementLog& rich, const models::TruckParams& truck,
                         const ParameterVector& truth) {
  Progress("demo", "window solvers at N = 50, 70, 140");
  std::ostringstream scaling;
  scaling << "| N | one RTI step [µs] |";
  for (WindowSolverKind kind : kAllWindowSolvers)
    scaling << " " << WindowSolverName(kind) << " [µs] |";
  scaling << "\n|---|---|";
  for (std::size_t i = 0; i < std::size(kAllWindowSolvers); ++i) scaling << "---|";
  scaling << "\n";
  for (int horizon : {50, 70, 140}) {
    const MheWindow window = Window(rich, truck, horizon, truth);
    scaling << "| " << horizon << " | " << Rounded(RtiStepUs(window, truth)) << " |";
    for (WindowSolverKind kind : kAllWindowSolvers) {
      const Solved s = Solve(window, kind, truth, 3);
      scaling << " " << Rounded(s.median_us) << " (" << s.summary.iterations << " it."
              << (s.summary.converged() ? "" : ", " + Status(s.summary)) << ") |";
    }
    scaling << "\n";
  }

  return scaling.str();
}

// 3. Robustness: the arrival at the truth, ρ_0 = f × truth; the table's Markdown.
std::string RobustnessTable(const MeasurementLog& rich, const models::TruckParams& truck,
                            const ParameterVector& truth) {
  // Every start has the same optimum.
  Progress("demo", "window solvers from poor initial guesses");
  std::ostringstream robustness;
  robustness << "| ρ_0 / truth |";
  for (WindowSolverKind kind : kAllWindowSolvers)
    robustness << " " << WindowSolverName(kind) << " |";
  robustness << "\n|---|";
  for (std::size_t i = 0; i < std::size(kAllWindowSolvers); ++i) robustness << "---|";
  robustness << "\n";
  const MheWindow window = Window(rich, truck, 70, truth);
  const Solved optimum = Solve(window, WindowSolverKind::kSqp, truth, 1);
  for (double factor : {0.1, 0.25, 0.5, 2.0, 4.0, 10.0}) {
    robustness << "| " << FormatNumber(factor, 3) << " |";
    for (WindowSolverKind kind : kAllWindowSolvers) {
      const Solved s = Solve(window, kind, factor * truth, 1);
      robustness << " " << Status(s.summary) << ", " << s.summary.iterations << " it., Δρ "
                 << FormatNumber(RelativeDifference(s.z.rho, optimum.z.rho), 2) << " |";
    }
    robustness << "\n";
  }

  return robustness.str();
}

}  // namespace

std::string DemoSolvers(const DemoContext& context) {
  const models::TruckParams& truck = context.truck.params;
  const ParameterVector truth = Truth(truck);
  ParameterVector off = truth;  // 150 % of C_roll and CdAf, 50 % of W
  off(0) *= 1.5;
  off(1) *= 1.5;
  off(2) *= 0.5;
  std::vector<std::pair<std::string, MeasurementLog>> logs;
  for (const auto& [kind, name] : {std::pair{ConstructedKind::kRich, std::string("rich")},
                                   std::pair{ConstructedKind::kPoor, std::string("poor")}}) {
    ConstructOptions construct;
    construct.kind = kind;
    construct.seed = context.seed;
    logs.emplace_back(name, ConstructData(truck, construct));
  }
  const MeasurementLog& rich = logs.front().second;

  // 1. Every solver on the same window, from the nominal and from the 50 %-off guess (ρ̄ and
  //    ρ_0 both at the guess, as `solve-window --init` does).
  std::ostringstream accuracy;
  accuracy << "| data | start | solver | C_roll | CdAf | W | objective J | max rel. Δρ vs sqp | "
              "rel. ΔJ vs sqp | max defect | iterations | time [µs] | time / RTI step |\n"
           << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [name, log] : logs) {
    for (const auto& [label, guess] :
         {std::pair{std::string("nominal"), truth}, std::pair{std::string("50 % off"), off}}) {
      Progress("demo", "window solvers on " + name + " data, " + label + " start");
      const MheWindow window = Window(log, truck, 70, guess);
      const double rti = RtiStepUs(window, guess);
      const Solved reference = Solve(window, WindowSolverKind::kSqp, guess, kRepetitions);
      for (WindowSolverKind kind : kAllWindowSolvers) {
        const Solved s =
            kind == WindowSolverKind::kSqp ? reference : Solve(window, kind, guess, kRepetitions);
        accuracy << "| " << name << " | " << label << " | " << WindowSolverName(kind) << " | "
                 << FormatNumber(s.z.rho(0), 7) << " | " << FormatNumber(s.z.rho(1), 7) << " | "
                 << FormatNumber(s.z.rho(2), 7) << " | " << FormatNumber(s.summary.final_cost, 10)
                 << " | "
                 << (kind == WindowSolverKind::kSqp
                         ? std::string("—")
                         : FormatNumber(RelativeDifference(s.z.rho, reference.z.rho), 2))
                 << " | "
                 << (kind == WindowSolverKind::kSqp
                         ? std::string("—")
                         : FormatNumber(
                               std::abs(s.summary.final_cost - reference.summary.final_cost) /
                                   reference.summary.final_cost,
                               2))
                 << " | " << FormatNumber(s.summary.max_defect, 2) << " | " << s.summary.iterations
                 << (s.summary.converged() ? "" : " (" + Status(s.summary) + ")") << " | "
                 << Rounded(s.median_us) << " | " << Rounded(s.median_us / rti) << "× |\n";
      }
      accuracy << "| " << name << " | " << label << " | *one RTI step* | | | | | | | | 1 | "
               << Rounded(rti) << " | 1× |\n";
    }
  }

  const std::string scaling = ScalingTable(rich, truck, truth);
  const std::string robustness = RobustnessTable(rich, truck, truth);

  std::ostringstream md;
  md << "## Window solvers compared (thesis Chapter 3, issue 4)\n\n"
     << "One MHE window (3.17) of N = 70 samples (7 s) at samples " << kFirstSample << ".."
     << kFirstSample + 70
     << " of the 600 s constructed logs, all three parameters estimated, Table 6.3 weights, "
        "q_A = 0.5, solved to convergence by each back end from the measurements: *sqp* the "
        "Gauss-Newton SQP with the Riccati KKT solver (the reference), *ceres* single shooting "
        "(states eliminated, exactly (3.17)), *ceres-ms* multiple shooting with a process-noise "
        "deviation of (1e-3 m, 1e-4 m/s) per step, *ipopt* the full NLP (3.16)–(3.17) with the "
        "exact Hessian. *nominal*: ρ̄ and ρ_0 at the truth; *50 % off*: both at 150 % of C_roll "
        "and CdAf and 50 % of W (a slightly different problem, hence the different optimum). "
        "Times are medians of "
     << kRepetitions
     << " solves in this run and vary from run to run (docs/benchmarks.md has the benchmark); "
        "the RTI step is one linearization and one Riccati solve from the same start.\n\n"
     << accuracy.str() << "\n"
     << "Time against the horizon (rich data, nominal start; median of 3 solves, iterations in "
        "brackets):\n\n"
     << scaling << "\n"
     << "Robustness: the same window with the arrival at the truth and the initial guess ρ_0 at "
        "a multiple of the truth (every start has the same optimum); Δρ is the largest relative "
        "difference from the SQP's optimum from the nominal start:\n\n"
     << robustness << "\n";
  return md.str();
}

}  // namespace longhaul::apps
