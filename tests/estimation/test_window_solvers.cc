// The same MHE window (3.17) solved by every back end: the SQP (the reference, converged to a
// scaled step of 1e-10), Ceres single shooting, Ipopt (full NLP), on rich and poor constructed
// windows, from the nominal and from 50 %-off initial guesses; Ceres multiple shooting tends to
// the exact optimum as its process-noise deviation shrinks; failures are statuses.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include "estimation/arrival.h"
#include "estimation/ceres/ceres_window_solver.h"
#include "estimation/ipopt/ipopt_window_solver.h"
#include "estimation/mhe_runner.h"
#include "estimation/sqp.h"
#include "estimation/window_solver.h"
#include "problems/constructed.h"
#include "tests/estimation/window_fixtures.h"

namespace longhaul {
namespace {

using testing::ConstructedLog;
using testing::MakeWindow;
using testing::TruckWithGuess;
using testing::TrueValue;

using testing::kA;
using testing::kC;
using testing::kW;

// The agreement: estimates to 1e-6 relative, objective to 1e-8 relative. Each back end
// stops on its own test (SQP: scaled step ≤ 1e-10; Ceres: relative cost change ≤ 1e-15 or step
// ≤ 1e-13; Ipopt: scaled NLP error ≤ 1e-10), all far inside these bounds: a parameter off by
// 1e-6 of its value raises J by ½(1e-6 ρ/σ_ρ)² ≈ 1e-12, so an objective within 1e-8 alone would
// not pin the estimates down — both are checked.
constexpr double kEstimateTolerance = 1e-6;
constexpr double kObjectiveTolerance = 1e-8;

struct Case {
  ConstructedKind kind;
  std::vector<TruckParameter> estimated;
  bool poor_guess;  // 150 % of C_roll and CdAf, 50 % of W (otherwise the truth)
};

std::string CaseName(const ::testing::TestParamInfo<Case>& info) {
  std::string name = info.param.kind == ConstructedKind::kRich ? "Rich" : "Poor";
  for (TruckParameter p : info.param.estimated) name += ParameterName(p);
  return name + (info.param.poor_guess ? "FromPoorGuess" : "FromTruth");
}

class WindowSolvers : public ::testing::TestWithParam<Case> {
 protected:
  // A 7 s window (N = 70, Table 6.2) of a 30 s constructed log with Table 6.3 noise.
  MheWindow Window(int horizon = 70) const {
    const Case& c = GetParam();
    const MeasurementLog log = ConstructedLog(c.kind, 30.0, 21);
    std::vector<double> guess;
    for (TruckParameter p : c.estimated) {
      const double truth = TrueValue(p);
      guess.push_back(!c.poor_guess ? truth : p == kW ? 0.5 * truth : 1.5 * truth);
    }
    return MakeWindow(log, c.estimated, TruckWithGuess(c.estimated, guess), horizon, 60);
  }
};

TEST_P(WindowSolvers, AgreeWithTheSqpOptimum) {
  const MheWindow window = Window();
  const int np = window.num_parameters();
  MheVariables reference = window.InitialGuess();
  const SolverSummary sqp = SqpSolver(70, np).Solve(window, &reference);
  ASSERT_TRUE(sqp.converged()) << sqp.FullReport();
  for (const auto& [kind, hessian] :
       {std::pair{WindowSolverKind::kCeres, IpoptHessian::kExact},
        std::pair{WindowSolverKind::kIpopt, IpoptHessian::kExact},
        std::pair{WindowSolverKind::kIpopt, IpoptHessian::kGaussNewton}}) {
    WindowSolverOptions options;
    options.ipopt.hessian = hessian;
    auto solver = MakeWindowSolver(kind, 70, np, options);
    MheVariables z = window.InitialGuess();
    const SolverSummary summary = solver->Solve(window, &z);
    ASSERT_TRUE(summary.converged()) << summary.FullReport();
    double worst = 0.0;
    for (int j = 0; j < np; ++j) {
      const double relative = std::abs(z.rho(j) - reference.rho(j)) / std::abs(reference.rho(j));
      worst = std::max(worst, relative);
      EXPECT_LT(relative, kEstimateTolerance)
          << WindowSolverName(kind) << " " << ParameterName(window.estimated()[j]) << ": "
          << z.rho(j) << " vs sqp " << reference.rho(j);
    }
    const double objective =
        std::abs(summary.final_cost - sqp.final_cost) / std::abs(sqp.final_cost);
    EXPECT_LT(objective, kObjectiveTolerance) << WindowSolverName(kind);
    // Both exact formulations end on the dynamics (Ceres simulates them; Ipopt to 1e-10).
    EXPECT_LT(summary.max_defect, 1e-8) << WindowSolverName(kind);
    std::printf("%-6s %-14s %-28s estimates %.2e objective %.2e iterations %3d time %8.0f us\n",
                WindowSolverName(kind), IpoptHessianName(hessian),
                CaseName({GetParam(), 0}).c_str(), worst, objective, summary.iterations,
                summary.time_us);
  }
}

std::vector<Case> Cases() {
  std::vector<Case> cases;
  for (ConstructedKind kind : {ConstructedKind::kRich, ConstructedKind::kPoor}) {
    for (const std::vector<TruckParameter>& estimated :
         {std::vector<TruckParameter>{kC}, std::vector<TruckParameter>{kA},
          std::vector<TruckParameter>{kW}, std::vector<TruckParameter>{kC, kA, kW}}) {
      for (bool poor_guess : {false, true}) cases.push_back({kind, estimated, poor_guess});
    }
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Windows, WindowSolvers, ::testing::ValuesIn(Cases()), CaseName);

// The joint window from 50 %-off guesses, for the tests below.
MheWindow JointWindow() {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 30.0, 21);
  const std::vector<TruckParameter> estimated = {kC, kA, kW};
  return MakeWindow(log, estimated, TruckWithGuess(estimated, {0.0072, 7.155, 2.5}), 70, 60);
}

double WorstRelativeError(const ParameterVector& estimate, const ParameterVector& reference) {
  return ((estimate - reference).cwiseAbs().array() / reference.cwiseAbs().array()).maxCoeff();
}

// Multiple shooting is a penalty method: with process-noise deviations σ_w = c·(1e-2 m, 1e-3 m/s)
// its optimum differs from (3.17)'s by O(c²) — J below the exact optimum (the dynamics are
// relaxed), the defects and the estimates off by amounts that shrink 100-fold per decade of c.
TEST(CeresMultipleShooting, TendsToTheExactOptimumAsTheProcessNoiseShrinks) {
  const MheWindow window = JointWindow();
  MheVariables exact = window.InitialGuess();
  const SolverSummary sqp = SqpSolver(70, 3).Solve(window, &exact);
  ASSERT_TRUE(sqp.converged()) << sqp.FullReport();
  struct Point {
    double scale, estimate_error, objective_gap, defect;
  };
  std::vector<Point> points;
  for (double scale : {10.0, 1.0, 0.1, 0.01}) {
    CeresOptions options;
    options.formulation = CeresFormulation::kMultipleShooting;
    options.process_noise_s = 1e-2 * scale;
    options.process_noise_v = 1e-3 * scale;
    CeresWindowSolver solver(70, 3, options);
    MheVariables z = window.InitialGuess();
    const SolverSummary summary = solver.Solve(window, &z);
    ASSERT_TRUE(summary.converged()) << summary.FullReport();
    points.push_back({scale, WorstRelativeError(z.rho, exact.rho),
                      (summary.final_cost - sqp.final_cost) / sqp.final_cost, summary.max_defect});
    std::printf(
        "ceres-ms sigma_w = %g x (1e-2 m, 1e-3 m/s): estimates %.3e, objective %.3e, "
        "max defect %.3e, %d iterations\n",
        scale, points.back().estimate_error, points.back().objective_gap, points.back().defect,
        summary.iterations);
  }
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    // O(c²): a factor 100 per decade; [50, 200] allows the next order's share.
    EXPECT_LT(points[i].objective_gap, 0.0) << points[i].scale;
    const double objective_ratio = points[i].objective_gap / points[i + 1].objective_gap;
    EXPECT_GT(objective_ratio, 50.0) << points[i].scale;
    EXPECT_LT(objective_ratio, 200.0) << points[i].scale;
    const double defect_ratio = points[i].defect / points[i + 1].defect;
    EXPECT_GT(defect_ratio, 50.0) << points[i].scale;
    EXPECT_LT(defect_ratio, 200.0) << points[i].scale;
  }
  // The estimates follow until they reach the two solvers' own convergence (≈ 1e-9).
  EXPECT_GT(points[0].estimate_error / points[1].estimate_error, 30.0);
  EXPECT_GT(points[1].estimate_error / points[2].estimate_error, 30.0);
  EXPECT_LT(points[2].estimate_error, kEstimateTolerance);
  // The default deviations (1e-3 m, 1e-4 m/s) are the c = 0.1 point.
  EXPECT_EQ(CeresOptions{}.process_noise_s, 1e-3);
  EXPECT_EQ(CeresOptions{}.process_noise_v, 1e-4);
}

// Data made with C_roll = −0.01: the unconstrained optimum (the SQP's) is negative; with the
// bound C_roll ≥ 0 every bounded solver ends on it, Ceres (with its active-set step) and Ipopt
// at the same objective, multiple shooting at most its penalty gap below.
TEST(WindowSolverBounds, AnActiveBoundGivesTheBoundedOptimum) {
  models::TruckParams truth;
  truth.C_roll = -0.01;
  ConstructOptions construct;
  construct.duration = 30.0;
  construct.seed = 3;
  const MeasurementLog log = ConstructData(truth, construct);
  const MheWindow window = MakeWindow(log, {kC}, models::TruckParams{}, 70, 60);
  MheVariables free = window.InitialGuess();
  ASSERT_TRUE(SqpSolver(70, 1).Solve(window, &free).converged());
  ASSERT_LT(free.rho(0), -0.005);
  std::map<WindowSolverKind, SolverSummary> bounded;
  for (WindowSolverKind kind : {WindowSolverKind::kCeres, WindowSolverKind::kCeresMultipleShooting,
                                WindowSolverKind::kIpopt}) {
    MheVariables z = window.InitialGuess();
    const SolverSummary summary = MakeWindowSolver(kind, 70, 1)->Solve(window, &z);
    ASSERT_TRUE(summary.converged()) << summary.FullReport();
    // Ipopt stays strictly inside (interior point, bound_relax_factor 0) by about μ / ∂J/∂ρ.
    EXPECT_GE(z.rho(0), 0.0) << WindowSolverName(kind);
    EXPECT_LT(z.rho(0), 1e-10) << WindowSolverName(kind);
    bounded[kind] = summary;
    // Unbounded, each back end finds the SQP's negative optimum.
    WindowSolverOptions unbounded;
    unbounded.ceres.bound_parameters = unbounded.ipopt.bound_parameters = false;
    MheVariables y = window.InitialGuess();
    ASSERT_TRUE(MakeWindowSolver(kind, 70, 1, unbounded)->Solve(window, &y).converged());
    EXPECT_NEAR(y.rho(0), free.rho(0), 1e-5 * std::abs(free.rho(0))) << WindowSolverName(kind);
  }
  const double ceres = bounded[WindowSolverKind::kCeres].final_cost;
  const double ipopt = bounded[WindowSolverKind::kIpopt].final_cost;
  EXPECT_NEAR(ceres, ipopt, kObjectiveTolerance * ipopt);
  const double multiple = bounded[WindowSolverKind::kCeresMultipleShooting].final_cost;
  EXPECT_LE(multiple, ipopt);
  EXPECT_GT(multiple, ipopt * (1.0 - 1e-5));
  EXPECT_NE(bounded[WindowSolverKind::kCeres].message.find("bound active"), std::string::npos);
}

// A solver object is reused window after window (the runner does): after a window with an
// active bound it solves the next one as a fresh object would.
TEST(WindowSolverBounds, AReusedSolverForgetsTheLastWindow) {
  models::TruckParams truth;
  truth.C_roll = -0.01;
  ConstructOptions construct;
  construct.duration = 30.0;
  const MeasurementLog negative = ConstructData(truth, construct);
  const MeasurementLog normal = ConstructedLog(ConstructedKind::kRich, 30.0, 8);
  const MheWindow first = MakeWindow(negative, {kC}, models::TruckParams{}, 70, 60);
  const MheWindow second = MakeWindow(normal, {kC}, models::TruckParams{}, 70, 100);
  for (WindowSolverKind kind : {WindowSolverKind::kCeres, WindowSolverKind::kCeresMultipleShooting,
                                WindowSolverKind::kIpopt}) {
    auto reused = MakeWindowSolver(kind, 70, 1);
    MheVariables z = first.InitialGuess();
    ASSERT_TRUE(reused->Solve(first, &z).usable());
    z = second.InitialGuess();
    const SolverSummary again = reused->Solve(second, &z);
    MheVariables fresh = second.InitialGuess();
    const SolverSummary once = MakeWindowSolver(kind, 70, 1)->Solve(second, &fresh);
    ASSERT_TRUE(again.converged() && once.converged()) << again.FullReport() << once.FullReport();
    EXPECT_NEAR(z.rho(0), fresh.rho(0), 1e-9 * fresh.rho(0)) << WindowSolverName(kind);
    EXPECT_GT(z.rho(0), 0.0);
  }
}

// The moving-horizon runner with every back end: over a 15 s rich log (81 windows, C_roll and W,
// updated arrival) the estimate trajectories of Ceres and Ipopt equal the SQP's (each window to
// convergence) sample by sample. Measured in reported standard deviations σ of each sample
// (relative differences are meaningless where an early 7 s estimate passes near zero): Ceres
// stops on a relative cost change of 1e-15, i.e. at ≈ sqrt(2·1e-15·J) ≈ 4e-7 σ from the optimum,
// which the arrival cost carries on, so 1e-5 σ; multiple shooting differs by its penalty bias
// (measured 2.5e-5 σ), so 1e-3 σ.
TEST(MheRunnerBackends, EveryBackendGivesTheSqpTrajectory) {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 15.0, 6);
  MheOptions options;
  options.estimated = {kC, kW};
  options.initial.resize(2);
  options.initial << 0.0072, 2.5;
  options.converge = true;
  const MheResult reference = RunMhe(log, models::TruckParams{}, options);
  ASSERT_EQ(reference.samples.size(), 81u);
  ASSERT_EQ(reference.failed_steps, 0);
  for (WindowSolverKind kind : {WindowSolverKind::kCeres, WindowSolverKind::kCeresMultipleShooting,
                                WindowSolverKind::kIpopt}) {
    options.window_solver = kind;
    const MheResult result = RunMhe(log, models::TruckParams{}, options);
    ASSERT_EQ(result.samples.size(), reference.samples.size());
    EXPECT_EQ(result.failed_steps, 0) << result.first_failure;
    const double tolerance = kind == WindowSolverKind::kCeresMultipleShooting ? 1e-3 : 1e-5;
    double worst = 0.0;
    for (std::size_t i = 0; i < result.samples.size(); ++i) {
      const MheSample& a = result.samples[i];
      const MheSample& b = reference.samples[i];
      EXPECT_EQ(a.status, SolverStatus::kConverged) << i;
      for (int j = 0; j < 2; ++j) {
        const double error = std::abs(a.estimate(j) - b.estimate(j)) / b.deviation(j);
        worst = std::max(worst, error);
        EXPECT_LT(error, tolerance) << WindowSolverName(kind) << " sample " << i;
        // The covariance is formed at each back end's solution too.
        EXPECT_NEAR(a.deviation(j), b.deviation(j), 1e-4 * b.deviation(j));
      }
    }
    std::printf(
        "runner %-8s: worst difference from the sqp trajectory %.2e sigma, median "
        "step %.0f us\n",
        WindowSolverName(kind), worst, StepTimeStatistics(result).median);
  }
  // The default is the RTI of the thesis, untouched.
  EXPECT_EQ(MheOptions{}.window_solver, WindowSolverKind::kSqp);
}

