// The fast integrator; fast_integrator.h says what it computes, fast_closed_loop.h the modes.
#include "prediction/fast_integrator.h"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using State = Eigen::Vector3d;  // (v, I, t)

using internal::NumberText;

// The switch is located first on the step's interpolant to this fraction of the step (the
// interpolant is only O(h⁴) accurate: its root lies 1e-5 to 1e-3 of the step from the RK4
// solution's, so more is wasted; 1e-9 took 41 interpolant and 33 RK4 evaluations for the five
// switches of the 3 km benchmark, 1e-6 takes 28 and 30), then on the RK4 solution to
// kSwitchTolerance (3e-11 m on a 30 m step).
constexpr double kInterpolantTolerance = 1e-6;
constexpr double kSwitchTolerance = 1e-12;
constexpr int kMaxSwitchIterations = 100;
// A step is halved at most this many times before the run gives up at the speed floor.
constexpr int kMaxHalvings = 60;
// A switch that advances less than this [m] does not count as progress. After
// kMaxStalledSwitches such switches in a row, or kMaxSwitchesPerPiece on one piece of road, the
// rest of the piece is stepped without locating switches, each step in the mode of its start
// (a grazing contact with the surface, where both fields are tangent, or rounding that makes
// the modes alternate; both are rare, see summary.chattering_pieces).
constexpr double kStallLength = 1e-6;
constexpr int kMaxStalledSwitches = 4;
constexpr int kMaxSwitchesPerPiece = 64;

enum class StepOutcome { kOk, kLowSpeed, kNonFinite };

// One classic RK4 step (the tableau of models::Rk4Step) of length h in mode `m`, with the first
// stage k1 = f(y) given. A stage speed below `low_speed` rejects the step before anything is
// divided by it.
inline StepOutcome Rk4(const FastLoopConstants& c, const ModeCoefficients& m, const State& y,
                       const State& k1, double h, double low_speed, State* y1) {
  // Scalar stages: only (v, I) feed back; t rides along.
  const double half = 0.5 * h;
  const double v2 = y(0) + half * k1(0);
  if (!(v2 >= low_speed)) return StepOutcome::kLowSpeed;
  const ModeRates<double> k2 = ModeRatesAt(c, m, v2, y(1) + half * k1(1));
  const double v3 = y(0) + half * k2.v;
  if (!(v3 >= low_speed)) return StepOutcome::kLowSpeed;
  const ModeRates<double> k3 = ModeRatesAt(c, m, v3, y(1) + half * k2.I);
  const double v4 = y(0) + h * k3.v;
  if (!(v4 >= low_speed)) return StepOutcome::kLowSpeed;
  const ModeRates<double> k4 = ModeRatesAt(c, m, v4, y(1) + h * k3.I);
  const double sixth = h / 6.0;
  (*y1)(0) = y(0) + sixth * (k1(0) + 2.0 * k2.v + 2.0 * k3.v + k4.v);
  (*y1)(1) = y(1) + sixth * (k1(1) + 2.0 * k2.I + 2.0 * k3.I + k4.I);
  (*y1)(2) = y(2) + sixth * (k1(2) + 2.0 * k2.t + 2.0 * k3.t + k4.t);
  if (!y1->allFinite()) return StepOutcome::kNonFinite;
  return StepOutcome::kOk;
}

// The rows of one step: the state's cubic in θ = (s − x0)/h per component, coefficients lowest
// first, and the power's affine map p = p_offset + p_v v + p_I I, clamped to ±p_max.
struct HermiteRows {
  std::array<double, 4> v, I, t;
  double x0, inverse_h, p_offset, p_v, p_I, pmax, r_wheel;
};

