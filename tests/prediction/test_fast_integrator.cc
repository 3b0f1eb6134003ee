// The fast integrator: its modes are the models' closed loops (5.3)/(5.6) on each side of the
// saturation, its hand-derived Jacobian agrees with autodiff, it converges at fourth order
// (through saturation switches and the sliding mode), to the same limit as the thesis form, and
// the criterion: on 3 km its error against the thesis form at ds = 0.01 m is no larger
// than the thesis form's at ds = 1 m, on speed and torque.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "models/closed_loop.h"
#include "prediction/fast_closed_loop.h"
#include "prediction/fast_integrator.h"
#include "prediction/thesis_integrator.h"
#include "problems/default_road.h"
#include "tests/prediction/prediction_testing.h"
#include "tests/support/jacobian_check.h"

namespace longhaul::prediction {
namespace {

using models::DriverModel;
using testing::CompareInterpolated;
using testing::CompareOnGrid;
using testing::Describe;
using testing::Deviation;
using testing::MakeRoad;

ClosedLoop Loop(DriverModel model, double kp_factor = 1.0, double ki_factor = 1.0) {
  ClosedLoop loop;
  loop.model = model;
  loop.driver.Kp *= kp_factor;
  loop.driver.Ki *= ki_factor;
  return loop;
}

TEST(FastIntegrator, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(FastIntegratorOptions{}.IsValid(&why)) << why;
  FastIntegratorOptions bad;
  bad.stability_factor = 3.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("stability_factor"), std::string::npos) << why;
}

// In the free and saturated modes the right-hand side is the models' closed loop, evaluated with
// cos θ and sin θ every time (models::ClosedLoopSpaceDynamics, hard saturation); the sliding
// mode has the saturated f_v and keeps p constant. Random states, slopes and limits.
TEST(FastClosedLoop, ModesAreTheModelsClosedLoops) {
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> speed(8.0, 30.0), slope(-0.06, 0.06), limit(15.0, 27.0),
      integral(-3.0, 3.0);
  int free_seen = 0, saturated_seen = 0;
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    const FastLoopConstants c = FastLoopConstants::From(loop.truck, loop.driver, model);
    for (int k = 0; k < 2000; ++k) {
      const double v = speed(random), theta = slope(random), vlim = limit(random);
      const double I = model == DriverModel::kModel1 ? integral(random) : 2e5 * integral(random);
      const FastPieceTerms piece =
          FastPieceTerms::From(loop.truck, vlim, std::cos(theta), std::sin(theta));
      const double p = LoopPower(c, piece, v, I);
      const LoopMode mode = std::abs(p) < loop.driver.pmax
                                ? LoopMode::kFree
                                : (p > 0 ? LoopMode::kHigh : LoopMode::kLow);
      (mode == LoopMode::kFree ? free_seen : saturated_seen)++;
      const Eigen::Vector3d fast = ModeDynamics(c, Coefficients(c, piece, mode), v, I);
      const models::SpaceLoopState<double> reference =
          models::ClosedLoopSpaceDynamics(loop.truck, loop.driver, model, models::Saturation::kHard,
                                          models::SpaceLoopState<double>(v, I, 0.0), vlim, theta);
      // Same formula in another order (the grade force precomputed): 1e-12 relative to the
      // terms that cancel in dv/ds (p/v and F are ~1e4 N against M v dv/ds).
      const double scale_v = (std::abs(p) / v + 3e4) * c.inverse_mass / v;
      EXPECT_NEAR(fast(0), reference(0), 1e-12 * scale_v);
      // dI/ds of driver #2 saturated is a difference of terms ~K_p vlim/K_b ≈ 1e7 W/s: 1e-12
      // relative to the largest term it is made of.
      const double scale_I =
          (model == DriverModel::kModel1
               ? vlim + v
               : c.Ki * (vlim + v) + (c.Kp * (vlim + v) + std::abs(I) + c.pmax) * c.inverse_Kb) /
          v;
      EXPECT_NEAR(fast(1), reference(1), 1e-12 * scale_I);
      // dt/ds = 1/v, one division of v ≥ 8 m/s: 1e-15 is ≥ 36 ulps of 1/v ≤ 1/8 s/m.
      EXPECT_NEAR(fast(2), reference(2), 1e-15);
      if (model == DriverModel::kModel1 && mode != LoopMode::kFree) {
        const LoopMode slide = p > 0 ? LoopMode::kSlideHigh : LoopMode::kSlideLow;
        const Eigen::Vector3d sliding = ModeDynamics(c, Coefficients(c, piece, slide), v, I);
        EXPECT_NEAR(sliding(0), reference(0), 1e-12 * scale_v);
        // dp/ds = −K_p f_v + K_i f_I = 0 on the surface.
        EXPECT_NEAR(-c.Kp * sliding(0) + c.Ki * sliding(1), 0.0, 1e-9 * c.Kp * scale_v);
      }
    }
  }
  EXPECT_GT(free_seen, 100);
  EXPECT_GT(saturated_seen, 100);
}