// A strong arrival (the updated arrival cost after 28 s: Π ≈ 3e7 on C_roll, i.e. σ ≈ 1.9e-4)
// makes the gradient entries of C_roll large and their round-off comparable to Ipopt's tol in
// Ipopt's own gradient-based scaling: on this window it stops with
// Search_Direction_Becomes_Too_Small (measured: 5 of 431 windows of a 50 s log, 38 of 5931 of a
// 600 s log). Scaled by the deviations (IpoptOptions::user_scaling, the default) it converges
// to the SQP's optimum.
TEST(IpoptScaling, UserScalingConvergesUnderAStrongArrival) {
  ConstructOptions construct;
  construct.duration = 50.0;
  construct.seed = 1;
  const MeasurementLog log = ConstructData(models::TruckParams{}, construct);
  MheWindow window = MakeWindow(log, {kC}, TruckWithGuess({kC}, {0.0072}), 70, 0);
  // The runner's sequence by hand (the SQP to convergence, shift, updated arrival) up to the
  // window at sample 280.
  SqpSolver sqp(70, 1);
  MheVariables z = window.InitialGuess();
  const std::size_t target = 280;
  for (std::size_t start = 0;; ++start) {
    if (start > 0) {
      window.SetMeasurements(log, start);
      for (int k = 0; k < 70; ++k) z.x[k] = z.x[k + 1];
      for (int k = 0; k + 1 < 70; ++k) z.u[k] = z.u[k + 1];
      z.u[69] = {log.Column("tau")[start + 69], log.Column("theta")[start + 69]};
      z.x[70] = window.StageTransition<double>(69, z.x[69], z.u[69](0), z.u[69](1), z.rho.data());
    }
    if (start == target) break;
    ASSERT_TRUE(sqp.Solve(window, &z).converged()) << start;
    ArrivalCost next;
    ASSERT_TRUE(UpdatedArrival(window, z, &next)) << start;
    window.SetArrival(next);
  }
  ASSERT_GT(window.arrival().information(2, 2), 1e7);
  MheVariables reference = z;
  ASSERT_TRUE(sqp.Solve(window, &reference).converged());
  IpoptOptions options;
  MheVariables scaled = z;
  const SolverSummary user = IpoptWindowSolver(70, 1, options).Solve(window, &scaled);
  EXPECT_TRUE(user.converged()) << user.FullReport();
  EXPECT_EQ(user.backend.status_text, "Solve_Succeeded");
  EXPECT_NEAR(scaled.rho(0), reference.rho(0), kEstimateTolerance * reference.rho(0));
  // Ipopt's own gradient-based scaling is what the user scaling replaces: on this window it
  // stopped at Search_Direction_Becomes_Too_Small on the machine that wrote this test, and
  // converged after the linearization's last bits changed (issue 14's smaller Jet). Which of the
  // two happens is a matter of rounding; what must hold either way is that it never returns a
  // wrong number as a success: a failure is a status, a success is the reference's optimum.
  options.user_scaling = false;
  MheVariables unscaled = z;
  const SolverSummary gradient = IpoptWindowSolver(70, 1, options).Solve(window, &unscaled);
  if (gradient.converged()) {
    EXPECT_NEAR(unscaled.rho(0), reference.rho(0), kEstimateTolerance * reference.rho(0))
        << gradient.FullReport();
  } else {
    EXPECT_NE(gradient.status, SolverStatus::kConverged) << gradient.FullReport();
    EXPECT_FALSE(gradient.backend.status_text.empty());
  }
}