// Rows [first, end) at the positions grid[i] (the s column is copied once, beforehand). No
// branch and no dependence between rows, and the columns do not overlap (__restrict), so the
// compiler vectorizes the loop; on x86-64 it is compiled for AVX-512, AVX2 and the baseline, and
// the loader picks what the processor has. Without FMA every clone computes the same IEEE
// operations, only on wider registers, so all give the same bits.
#if defined(__GNUC__) && defined(__x86_64__) && defined(__linux__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void WriteHermiteRows(const HermiteRows& r, std::size_t first, std::size_t end,
                      const double* __restrict grid, double* __restrict out_v,
                      double* __restrict out_I, double* __restrict out_t,
                      double* __restrict out_p, double* __restrict out_tau) {
  const double v0 = r.v[0], v1 = r.v[1], v2 = r.v[2], v3 = r.v[3];
  const double i0 = r.I[0], i1 = r.I[1], i2 = r.I[2], i3 = r.I[3];
  const double t0 = r.t[0], t1 = r.t[1], t2 = r.t[2], t3 = r.t[3];
  const double x0 = r.x0, inverse_h = r.inverse_h, pmax = r.pmax, r_wheel = r.r_wheel;
  const double p_offset = r.p_offset, p_v = r.p_v, p_I = r.p_I;
  for (std::size_t i = first; i < end; ++i) {
    const double theta = (grid[i] - x0) * inverse_h;
    const double v = v0 + theta * (v1 + theta * (v2 + theta * v3));
    const double I = i0 + theta * (i1 + theta * (i2 + theta * i3));
    const double t = t0 + theta * (t1 + theta * (t2 + theta * t3));
    double p = p_offset + p_v * v + p_I * I;
    p = p > pmax ? pmax : p;
    p = p < -pmax ? -pmax : p;
    out_v[i] = v;
    out_I[i] = I;
    out_t[i] = t;
    out_p[i] = p;
    out_tau[i] = p * r_wheel / v;
  }
}

// One prediction: the state machine over pieces, steps and switches.
class Run {
 public:
  Run(const FastIntegratorOptions& options, const RoadPlan& plan,
      const std::vector<FastPieceTerms>& pieces, const FastLoopConstants& constants,
      Prediction* out)
      : options_(options), plan_(plan), pieces_(pieces), c_(constants), out_(out) {}