// (dv/ds, dI/ds) of one mode, for the Jacobian checker.
struct Rates {
  const FastLoopConstants& c;
  const ModeCoefficients& m;
  template <typename T>
  Eigen::Matrix<T, 2, 1> operator()(const Eigen::Matrix<T, 2, 1>& x) const {
    const Eigen::Matrix<T, 3, 1> f = ModeDynamics(c, m, x(0), x(1));
    return Eigen::Matrix<T, 2, 1>(f(0), f(1));
  }
};

// ModeJacobian against automatic differentiation of ModeDynamics (the shared checker).
TEST(FastClosedLoop, JacobianMatchesAutodiff) {
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    ClosedLoop loop = Loop(model);
    loop.driver.Kb = 0.7;
    const FastLoopConstants c = FastLoopConstants::From(loop.truck, loop.driver, model);
    const FastPieceTerms piece =
        FastPieceTerms::From(loop.truck, 23.0, std::cos(0.02), std::sin(0.02));
    for (LoopMode mode : {LoopMode::kFree, LoopMode::kHigh, LoopMode::kLow, LoopMode::kSlideHigh,
                          LoopMode::kSlideLow}) {
      if (model == DriverModel::kModel2 &&
          (mode == LoopMode::kSlideHigh || mode == LoopMode::kSlideLow)) {
        continue;  // driver #2 has no sliding mode
      }
      const ModeCoefficients m = Coefficients(c, piece, mode);
      const double I = model == DriverModel::kModel1 ? 0.4 : 1e5;
      const Eigen::Vector2d x(21.0, I);
      const Eigen::Matrix2d J = ModeJacobian(c, m, x(0), x(1), ModeDynamics(c, m, x(0), x(1)));
      test_support::JacobianCheckOptions options;
      options.name = "ModeJacobian, mode " + std::to_string(static_cast<int>(mode));
      options.row_names = {"dv/ds", "dI/ds"};
      options.col_names = {"v", "I"};
      options.variable_scales = {1.0, model == DriverModel::kModel1 ? 1.0 : 1e5};
      const test_support::JacobianCheckResult r =
          test_support::CheckJacobian(Rates{c, m}, x, J, options);
      EXPECT_TRUE(r.ok) << r.report;
      const test_support::JacobianCheckResult autodiff =
          test_support::CheckJacobian(Rates{c, m}, x, options);
      EXPECT_TRUE(autodiff.ok) << autodiff.report;
      // And the hand-derived one equals the autodiff one to rounding.
      EXPECT_LT((J - autodiff.jacobian).norm(), 1e-12 * (1.0 + J.norm())) << options.name;
    }
  }
}

TEST(FastClosedLoop, SpectralRadiusIsTheLargestEigenvalue) {
  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> entry(-2.0, 2.0);
  for (int k = 0; k < 500; ++k) {
    Eigen::Matrix2d J;
    J << entry(random), entry(random), entry(random), entry(random);
    const double largest = J.eigenvalues().cwiseAbs().maxCoeff();
    EXPECT_NEAR(SpectralRadius(J), largest, 1e-12 * (1.0 + largest));
  }
}

// Errors at the end of a 2 km run, one step size halving after another. The run starts 5 m/s
// below a higher limit: full power (driver #1 slides on p = p_max), then free.
struct OrderCase {
  DriverModel model;
  double v_offset;  // v0 − vlim [m/s]
};

double FastEndError(const RoadPlan& plan, const ClosedLoop& loop, const InitialState& start,
                    double h, const Prediction& reference, double* tau_error,
                    std::size_t* switches) {
  FastIntegratorOptions options;
  options.max_step = h;
  options.accuracy_ratio = 1e12;  // only max_step bounds the step here
  options.output = FastOutput::kSteps;
  FastIntegrator fast(options);
  Prediction out;
  EXPECT_TRUE(fast.Predict(plan, loop, start, &out).ok());
  *switches = out.summary.mode_switches;
  *tau_error = std::abs(out.tau.back() - reference.tau.back());
  return std::abs(out.v.back() - reference.v.back());
}