// A measurement that is not finite: every back end reports kNonFinite and leaves z alone.
TEST(WindowSolverFailures, NonFiniteDataIsAStatus) {
  const MeasurementLog log = ConstructedLog(ConstructedKind::kRich, 10.0, 1);
  const MheWindow window = testing::WindowWithNonFiniteSpeed(log);
  for (WindowSolverKind kind : kAllWindowSolvers) {
    MheVariables z = window.InitialGuess();
    z.x[5](1) = 20.0;
    const MheVariables before = z;
    const SolverSummary summary = MakeWindowSolver(kind, 20, 1)->Solve(window, &z);
    EXPECT_EQ(summary.status, SolverStatus::kNonFinite) << summary.FullReport();
    EXPECT_FALSE(summary.usable());
    EXPECT_FALSE(summary.message.empty());
    EXPECT_EQ(z.rho, before.rho) << WindowSolverName(kind);
  }
}

// An iteration limit is reported with the back end's own code: Ceres NO_CONVERGENCE, Ipopt
// Maximum_Iterations_Exceeded (−1). Ipopt's limited-memory Hessian is slow on this
// ill-conditioned window (measured: Solved_To_Acceptable_Level after 50 iterations with the
// user scaling, 7.7e-7 from the SQP's estimates; 41 % off after 500 with Ipopt's own scaling);
// here it is stopped at 30.
TEST(WindowSolverFailures, IterationLimitsAreReported) {
  const MheWindow window = JointWindow();
  WindowSolverOptions options;
  options.ceres.max_iterations = 1;
  options.ipopt.max_iterations = 1;
  for (WindowSolverKind kind : {WindowSolverKind::kCeres, WindowSolverKind::kCeresMultipleShooting,
                                WindowSolverKind::kIpopt}) {
    MheVariables z = window.InitialGuess();
    const SolverSummary summary = MakeWindowSolver(kind, 70, 3, options)->Solve(window, &z);
    EXPECT_EQ(summary.status, SolverStatus::kMaxIterations) << summary.FullReport();
    EXPECT_FALSE(summary.backend.status_text.empty());
    EXPECT_TRUE(z.rho.allFinite());
  }
  options.ipopt.hessian = IpoptHessian::kLimitedMemory;
  options.ipopt.max_iterations = 30;
  MheVariables z = window.InitialGuess();
  const SolverSummary lbfgs =
      MakeWindowSolver(WindowSolverKind::kIpopt, 70, 3, options)->Solve(window, &z);
  EXPECT_EQ(lbfgs.status, SolverStatus::kMaxIterations) << lbfgs.FullReport();
  EXPECT_EQ(lbfgs.backend.status_code, -1);
  EXPECT_EQ(lbfgs.backend.status_text, "Maximum_Iterations_Exceeded");
  EXPECT_EQ(lbfgs.iterations, 30);
}