  void Execute(const InitialState& initial) {
    PredictionSummary& summary = out_->summary;
    if (options_.output == FastOutput::kGrid) {
      std::copy(plan_.s.begin(), plan_.s.end(), out_->s.begin());
    } else {
      out_->s[0] = plan_.s0;
    }
    State y(initial.v, initial.I, initial.t);
    double x = plan_.s0;
    EmitRow(y, pieces_.front());
    if (plan_.segments.empty()) return Finish();

    LoopMode mode = LoopMode::kFree;
    State f = State::Zero();  // the slopes at (x, y) in the current mode and piece
    for (std::size_t j = 0; j < plan_.segments.size(); ++j) {
      const FastPieceTerms& piece = pieces_[j];
      const double end = plan_.segments[j].end;
      mode = ClassifyMode(c_, piece, y(0), y(1), mode);
      ModeCoefficients m = Coefficients(c_, piece, mode);
      // The slopes on the new piece, at the same speed: 1/v is known after the first piece.
      f = j == 0 ? Evaluate(m, y) : EvaluateAtSameSpeed(m, y, f(2));
      int stalled = 0;        // switches in a row that advanced less than kStallLength
      int switches_here = 0;  // switches located on this piece
      bool chattering = false;
      double h = 0.0;  // the step, kept over a piece while ρh stays within the factor
      while (x < end) {
        if (chattering) {
          // The switches stopped advancing (a grazing or numerically chattering contact with
          // the surface): for the rest of the piece each step takes the mode of its start.
          const LoopMode now = ClassifyMode(c_, piece, y(0), y(1), mode);
          if (now != mode) {
            mode = now;
            m = Coefficients(c_, piece, mode);
            f = Evaluate(m, y);
          }
        }
        // The step: the rest of the piece, or the step kept over it, unless the loop's rate
        // at y forbids it. The common case (allowed) takes no data from the rate's square
        // roots, so they stay off the chain of dependent operations from step to step.
        const double remaining = end - x;
        bool lands = h == 0.0 || h >= remaining * (1.0 - 1e-9);
        double h_step = lands ? remaining : h;
        const Eigen::Matrix2d J = ModeJacobian(c_, m, y(0), y(1), f);
        if (!StepAllowed(h_step, J)) [[unlikely]] {
          // Equal steps to the end of the piece.
          const double h_allowed = AllowedStep(SpectralRadius(J));
          h = remaining / std::ceil(remaining / h_allowed);
          lands = h >= remaining;
          h_step = lands ? remaining : h;
        } else if (lands) {
          h = remaining;
        }

        State y1;
        StepOutcome outcome = StepOutcome::kLowSpeed;
        for (int halving = 0; halving <= kMaxHalvings; ++halving) {
          outcome = Rk4(c_, m, y, f, h_step, 0.5 * options_.speed_floor, &y1);
          summary.evaluations += 3;
          if (outcome != StepOutcome::kLowSpeed) break;
          h_step *= 0.5;
          h = h_step;
          lands = false;
        }
        if (outcome == StepOutcome::kLowSpeed) return Floor(x);
        if (outcome == StepOutcome::kNonFinite) return NonFinite(x);
        ++summary.steps;
        const double x1 = lands ? end : x + h_step;
        const State f1 = Evaluate(m, y1);

        // Events: the mode's switch and the speed floor, whichever comes first.
        const bool switches =
            !chattering && SwitchingFunction(c_, piece, mode, y1(0), y1(1), f1) < 0.0;
        const bool floors = y1(0) < options_.speed_floor;
        if (switches || floors) {
          double fraction = 1.0;
          State at = y1;
          bool floor_first = false;
          if (switches) fraction = LocateSwitch(piece, mode, m, y, f, y1, f1, h_step, false, &at);
          if (floors) {
            State at_floor;
            const double floor_fraction =
                LocateSwitch(piece, mode, m, y, f, y1, f1, h_step, true, &at_floor);
            if (!switches || floor_fraction <= fraction) {
              fraction = floor_fraction;
              at = at_floor;
              floor_first = true;
            }
          }
          const double h_event = fraction * h_step;
          const State f_at = Evaluate(m, at);
          EmitRows(x, h_event, x + h_event, y, f, at, f_at, piece);
          x += h_event;
          y = at;
          if (floor_first) return Floor(x);
          stalled = h_event <= kStallLength ? stalled + 1 : 0;
          chattering = stalled >= kMaxStalledSwitches || ++switches_here >= kMaxSwitchesPerPiece;
          if (chattering) ++summary.chattering_pieces;
          mode = ModeAfterSwitch(c_, piece, mode, y(0), y(1));
          m = Coefficients(c_, piece, mode);
          ++summary.mode_switches;
          f = Evaluate(m, y);
          h = 0.0;
          continue;
        }
        EmitRows(x, h_step, x1, y, f, y1, f1, piece);
        x = x1;
        y = y1;
        f = f1;
        stalled = 0;
      }
    }
    Finish();
  }

 private:
  // The longest step at the loop's rate ρ [1/m] (fast_integrator.h): the cap, RK4's stability
  // and the accuracy rule against forward Euler at the plan's step.
  double AllowedStep(double rho) const {
    double h = options_.max_step;
    if (rho * h > options_.stability_factor) h = options_.stability_factor / rho;
    const double rho3 = rho * rho * rho;
    const double accurate4 = 60.0 * options_.accuracy_ratio * plan_.ds;  // = h⁴ ρ³ at the bound
    if (rho3 * h * h * h * h > accurate4) h = std::sqrt(std::sqrt(accurate4 / rho3));
    return h;
  }

  // Whether a step h is within the three bounds of AllowedStep, without its square roots and
  // division (they share the divider with the chain of RK4 stages): with ρ² ≤ 2(t² + d) for real
  // eigenvalues t ± √d (equal when one is 0, as in the saturated modes) and ρ² = det for a
  // complex pair, the bounds read ρ²h² ≤ κ² and (ρ²)³h⁸ ≤ (60 r ds)².
  bool StepAllowed(double h, const Eigen::Matrix2d& J) const {
    if (h > options_.max_step) return false;
    const double half_trace = 0.5 * (J(0, 0) + J(1, 1));
    const double determinant = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
    const double discriminant = half_trace * half_trace - determinant;
    const double rho2 =
        discriminant >= 0.0 ? 2.0 * (half_trace * half_trace + discriminant) : determinant;
    const double h2 = h * h;
    const double kappa = options_.stability_factor;
    const double accurate4 = 60.0 * options_.accuracy_ratio * plan_.ds;
    return rho2 * h2 <= kappa * kappa &&
           rho2 * rho2 * rho2 * (h2 * h2) * (h2 * h2) <= accurate4 * accurate4;
  }