TEST(FastIntegrator, ConvergesAtFourthOrderThroughSwitches) {
  // Long pieces, so the step (not the road) sets the grid: 20 → 23.6 m/s at 400 m, a 2 % climb.
  const Road road =
      MakeRoad({{0.0, 20.0, 0.0}, {400.0, 23.6, 0.0}, {1200.0, 23.6, 16.0}, {2400.0, 23.6, 16.0}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 2000.0, 1.0});
  for (const OrderCase& c :
       {OrderCase{DriverModel::kModel1, -1.0}, OrderCase{DriverModel::kModel2, -1.0}}) {
    const ClosedLoop loop = Loop(c.model);
    const InitialState start{20.0 + c.v_offset, c.model == DriverModel::kModel1 ? 0.1 : 3e4, 0.0};
    Prediction reference;
    FastIntegratorOptions tight;
    tight.max_step = 0.5;
    tight.accuracy_ratio = 1e12;
    tight.output = FastOutput::kSteps;
    ASSERT_TRUE(FastIntegrator(tight).Predict(plan, loop, start, &reference).ok());
    ASSERT_GE(reference.summary.mode_switches, 2u) << "the case must cross the saturation";
    std::vector<double> errors_v, errors_tau;
    for (double h : {16.0, 8.0, 4.0}) {
      double tau_error = 0.0;
      std::size_t switches = 0;
      errors_v.push_back(FastEndError(plan, loop, start, h, reference, &tau_error, &switches));
      errors_tau.push_back(tau_error);
      EXPECT_EQ(switches, reference.summary.mode_switches) << "h = " << h;
    }
    for (std::size_t j = 0; j + 1 < errors_v.size(); ++j) {
      std::printf("driver #%d, halving %zu: log2 of the error ratio, v %.3f, tau %.3f\n",
                  c.model == DriverModel::kModel1 ? 1 : 2, j,
                  std::log2(errors_v[j] / errors_v[j + 1]),
                  std::log2(errors_tau[j] / errors_tau[j + 1]));
      // Fourth order: log2 of the error ratio is 4 up to higher-order terms; 3.5-4.5 separates it
      // from third order (a lost order at the switches) and from fifth.
      EXPECT_NEAR(std::log2(errors_v[j] / errors_v[j + 1]), 4.0, 0.5)
          << "v, driver " << static_cast<int>(c.model) + 1 << ", halving " << j << ": "
          << errors_v[j] << " → " << errors_v[j + 1];
      EXPECT_NEAR(std::log2(errors_tau[j] / errors_tau[j + 1]), 4.0, 0.5)
          << "tau, halving " << j << ": " << errors_tau[j] << " → " << errors_tau[j + 1];
    }
  }
}

// The thesis form converges at first order, so its ds = 0.01 and ds = 0.02 runs bracket its
// limit: |E(0.01) − limit| ≈ |E(0.02) − E(0.01)|. The fast form at a fine step lies within three
// such differences of E(0.01): both converge to the same solution (through the sliding mode too,
// whose Filippov rate the Euler recursion only reaches by chattering).
TEST(FastIntegrator, ConvergesToTheThesisFormsLimit) {
  const Road road =
      MakeRoad({{0.0, 20.0, 0.0}, {400.0, 23.6, 0.0}, {1200.0, 23.6, 16.0}, {2400.0, 23.6, 16.0}});
  for (DriverModel model : {DriverModel::kModel1, DriverModel::kModel2}) {
    const ClosedLoop loop = Loop(model);
    const InitialState start{19.0, model == DriverModel::kModel1 ? 0.1 : 3e4, 0.0};
    const RoadPlan coarse = MakeRoadPlan(road, {0.0, 2000.0, 0.02});
    const RoadPlan fine = MakeRoadPlan(road, {0.0, 2000.0, 0.01});
    Prediction e2, e1, fast;
    ASSERT_TRUE(PredictThesisForm(coarse, loop, start, &e2).ok());
    ASSERT_TRUE(PredictThesisForm(fine, loop, start, &e1).ok());
    FastIntegratorOptions options;
    options.max_step = 2.0;
    FastIntegrator(options).Predict(fine, loop, start, &fast);
    ASSERT_TRUE(fast.summary.ok());
    for (double at : {300.0, 420.0, 800.0, 1500.0, 2000.0}) {
      const std::size_t k1 = static_cast<std::size_t>(std::lround(at / 0.01));
      const std::size_t k2 = static_cast<std::size_t>(std::lround(at / 0.02));
      const double bracket_v = std::abs(e1.v[k1] - e2.v[k2]);
      const double bracket_tau = std::abs(e1.tau[k1] - e2.tau[k2]);
      EXPECT_NEAR(fast.v[k1], e1.v[k1], 3.0 * bracket_v + 1e-9) << "v at " << at;
      EXPECT_NEAR(fast.tau[k1], e1.tau[k1], 3.0 * bracket_tau + 1e-6) << "tau at " << at;
    }
  }
}

