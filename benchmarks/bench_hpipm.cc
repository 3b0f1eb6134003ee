// longhaul's Riccati KKT solve (3.11) beside HPIPM (github.com/giaf/hpipm, the Riccati OCP-QP
// solver of acados, on BLASFEO's AVX2 kernels) on the same truck window QP (issue 14). Built only
// with -DLONGHAUL_PEER_HPIPM=ON or -DHPIPM_ROOT=<prefix> (see benchmarks/CMakeLists.txt); the
// project never needs HPIPM.
//
//   build/benchmarks/bench_hpipm --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//
// The mapping of the window's QP (problems/mhe_window.h) onto HPIPM's OCP QP
//   min Σ_k ½x_kᵀQ_kx_k + ½u_kᵀR_ku_k + q_kᵀx_k + r_kᵀu_k   s.t. x_{k+1} = A_kx_k + B_ku_k + b_k:
//   x_k = ξ_k = (Δs, Δv, Δρ) (nx = 2 + n_ρ, k = 0..N), u_k = (Δτ, Δθ) (nu = 2, none at k = N),
//   A_k = [A E; 0 I], B_k = [B; 0], b_k = (defect, 0),
//   Q_k = diag(Q_x, 0), q_k = (Q_x(x_k − x^m_k), 0), R_k = Q_u, r_k = Q_u(u_k − u^m_k),
//   and the arrival cost on stage 0: Q_0 += Π, q_0 += Π(ξ_0 − ξ̄).
// With no inequality constraints one HPIPM IPM "iteration" is one Riccati factorization and solve.
//
// BM_Alternated/<N> times the two solvers alternately in one loop (each solve timed on its own
// by steady_clock), so that both see the same machine load; its counters are the medians of the
// per-solve times and their ratio. Before timing, the two steps are compared: they must agree to
// kAgreement relative (see below), or the benchmark reports an error.
#include <benchmark/benchmark.h>

extern "C" {
#include <hpipm_d_ocp_qp.h>
#include <hpipm_d_ocp_qp_dim.h>
#include <hpipm_d_ocp_qp_ipm.h>
#include <hpipm_d_ocp_qp_sol.h>
}

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "benchmarks/mhe_window_fixture.h"
#include "estimation/kkt.h"

namespace {

using namespace longhaul;

// Both solvers solve the same strictly convex equality-constrained QP in double precision by a
// Riccati recursion; the step's relative error of each is a small multiple of eps times the
// condition of the reduced Hessians (the test suite asks the same 1e-9 of longhaul's back ends
// against dense LU, tests/estimation/test_kkt.cc). A larger difference is a mapping error.
// The check is made on the window's QP linearized at the measurements (InitialGuess), whose step
// is of the size of the measurement noise. At the warm start the step is ~1e-9 of the parameters
// (the window is nearly converged), so its relative rounding error is ~1e-6 for every solver:
// dense LU and UMFPACK differ by as much there. That difference is reported as the counter
// warm_difference. The matrices, and so the work, are the same in both QPs.
constexpr double kAgreement = 1e-9;

// The window's QP linearized at the measurements: the agreement check's QP.
WindowQp ColdQp(const benchmarks::MheWindowFixture& fixture) {
  WindowQp qp = fixture.window.MakeQp();
  fixture.window.Linearize(fixture.window.InitialGuess(), &qp);
  return qp;
}

class HpipmWindow;
bool SameStep(const WindowQp& qp, HpipmWindow* hpipm, KktSolver* longhaul, std::string* why);

constexpr int kNp = 3;
constexpr int kNx = 2 + kNp;
constexpr int kNu = 2;

// HPIPM's OCP QP of one window, in memory owned here.
class HpipmWindow {
 public:
  HpipmWindow(const WindowQp& qp, int ric_alg) : horizon_(qp.horizon) {
    const int n = horizon_;
    nx_.assign(n + 1, kNx);
    nu_.assign(n + 1, kNu);
    nu_[n] = 0;
    zeros_.assign(n + 1, 0);
    dim_memory_.resize(d_ocp_qp_dim_memsize(n));
    d_ocp_qp_dim_create(n, &dim_, dim_memory_.data());
    d_ocp_qp_dim_set_all(nx_.data(), nu_.data(), zeros_.data(), zeros_.data(), zeros_.data(),
                         zeros_.data(), &dim_);
    qp_memory_.resize(d_ocp_qp_memsize(&dim_));
    d_ocp_qp_create(&dim_, &qp_, qp_memory_.data());
    sol_memory_.resize(d_ocp_qp_sol_memsize(&dim_));
    d_ocp_qp_sol_create(&dim_, &sol_, sol_memory_.data());
    arg_memory_.resize(d_ocp_qp_ipm_arg_memsize(&dim_));
    d_ocp_qp_ipm_arg_create(&dim_, &arg_, arg_memory_.data());
    d_ocp_qp_ipm_arg_set_default(SPEED_ABS, &arg_);
    d_ocp_qp_ipm_arg_set_ric_alg(&ric_alg, &arg_);
    ws_memory_.resize(d_ocp_qp_ipm_ws_memsize(&dim_, &arg_));
    d_ocp_qp_ipm_ws_create(&dim_, &arg_, &ws_, ws_memory_.data());
    Set(qp);
  }
  HpipmWindow(const HpipmWindow&) = delete;
  HpipmWindow& operator=(const HpipmWindow&) = delete;