  State Evaluate(const ModeCoefficients& m, const State& y) {
    ++out_->summary.evaluations;
    return ModeDynamics(c_, m, y(0), y(1));
  }
  State EvaluateAtSameSpeed(const ModeCoefficients& m, const State& y, double inverse_speed) {
    ++out_->summary.evaluations;
    const ModeRates<double> rates = ModeRatesAt(c_, m, y(0), y(1), inverse_speed);
    return State(rates.v, rates.I, rates.t);
  }

  // The fraction θ ∈ [0, 1] of the step (y, f) → (y1, f1) of length h where the mode's switching
  // function (or, with `floor`, v − speed_floor) reaches zero, in two stages of safeguarded
  // regula falsi (Illinois): first on the step's cubic Hermite interpolant (no evaluation of the
  // loop for the power switches), whose root is within the interpolant's O(h⁴) error; then on
  // the RK4 solution itself (RK4 steps of length θh from y), bracketed by that root, so the
  // switch is where the RK4 solution's switching function changes sign, whatever the
  // interpolant's error. `at` gets the state there, on the side where the mode still holds.
  double LocateSwitch(const FastPieceTerms& piece, LoopMode mode, const ModeCoefficients& m,
                      const State& y, const State& f, const State& y1, const State& f1, double h,
                      bool floor, State* at) {
    const bool sliding = IsSlidingMode(mode);
    auto measure_state = [&](const State& z, bool have_rates) {
      if (floor) return z(0) - options_.speed_floor;
      // Only the sliding modes' switching functions need the rates.
      return SwitchingFunction(c_, piece, mode, z(0), z(1),
                               sliding && !have_rates ? Evaluate(m, z) : z);
    };
    const State delta = y1 - y;
    const State b1 = h * f;
    const State b2 = 3.0 * delta - 2.0 * h * f - h * f1;
    const State b3 = h * f + h * f1 - 2.0 * delta;
    auto on_interpolant = [&](double theta) {
      return measure_state(State(y + theta * (b1 + theta * (b2 + theta * b3))), false);
    };
    auto on_rk4 = [&](double theta, State* z) {
      Rk4(c_, m, y, f, theta * h, 0.0, z);
      out_->summary.evaluations += 3;
      return measure_state(*z, false);
    };
    const double g0 = std::max(measure_state(y, false), 0.0);  // the mode holds at the start
    const double g1 =
        floor ? y1(0) - options_.speed_floor : SwitchingFunction(c_, piece, mode, y1(0), y1(1), f1);
    // Illinois on [a, b] with g(a) > 0 ≥ g(b) (a secant step, halving the stale end's value when
    // the same end moves twice; bisection when the secant leaves the bracket or g(a) = 0).
    auto illinois = [](double a, double fa, double b, double fb, double tolerance, auto&& g,
                       auto&& on_inside) {
      int side = 0;
      for (int iteration = 0; iteration < kMaxSwitchIterations && b - a > tolerance; ++iteration) {
        double theta = fa > 0.0 ? (a * fb - b * fa) / (fb - fa) : 0.5 * (a + b);
        if (!(theta > a && theta < b)) theta = 0.5 * (a + b);
        const double fz = g(theta);
        if (fz > 0.0) {
          a = theta;
          fa = fz;
          on_inside(theta);
          if (side == 1) fb *= 0.5;
          side = 1;
        } else {
          b = theta;
          fb = fz;
          if (side == -1) fa *= 0.5;
          side = -1;
        }
      }
      return std::pair{a, b};
    };
    const auto [guess_low, guess_high] =
        illinois(0.0, g0, 1.0, g1, kInterpolantTolerance, on_interpolant, [](double) {});
    const double guess = 0.5 * (guess_low + guess_high);
    // The RK4 bracket: [0, 1] narrowed by the interpolant's root.
    double a = 0.0, fa = g0, b = 1.0, fb = g1;
    State inside = y;
    State z = y;  // overwritten by on_rk4; initialized for the compiler's flow analysis
    const double f_guess = on_rk4(guess, &z);
    if (f_guess > 0.0) {
      a = guess;
      fa = f_guess;
      inside = z;
    } else {
      b = guess;
      fb = f_guess;
    }
    double last_inside = a;
    illinois(
        a, fa, b, fb, kSwitchTolerance, [&](double theta) { return on_rk4(theta, &z); },
        [&](double theta) {
          last_inside = theta;
          inside = z;
        });
    *at = inside;
    return last_inside;
  }