// The criterion on 3 km windows of the default road, the Fig. 6.20 gains and the
// sensitivity gains of Section 6.5.1, both drivers: the fast form's error against the thesis
// form at ds = 0.01 m is no larger than the thesis form's at ds = 1 m, in max and rms, on speed
// and torque, on the 1 m grid and at its own steps.
struct AccuracyCase {
  double s0;
  DriverModel model;
  double kp_factor, ki_factor;
  double v_offset;  // v0 − vlim(s0) [m/s]
};

class FastAccuracy : public ::testing::TestWithParam<AccuracyCase> {};

TEST_P(FastAccuracy, NoWorseThanTheThesisFormAtOneMetre) {
  const AccuracyCase& c = GetParam();
  static const Road road = DefaultRoad();
  const ClosedLoop loop = Loop(c.model, c.kp_factor, c.ki_factor);
  const RoadPlan plan = MakeRoadPlan(road, {c.s0, 3000.0, 1.0});
  const RoadPlan reference_plan = MakeRoadPlan(road, {c.s0, 3000.0, 0.01});
  const double vlim = plan.vlim.front();
  const InitialState start{vlim + c.v_offset, IntegratorFromPower(loop, 6e4, -c.v_offset), 0.0};
  Prediction reference, thesis, fast, steps;
  ASSERT_TRUE(PredictThesisForm(reference_plan, loop, start, &reference).ok());
  ASSERT_TRUE(PredictThesisForm(plan, loop, start, &thesis).ok());
  FastIntegrator grid_integrator;
  ASSERT_TRUE(grid_integrator.Predict(plan, loop, start, &fast).ok());
  FastIntegratorOptions step_options;
  step_options.output = FastOutput::kSteps;
  FastIntegrator step_integrator(step_options);
  ASSERT_TRUE(step_integrator.Predict(plan, loop, start, &steps).ok());
  ASSERT_EQ(fast.rows(), plan.s.size());
  const Deviation e_thesis = CompareOnGrid(thesis, reference, 100);
  const Deviation e_fast = CompareOnGrid(fast, reference, 100);
  const Deviation e_steps = CompareInterpolated(steps, reference);
  const std::string report = "thesis ds=1: " + Describe(e_thesis) + "; fast: " + Describe(e_fast) +
                             "; fast at its " + std::to_string(steps.rows()) +
                             " steps: " + Describe(e_steps);
  std::printf("s0 %.0f, driver #%d, Kp x%g, Ki x%g, v0 = vlim%+g: %s\n", c.s0,
              c.model == DriverModel::kModel1 ? 1 : 2, c.kp_factor, c.ki_factor, c.v_offset,
              report.c_str());
  SCOPED_TRACE(report);
  for (const Deviation& e : {e_fast, e_steps}) {
    EXPECT_LE(e.v_max, e_thesis.v_max);
    EXPECT_LE(e.v_rms, e_thesis.v_rms);
    EXPECT_LE(e.tau_max, e_thesis.tau_max);
    EXPECT_LE(e.tau_rms, e_thesis.tau_rms);
  }
  // The fast form is the coarser grid it claims to be.
  EXPECT_LT(steps.rows(), plan.s.size() / 2);
}