  // Copies the window's QP into HPIPM's (column-major arrays, as HPIPM's setters take them).
  void Set(const WindowQp& qp) {
    for (int k = 0; k <= horizon_; ++k) {
      Eigen::Matrix<double, kNx, kNx> Q = Eigen::Matrix<double, kNx, kNx>::Zero();
      Q.topLeftCorner<2, 2>() = qp.state_weight.asDiagonal();
      Eigen::Matrix<double, kNx, 1> q = Eigen::Matrix<double, kNx, 1>::Zero();
      q.head<2>() = qp.state_gradient[k];
      if (k == 0) {
        Q += qp.arrival_information;
        q += qp.arrival_gradient;
      }
      d_ocp_qp_set_Q(k, Q.data(), &qp_);
      d_ocp_qp_set_q(k, q.data(), &qp_);
      if (k == horizon_) break;
      const StageLinearization& stage = qp.dynamics[k];
      Eigen::Matrix<double, kNx, kNx> A = Eigen::Matrix<double, kNx, kNx>::Identity();
      A.topLeftCorner<2, 2>() = stage.A;
      A.topRightCorner<2, kNp>() = stage.E;
      Eigen::Matrix<double, kNx, kNu> B = Eigen::Matrix<double, kNx, kNu>::Zero();
      B.topRows<2>() = stage.B;
      Eigen::Matrix<double, kNx, 1> b = Eigen::Matrix<double, kNx, 1>::Zero();
      b.head<2>() = stage.defect;
      Eigen::Matrix2d R = qp.input_weight.asDiagonal();
      Eigen::Matrix<double, kNu, kNx> S = Eigen::Matrix<double, kNu, kNx>::Zero();
      Eigen::Vector2d r = qp.input_gradient[k];
      d_ocp_qp_set_A(k, A.data(), &qp_);
      d_ocp_qp_set_B(k, B.data(), &qp_);
      d_ocp_qp_set_b(k, b.data(), &qp_);
      d_ocp_qp_set_R(k, R.data(), &qp_);
      d_ocp_qp_set_S(k, S.data(), &qp_);
      d_ocp_qp_set_r(k, r.data(), &qp_);
    }
  }

  int Solve() {
    d_ocp_qp_ipm_solve(&qp_, &sol_, &arg_, &ws_);
    int status = 0;
    d_ocp_qp_ipm_get_status(&ws_, &status);
    return status;
  }

  // The solution as a WindowStep.
  void Get(WindowStep* step) {
    Eigen::Matrix<double, kNx, 1> x;
    for (int k = 0; k <= horizon_; ++k) {
      d_ocp_qp_sol_get_x(k, &sol_, x.data());
      step->dx[k] = x.head<2>();
      if (k == 0) step->drho = x.tail<kNp>();
      if (k < horizon_) d_ocp_qp_sol_get_u(k, &sol_, step->du[k].data());
    }
  }