  // Writes the rows of the step (x0, h) ending at x_end: on the plan's grid, every grid point in
  // (x0, x_end] from the step's cubic Hermite interpolant (values y0, y1 and slopes f0, f1 at its
  // ends); at the steps, one row at x_end.
  void EmitRows(double x0, double h, double x_end, const State& y0, const State& f0,
                const State& y1, const State& f1, const FastPieceTerms& piece) {
    if (options_.output == FastOutput::kSteps) {
      if (!(x_end > x0)) return;
      if (row_ == out_->rows()) out_->Resize(2 * row_ + 16);  // grows once, then reused
      out_->s[row_] = x_end;
      EmitRow(y1, piece);
      return;
    }
    const std::size_t first = row_;
    const std::size_t last = plan_.s.size();
    const double* const grid = plan_.s.data();
    // The first row past x_end: guessed from the uniform grid s_i = s0 + i·ds, then settled by
    // the exact comparison (the same index a scan from `first` finds, without the scan's
    // data-dependent branch per row).
    const double guess = std::floor((x_end - grid[0]) / plan_.ds) + 1.0;
    std::size_t end = guess <= static_cast<double>(first)  ? first
                      : guess >= static_cast<double>(last) ? last
                                                           : static_cast<std::size_t>(guess);
    while (end > first && grid[end - 1] > x_end) --end;
    while (end < last && grid[end] <= x_end) ++end;
    if (end == first) return;  // also every step of length 0 (x_end = x0, rows already written)
    // y(θ) = y0 + θ (h f0) + θ² (3 Δ − 2 h f0 − h f1) + θ³ (h f0 + h f1 − 2 Δ), Δ = y1 − y0.
    const State delta = y1 - y0;
    const State b1 = h * f0;
    const State b2 = 3.0 * delta - 2.0 * h * f0 - h * f1;
    const State b3 = h * f0 + h * f1 - 2.0 * delta;
    HermiteRows rows;
    rows.v = {y0(0), b1(0), b2(0), b3(0)};
    rows.I = {y0(1), b1(1), b2(1), b3(1)};
    rows.t = {y0(2), b1(2), b2(2), b3(2)};
    rows.x0 = x0;
    rows.inverse_h = 1.0 / h;
    rows.p_offset = c_.Kp * piece.vlim;
    rows.p_v = -c_.Kp;
    rows.p_I = c_.power_I;
    rows.pmax = c_.pmax;
    rows.r_wheel = c_.r_wheel;
    WriteHermiteRows(rows, first, end, grid, out_->v.data(), out_->I.data(), out_->t.data(),
                     out_->p.data(), out_->tau.data());
    row_ = end;
  }

  // The row of the initial state (row 0).
  void EmitRow(const State& y, const FastPieceTerms& piece) {
    const double p = std::clamp(LoopPower(c_, piece, y(0), y(1)), -c_.pmax, c_.pmax);
    out_->v[row_] = y(0);
    out_->I[row_] = y(1);
    out_->t[row_] = y(2);
    out_->p[row_] = p;
    out_->tau[row_] = p * c_.r_wheel / y(0);
    ++row_;
  }

  void Finish() { out_->Resize(row_); }