TEST(WindowSolverFailures, IpoptStatusesMapOntoTheSummary) {
  EXPECT_EQ(FromIpoptStatus(0), SolverStatus::kConverged);  // Solve_Succeeded
  EXPECT_EQ(FromIpoptStatus(1), SolverStatus::kConverged);  // Solved_To_Acceptable_Level
  EXPECT_EQ(FromIpoptStatus(-1), SolverStatus::kMaxIterations);
  EXPECT_EQ(FromIpoptStatus(-4), SolverStatus::kMaxIterations);
  EXPECT_EQ(FromIpoptStatus(-2), SolverStatus::kLineSearchFailed);
  EXPECT_EQ(FromIpoptStatus(3), SolverStatus::kLineSearchFailed);
  EXPECT_EQ(FromIpoptStatus(-3), SolverStatus::kSingularKkt);
  EXPECT_EQ(FromIpoptStatus(-13), SolverStatus::kNonFinite);
  for (int failure : {2, 4, 5, 6, -10, -11, -12, -100, -101, -102, -199}) {
    EXPECT_EQ(FromIpoptStatus(failure), SolverStatus::kBackendFailure) << failure;
    EXPECT_STRNE(IpoptStatusName(failure), "unknown Ipopt status") << failure;
  }
  EXPECT_STREQ(IpoptStatusName(-13), "Invalid_Number_Detected");
}