INSTANTIATE_TEST_SUITE_P(DefaultRoad, FastAccuracy,
                         ::testing::Values(AccuracyCase{10000, DriverModel::kModel1, 1, 1, -3},
                                           AccuracyCase{30000, DriverModel::kModel1, 1, 1, 0},
                                           AccuracyCase{40000, DriverModel::kModel1, 1, 1, -5},
                                           AccuracyCase{50000, DriverModel::kModel1, 1, 1, -8},
                                           AccuracyCase{20000, DriverModel::kModel2, 1, 1, -3},
                                           AccuracyCase{26000, DriverModel::kModel2, 10, 1, 2},
                                           AccuracyCase{10000, DriverModel::kModel1, 10, 1, -3},
                                           AccuracyCase{10000, DriverModel::kModel1, 0.1, 1, -3},
                                           AccuracyCase{10000, DriverModel::kModel1, 1, 1e-4, -3},
                                           AccuracyCase{10000, DriverModel::kModel1, 1, 10, -3}));

// Row 0 follows the thesis form's convention (p_0 = psat_0, τ_0 = p_0 r/v_0) exactly, and a grid
// point on a breakpoint takes the left limit, as the thesis form's p_{i+1} = psat_i does.
TEST(FastIntegrator, RowsFollowTheThesisConventions) {
  const Road road = MakeRoad({{0.0, 20.0, 0.0}, {100.0, 24.0, 0.0}, {300.0, 24.0, 0.0}});
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 200.0, 1.0});
  const ClosedLoop loop;
  const InitialState start{20.0, 0.05, 3.0};
  Prediction thesis, fast;
  ASSERT_TRUE(PredictThesisForm(plan, loop, start, &thesis).ok());
  ASSERT_TRUE(FastIntegrator().Predict(plan, loop, start, &fast).ok());
  EXPECT_EQ(fast.p[0], thesis.p[0]);
  EXPECT_EQ(fast.tau[0], thesis.tau[0]);
  EXPECT_EQ(fast.t[0], 3.0);
  // At s = 100 m the limit rises by 4 m/s: the left limit has p < p_max, the right p = p_max.
  EXPECT_LT(fast.p[100], loop.driver.pmax);
  EXPECT_LT(thesis.p[100], loop.driver.pmax);
  EXPECT_EQ(fast.p[101], loop.driver.pmax);
}

// Where the thesis form stops at the floor, the fast form stops too, within the thesis form's
// step error of the same place.
TEST(FastIntegrator, StopsAtTheSpeedFloorWhereTheThesisFormDoes) {
  const Road road = MakeRoad({{0.0, 22.0, 0.0}, {200.0, 22.0, 0.0}, {2000.0, 22.0, 360.0}});
  ClosedLoop loop;
  loop.driver.pmax = 5e4;
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 1900.0, 0.1});
  Prediction thesis, fast;
  PredictThesisForm(plan, loop, {22.0, 0.0, 0.0}, &thesis);
  FastIntegrator().Predict(plan, loop, {22.0, 0.0, 0.0}, &fast);
  ASSERT_EQ(thesis.summary.status, PredictionStatus::kSpeedBelowFloor);
  ASSERT_EQ(fast.summary.status, PredictionStatus::kSpeedBelowFloor);
  // Euler at 0.1 m is first order; 2 m covers its position error on this slow deceleration.
  EXPECT_NEAR(fast.summary.stop_position, thesis.summary.stop_position, 2.0);
  EXPECT_NE(fast.summary.message.find("below the floor"), std::string::npos);
  for (std::size_t i = 0; i < fast.rows(); ++i) ASSERT_GE(fast.v[i], 1.0) << i;
  EXPECT_LE(fast.s.back(), fast.summary.stop_position);
}

TEST(FastIntegrator, HorizonCutAndZeroLengthPlans) {
  const Road road =
      MakeRoad({{0.0, 22.0, 0.0}, {100.5, 0.0, 0.0}, {200.0, 22.0, 0.0}}, {0.0, 20.0, 0.0});
  Prediction fast, thesis;
  const RoadPlan cut = MakeRoadPlan(road, {0.0, 3000.0, 1.0});
  ASSERT_TRUE(FastIntegrator().Predict(cut, ClosedLoop{}, {21.0, 0.0, 0.0}, &fast).ok());
  EXPECT_EQ(fast.rows(), 101u);
  EXPECT_EQ(fast.s.back(), 100.0);
  const RoadPlan empty = MakeRoadPlan(road, {100.0, 50.0, 1.0});
  ASSERT_TRUE(FastIntegrator().Predict(empty, ClosedLoop{}, {20.0, 0.1, 0.0}, &fast).ok());
  ASSERT_TRUE(PredictThesisForm(empty, ClosedLoop{}, {20.0, 0.1, 0.0}, &thesis).ok());
  ASSERT_EQ(fast.rows(), 1u);
  EXPECT_EQ(fast.p[0], thesis.p[0]);
}