  void Floor(double x) {
    PredictionSummary& summary = out_->summary;
    summary.status = PredictionStatus::kSpeedBelowFloor;
    summary.stop_position = x;
    summary.message = "the predicted speed fell below the floor " +
                      NumberText(options_.speed_floor) + " m/s at s = " + NumberText(x) +
                      " m; the prediction stops there";
    Finish();
  }

  void NonFinite(double x) {
    PredictionSummary& summary = out_->summary;
    summary.status = PredictionStatus::kNonFinite;
    summary.stop_position = x;
    summary.message = "the state became non-finite after s = " + NumberText(x) + " m";
    Finish();
  }

  const FastIntegratorOptions& options_;
  const RoadPlan& plan_;
  const std::vector<FastPieceTerms>& pieces_;
  const FastLoopConstants c_;
  Prediction* out_;
  std::size_t row_ = 0;
};

}  // namespace

bool FastIntegratorOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(max_step > 0.0) || !std::isfinite(max_step)) {
    return fail("the fast integrator's max_step " + NumberText(max_step) + " m must be positive");
  }
  if (!(stability_factor > 0.0 && stability_factor <= 2.5)) {
    return fail("the fast integrator's stability_factor " + NumberText(stability_factor) +
                " must be in (0, 2.5] (RK4 is unstable beyond about 2.8)");
  }
  if (!(accuracy_ratio > 0.0) || !std::isfinite(accuracy_ratio)) {
    return fail("the fast integrator's accuracy_ratio " + NumberText(accuracy_ratio) +
                " must be positive");
  }
  if (!(speed_floor > 0.0) || !std::isfinite(speed_floor)) {
    return fail("the speed floor " + NumberText(speed_floor) + " m/s must be positive");
  }
  return true;
}

FastIntegrator::FastIntegrator(const FastIntegratorOptions& options) : options_(options) {}

const PredictionSummary& FastIntegrator::Predict(const RoadPlan& plan, const ClosedLoop& loop,
                                                 const InitialState& initial, Prediction* out) {
  out->summary = PredictionSummary{};
  PredictionSummary& summary = out->summary;
  auto refuse = [&](PredictionStatus status,
                    const std::string& message) -> const PredictionSummary& {
    out->Resize(0);
    summary.status = status;
    summary.stop_position = plan.s0;
    summary.message = message;
    return summary;
  };
  std::string why;
  if (!loop.IsValid(&why) || !options_.IsValid(&why)) {
    return refuse(PredictionStatus::kInvalidInput, why);
  }
  if (plan.s.empty()) return refuse(PredictionStatus::kInvalidInput, "the road plan is empty");
  if (!std::isfinite(initial.v) || !std::isfinite(initial.I) || !std::isfinite(initial.t)) {
    return refuse(PredictionStatus::kNonFinite, "the initial state is not finite");
  }
  if (!(initial.v >= options_.speed_floor)) {
    return refuse(PredictionStatus::kSpeedBelowFloor,
                  "the initial speed " + NumberText(initial.v) + " m/s is below the speed floor " +
                      NumberText(options_.speed_floor) + " m/s");
  }

  // Per plan and truck: one grade force per piece of road. A plan of zero length has no piece;
  // its one row takes the speed limit at the start.
  const std::size_t count = std::max<std::size_t>(plan.segments.size(), 1);
  pieces_.resize(count);
  if (plan.segments.empty()) pieces_[0] = {plan.vlim.front(), 0.0};
  for (std::size_t j = 0; j < plan.segments.size(); ++j) {
    const RoadSegment& segment = plan.segments[j];
    pieces_[j] =
        FastPieceTerms::From(loop.truck, segment.vlim, segment.cos_theta, segment.sin_theta);
  }
  // Rows: the grid's, or at the steps a first guess that grows if needed (capacity is kept).
  out->Resize(options_.output == FastOutput::kGrid
                  ? plan.s.size()
                  : std::max(out->s.capacity(), std::size_t{2} * count + 16));
  Run run(options_, plan, pieces_, FastLoopConstants::From(loop.truck, loop.driver, loop.model),
          out);
  run.Execute(initial);
  return summary;
}

}  // namespace longhaul::prediction