TEST(WindowSolverOptions, DefaultsAreValidAndBadOnesRejected) {
  std::string why;
  EXPECT_TRUE(WindowSolverOptions{}.IsValid(&why)) << why;
  CeresOptions ceres;
  ceres.process_noise_v = 0.0;
  EXPECT_FALSE(ceres.IsValid(&why));
  EXPECT_NE(why.find("process-noise"), std::string::npos);
  EXPECT_THROW(CeresWindowSolver(10, 1, ceres), OptionError);
  IpoptOptions ipopt;
  ipopt.tolerance = -1.0;
  EXPECT_FALSE(ipopt.IsValid(&why));
  EXPECT_NE(why.find("tolerance"), std::string::npos);
  EXPECT_THROW(IpoptWindowSolver(10, 1, ipopt), OptionError);
  for (WindowSolverKind kind : kAllWindowSolvers) {
    EXPECT_EQ(ParseWindowSolver(WindowSolverName(kind)), kind);
    EXPECT_EQ(MakeWindowSolver(kind, 10, 2)->kind(), kind);
  }
  try {
    ParseWindowSolver("acados");
    ADD_FAILURE() << "no exception";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("ceres-ms"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ParseIpoptHessian("limited-memory"), IpoptHessian::kLimitedMemory);
  EXPECT_THROW(ParseIpoptHessian("bfgs"), OptionError);
}

}  // namespace
}  // namespace longhaul