 private:
  int horizon_;
  std::vector<int> nx_, nu_, zeros_;
  std::vector<char> dim_memory_, qp_memory_, sol_memory_, arg_memory_, ws_memory_;
  d_ocp_qp_dim dim_;
  d_ocp_qp qp_;
  d_ocp_qp_sol sol_;
  d_ocp_qp_ipm_arg arg_;
  d_ocp_qp_ipm_ws ws_;
};

// ‖a − b‖∞ / ‖b‖∞ per block (states, each input in its own units, each parameter), the worst.
double RelativeDifference(const WindowStep& a, const WindowStep& b) {
  double ds = 0, ns = 0;
  for (std::size_t k = 0; k < b.dx.size(); ++k) {
    ds = std::max(ds, (a.dx[k] - b.dx[k]).cwiseAbs().maxCoeff());
    ns = std::max(ns, b.dx[k].cwiseAbs().maxCoeff());
  }
  double worst = ds / ns;
  for (int i = 0; i < 2; ++i) {
    double d = 0, scale = 0;
    for (std::size_t k = 0; k < b.du.size(); ++k) {
      d = std::max(d, std::abs(a.du[k](i) - b.du[k](i)));
      scale = std::max(scale, std::abs(b.du[k](i)));
    }
    worst = std::max(worst, d / scale);
  }
  for (int j = 0; j < b.drho.size(); ++j) {
    worst = std::max(worst, std::abs(a.drho(j) - b.drho(j)) / std::abs(b.drho(j)));
  }
  return worst;
}

// Checks that HPIPM and longhaul return the same step on `qp`; false with the reason in *why.
bool SameStep(const WindowQp& qp, HpipmWindow* hpipm, KktSolver* longhaul, std::string* why) {
  WindowStep ours, theirs;
  ours.Resize(qp.horizon, kNp);
  theirs.Resize(qp.horizon, kNp);
  if (longhaul->Solve(qp, &ours) != KktStatus::kOk) {
    *why = "longhaul's Riccati solve failed";
    return false;
  }
  const int status = hpipm->Solve();
  if (status != 0) {
    *why = "HPIPM status " + std::to_string(status);
    return false;
  }
  hpipm->Get(&theirs);
  const double difference = RelativeDifference(theirs, ours);
  if (!(difference <= kAgreement)) {
    char text[120];
    std::snprintf(text, sizeof text, "HPIPM and longhaul differ by %.3g relative", difference);
    *why = text;
    return false;
  }
  return true;
}

void BM_HpipmSolve(benchmark::State& state, int ric_alg) {
  const int horizon = static_cast<int>(state.range(0));
  const benchmarks::MheWindowFixture fixture(horizon);
  const WindowQp cold = ColdQp(fixture);
  HpipmWindow hpipm(cold, ric_alg);
  auto longhaul = MakeKktSolver(KktBackend::kRiccati, horizon, kNp);
  std::string why;
  if (!SameStep(cold, &hpipm, longhaul.get(), &why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  const WindowQp qp = fixture.Qp();
  hpipm.Set(qp);
  for (auto _ : state) benchmark::DoNotOptimize(hpipm.Solve());
  state.counters["N"] = horizon;
}

// The baseline in this binary: longhaul's Riccati back end on the same QP.
void BM_KktSolve(benchmark::State& state) {
  const int horizon = static_cast<int>(state.range(0));
  const benchmarks::MheWindowFixture fixture(horizon);
  const WindowQp qp = fixture.Qp();
  auto solver = MakeKktSolver(KktBackend::kRiccati, horizon, kNp);
  WindowStep step;
  step.Resize(horizon, kNp);
  for (auto _ : state) {
    benchmark::DoNotOptimize(solver->Solve(qp, &step));
    benchmark::DoNotOptimize(step.drho.data());
  }
  state.counters["N"] = horizon;
}

double Median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// Alternated: per iteration one longhaul solve and one HPIPM solve (square-root Riccati),
// each timed; the counters are medians over all iterations [µs] and HPIPM / longhaul.
void BM_Alternated(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const int horizon = static_cast<int>(state.range(0));
  const benchmarks::MheWindowFixture fixture(horizon);
  const WindowQp cold = ColdQp(fixture);
  HpipmWindow hpipm(cold, 1);
  auto longhaul = MakeKktSolver(KktBackend::kRiccati, horizon, kNp);
  std::string why;
  if (!SameStep(cold, &hpipm, longhaul.get(), &why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  const WindowQp qp = fixture.Qp();
  hpipm.Set(qp);
  WindowStep step;
  step.Resize(horizon, kNp);
  std::vector<double> ours, theirs;
  ours.reserve(1 << 16);
  theirs.reserve(1 << 16);
  for (auto _ : state) {
    const auto t0 = Clock::now();
    benchmark::DoNotOptimize(longhaul->Solve(qp, &step));
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(hpipm.Solve());
    const auto t2 = Clock::now();
    if (ours.size() < ours.capacity()) {
      ours.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      theirs.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
    }
  }
  const double ours_median = Median(ours);
  const double theirs_median = Median(theirs);
  state.counters["N"] = horizon;
  state.counters["longhaul_us"] = ours_median;
  state.counters["hpipm_us"] = theirs_median;
  state.counters["longhaul/hpipm"] = ours_median / theirs_median;
  WindowStep theirs_step;
  theirs_step.Resize(horizon, kNp);
  hpipm.Get(&theirs_step);
  state.counters["warm_difference"] = RelativeDifference(theirs_step, step);
}

BENCHMARK(BM_KktSolve)
    ->Name("BM_KktSolve/riccati")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_HpipmSolve, square_root, 1)
    ->Name("BM_HpipmSolve/square_root")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_HpipmSolve, classical, 0)
    ->Name("BM_HpipmSolve/classical")
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Alternated)
    ->Arg(50)
    ->Arg(70)
    ->Arg(140)
    ->Arg(280)
    ->Arg(560)
    ->Iterations(2000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