// A small back-calculation time constant makes driver #2's saturated mode fast
// (dI/ds ≈ −I/(K_b v)); the step bound keeps RK4 stable where a fixed 25 m step would explode.
TEST(FastIntegrator, StaysStableWhenTheLoopIsFast) {
  const Road road = MakeRoad({{0.0, 20.0, 0.0}, {400.0, 24.0, 0.0}, {3000.0, 24.0, 0.0}});
  ClosedLoop loop = Loop(DriverModel::kModel2);
  loop.driver.Kb = 0.01;
  const RoadPlan plan = MakeRoadPlan(road, {0.0, 2500.0, 0.05});
  const RoadPlan grid = MakeRoadPlan(road, {0.0, 2500.0, 1.0});
  Prediction thesis, fast;
  ASSERT_TRUE(PredictThesisForm(plan, loop, {20.0, 5e4, 0.0}, &thesis).ok());
  ASSERT_TRUE(FastIntegrator().Predict(grid, loop, {20.0, 5e4, 0.0}, &fast).ok());
  const Deviation e = CompareOnGrid(fast, thesis, 20);
  // The thesis form at 0.05 m (stable: ds < 2 K_b v) errs by O(0.05 m); 0.02 m/s bounds that.
  EXPECT_LT(e.v_max, 0.02) << Describe(e);
}

// A case the output-error driver fit once met: K_p ×7 on a 10 m plan, braking downhill into
// the lower saturation. There the step sits at RK4's stability bound, where the step's
// interpolant is too coarse to place the switch; an earlier Newton polish with the
// interpolant's slope then diverged, left the state 700 W off the surface and the modes
// alternated without advancing. The switch is now bracketed on the RK4 solution itself.
TEST(FastIntegrator, LocatesSwitchesAtTheStabilityBound) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {4000.0, 3000.0, 10.0});
  const RoadPlan fine = MakeRoadPlan(DefaultRoad(), {4000.0, 3000.0, 0.01});
  ClosedLoop loop;
  loop.driver.Kp = 5300465.3871911466;
  loop.driver.Ki = 281234.80099234194;
  loop.driver.pmax = 266666.66666666698;
  const InitialState start{23.611059175480399, 25.423707454181013, 0.0};
  Prediction fast, thesis, reference;
  ASSERT_TRUE(FastIntegrator().Predict(plan, loop, start, &fast).ok());
  ASSERT_TRUE(PredictThesisForm(plan, loop, start, &thesis).ok());
  ASSERT_TRUE(PredictThesisForm(fine, loop, start, &reference).ok());
  EXPECT_EQ(fast.summary.chattering_pieces, 0u);
  EXPECT_GE(fast.summary.mode_switches, 1u);
  EXPECT_LE(fast.summary.mode_switches, 8u);
  const Deviation e_fast = CompareOnGrid(fast, reference, 1000);
  const Deviation e_thesis = CompareOnGrid(thesis, reference, 1000);
  EXPECT_LE(e_fast.v_max, e_thesis.v_max) << Describe(e_fast) << " vs " << Describe(e_thesis);
  EXPECT_LE(e_fast.tau_rms, e_thesis.tau_rms) << Describe(e_fast) << " vs " << Describe(e_thesis);
}

TEST(FastIntegrator, AllocatesNothingAfterTheFirstCall) {
  const RoadPlan plan = MakeRoadPlan(DefaultRoad(), {10000.0, 3000.0, 1.0});
  const ClosedLoop loop;
  for (FastOutput output : {FastOutput::kGrid, FastOutput::kSteps}) {
    FastIntegratorOptions options;
    options.output = output;
    FastIntegrator fast(options);
    Prediction out;
    ASSERT_TRUE(fast.Predict(plan, loop, {19.0, 0.1, 0.0}, &out).ok());
    const std::size_t before = testing::AllocationCount();
    ASSERT_TRUE(fast.Predict(plan, loop, {20.0, 0.2, 0.0}, &out).ok());
    EXPECT_EQ(testing::AllocationCount(), before);
  }
}

}  // namespace
}  // namespace longhaul::prediction
