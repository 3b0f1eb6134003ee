// The road plan (5.2.1); see road_plan.h for the definitions this file implements.
#include "prediction/road_plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>

#include "formats/errors.h"
#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using internal::NumberText;

// The index of the last road point at or before s (the caller ensures s ≥ road.s.front()).
std::size_t PointAtOrBefore(const Road& road, double s) {
  const auto after = std::upper_bound(road.s.begin(), road.s.end(), s);
  return static_cast<std::size_t>(std::distance(road.s.begin(), after)) - 1;
}

// alt(s) on the road piece `j` (s_j ≤ s ≤ s_{j+1}); the last point's altitude at or past the end.
double AltitudeOnPiece(const Road& road, std::size_t j, double s) {
  if (j + 1 >= road.size()) return road.alt.back();
  const double fraction = (s - road.s[j]) / (road.s[j + 1] - road.s[j]);
  return road.alt[j] + (road.alt[j + 1] - road.alt[j]) * fraction;
}

// The set speed from road point j on under StopRule::kThrough: its limit, or at a stop (a limit
// of 0) the next point's positive limit (the previous one's at the road's end).
double SetSpeed(const Road& road, std::size_t j) {
  if (road.vlim[j] > 0.0) return road.vlim[j];
  for (std::size_t k = j + 1; k < road.size(); ++k) {
    if (road.vlim[k] > 0.0) return road.vlim[k];
  }
  for (std::size_t k = j; k-- > 0;) {
    if (road.vlim[k] > 0.0) return road.vlim[k];
  }
  return 0.0;
}

void Clear(RoadPlan* plan) {
  plan->s.clear();
  plan->vlim.clear();
  plan->alt.clear();
  plan->theta.clear();
  plan->segments.clear();
  plan->stops.clear();
  plan->requested_steps = 0;
  plan->horizon = 0.0;
  plan->cut = HorizonCut::kNone;
  plan->cut_position = 0.0;
}

RoadPlanStatus Refuse(RoadPlanStatus status, const std::string& message, RoadPlan* plan,
                      std::string* why) {
  Clear(plan);
  if (why != nullptr) *why = message;
  return status;
}

// Appends the piece [start, end] with speed limit vlim, merging it into the previous piece when
// both have the same speed limit and slopes within kSlopeMergeTolerance.
void AddSegment(double vlim, double start, double end, double alt_start, double alt_end,
                std::vector<RoadSegment>* segments) {
  const double slope = (alt_end - alt_start) / (end - start);
  if (!segments->empty()) {
    RoadSegment& last = segments->back();
    if (last.vlim == vlim && std::abs(last.slope - slope) <= kSlopeMergeTolerance) {
      // Mean slope of the merged piece: the altitude change over it stays exact.
      last.end = end;
      last.slope = (alt_end - last.alt_start) / (end - last.start);
      const double theta = std::atan(last.slope);
      last.cos_theta = std::cos(theta);
      last.sin_theta = std::sin(theta);
      return;
    }
  }
  const double theta = std::atan(slope);
  segments->push_back({start, end, alt_start, vlim, slope, std::cos(theta), std::sin(theta)});
}

}  // namespace

bool RoadPlanOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!std::isfinite(s0)) return fail("the start position s0 must be a finite number");
  if (!(ds > 0.0) || !std::isfinite(ds)) {
    return fail("the step ds = " + NumberText(ds) + " m must be positive and finite");
  }
  if (!(horizon > 0.0) || !std::isfinite(horizon)) {
    return fail("the horizon " + NumberText(horizon) + " m must be positive and finite");
  }
  const double steps = std::round(horizon / ds);
  if (steps < 1.0) {
    return fail("the horizon " + NumberText(horizon) + " m is shorter than half a step (ds = " +
                NumberText(ds) + " m); make it at least one step long");
  }
  return true;
}

bool IsStop(const Road& road, std::size_t point) {
  const bool stop_time = point < road.stop.size() && road.stop[point] > 0.0;
  return stop_time || !(road.vlim[point] > 0.0);
}

std::string RoadPlan::Describe() const {
  const double planned = end() - s0;
  const double requested = std::round(horizon / ds) * ds;
  if (cut == HorizonCut::kNone) {
    return "horizon " + NumberText(requested) + " m planned in full (" + std::to_string(steps()) +
           " steps of " + NumberText(ds) + " m)";
  }
  const std::string where = cut == HorizonCut::kStop
                                ? "the stop at " + NumberText(cut_position) + " m"
                                : "the road's end at " + NumberText(cut_position) + " m";
  return "horizon cut at " + where + ": " + NumberText(planned) + " of " + NumberText(requested) +
         " m planned (" + std::to_string(steps()) + " steps of " + NumberText(ds) + " m)";
}

RoadPlanStatus BuildRoadPlan(const Road& road, const RoadPlanOptions& options, RoadPlan* plan,
                             std::string* why) {
  std::string reason;
  if (!options.IsValid(&reason)) {
    return Refuse(RoadPlanStatus::kInvalidOptions, reason, plan, why);
  }
  const std::string name = road.source.empty() ? std::string("the road") : road.source;
  if (road.size() < 2) {
    return Refuse(RoadPlanStatus::kStartOutsideRoad, name + " has fewer than two points", plan,
                  why);
  }
  const double s0 = options.s0;
  if (s0 < road.s.front() || s0 >= road.s.back()) {
    return Refuse(RoadPlanStatus::kStartOutsideRoad,
                  "the start s0 = " + NumberText(s0) + " m is outside " + name +
                      ", which runs from " + NumberText(road.s.front()) + " to " +
                      NumberText(road.s.back()) + " m; start before its end",
                  plan, why);
  }
  const std::size_t start_point = PointAtOrBefore(road, s0);
  const bool through = options.stops == StopRule::kThrough;
  if (!through && IsStop(road, start_point)) {
    const double resume = road.s[start_point + 1];
    return Refuse(RoadPlanStatus::kStartInsideStop,
                  "the start s0 = " + NumberText(s0) + " m is inside the stop at " +
                      NumberText(road.s[start_point]) + " m of " + name +
                      " (its speed limit is 0 until the next point at " + NumberText(resume) +
                      " m); start at or after " + NumberText(resume) + " m",
                  plan, why);
  }

  // The limit of the plan: the road's end or the first stop after the start.
  double limit = road.s.back();
  HorizonCut limit_kind = HorizonCut::kRoadEnd;
  for (std::size_t j = start_point + 1; j < road.size() && !through; ++j) {
    if (IsStop(road, j)) {
      limit = road.s[j];
      limit_kind = HorizonCut::kStop;
      break;
    }
  }
  const double ds = options.ds;
  // Grid positions s0 + i*ds carry a rounding error of up to eps*|s|; keeping it below 1e-3 of a
  // step keeps them distinct and the steps equal to ds within 0.1 %. Far from the origin (a road
  // at 1e300 m) no step small enough for the road is resolvable.
  const double far = std::max(std::abs(s0), std::abs(std::min(limit, s0 + options.horizon)));
  if (!(ds > 1e3 * std::numeric_limits<double>::epsilon() * far)) {
    return Refuse(RoadPlanStatus::kInvalidOptions,
                  "the step ds = " + NumberText(ds) + " m is too small to resolve positions near " +
                      NumberText(far) + " m of " + name +
                      " in double precision; use a larger step or positions nearer 0",
                  plan, why);
  }
  // IsValid bounds the requested steps by 1e9; the reachable ones are bounded only by the road,
  // whose length over ds may exceed any integer (a road from 0 to 1e300 m): compared as doubles,
  // converted to an integer only once known to be at most the requested count.
  const double requested_steps = std::round(options.horizon / ds);
  const double reachable_steps = std::floor((limit - s0) / ds + kCutTolerance);
  const bool cut = requested_steps > reachable_steps;
  // Cut first, then counted: the steps that will be planned, bounded by kMaxPlanSteps.
  const double planned_steps = cut ? reachable_steps : requested_steps;
  if (planned_steps > kMaxPlanSteps) {
    return Refuse(RoadPlanStatus::kInvalidOptions,
                  "the horizon " + NumberText(std::min(options.horizon, limit - s0)) + " m needs " +
                      NumberText(planned_steps) + " steps of ds = " + NumberText(ds) +
                      " m (more than " + NumberText(kMaxPlanSteps) + "); use a larger step",
                  plan, why);
  }
  const auto requested = static_cast<std::size_t>(std::min(requested_steps, 9.2e18));  // below 2^63
  const std::size_t n = cut ? static_cast<std::size_t>(reachable_steps) : requested;

  const double s_end = s0 + static_cast<double>(n) * ds;
  plan->stops.clear();
  if (through) {
    for (std::size_t j = start_point; j < road.size() && road.s[j] <= s_end + kCutTolerance * ds;
         ++j) {
      if (road.s[j] < s0 || !IsStop(road, j)) continue;
      const double time = j < road.stop.size() ? road.stop[j] : 0.0;
      if (!(time > 0.0)) {
        return Refuse(RoadPlanStatus::kStopWithoutTime,
                      "the stop at " + NumberText(road.s[j]) + " m of " + name + " (speed limit " +
                          NumberText(road.vlim[j]) +
                          ") has no stop time; closed loop #3 stands there for the stop's time: "
                          "give it one (a .vdri's <stop>, a CSV road's stop column)",
                      plan, why);
      }
      if (road.s[j] > s0 && road.s[j] < s0 + kStopClearance) {
        return Refuse(RoadPlanStatus::kStopTooClose,
                      "the stop at " + NumberText(road.s[j]) + " m of " + name +
                          " is inside the first metre of the horizon from s0 = " + NumberText(s0) +
                          " m: no truck stops within a metre; start at the stop or after it",
                      plan, why);
      }
      plan->stops.push_back({road.s[j], time});
    }
  }
  plan->s0 = s0;
  plan->ds = ds;
  plan->source = road.source;
  plan->requested_steps = requested;
  plan->horizon = options.horizon;
  plan->cut = cut ? limit_kind : HorizonCut::kNone;
  plan->cut_position = plan->cut == HorizonCut::kNone ? 0.0 : limit;
  plan->s.resize(n + 1);
  plan->vlim.resize(n + 1);
  plan->alt.resize(n + 1);
  plan->theta.resize(n);
  plan->segments.clear();

  // Grid: one forward walk over the road points.
  std::size_t j = start_point;
  for (std::size_t i = 0; i <= n; ++i) {
    const double s = s0 + static_cast<double>(i) * ds;
    while (j + 1 < road.size() && road.s[j + 1] <= s) ++j;
    plan->s[i] = s;
    plan->vlim[i] = through ? SetSpeed(road, j) : road.vlim[j];
    plan->alt[i] = AltitudeOnPiece(road, j, s);
  }
  for (std::size_t i = 0; i < n; ++i) {
    plan->theta[i] = std::atan((plan->alt[i + 1] - plan->alt[i]) / ds);
  }

  // The road's pieces between the breakpoints strictly inside (s_0, s_n).
  if (n > 0) {
    const double end = plan->s[n];
    double start = s0;
    double alt_start = plan->alt[0];
    // A breakpoint within kCutTolerance steps of the end (the limit itself, when s_n rounds a
    // hair past it) closes the last piece instead of starting a sliver.
    const double last_start = end - kCutTolerance * ds;
    for (std::size_t k = start_point; k + 1 < road.size(); ++k) {
      const bool last = road.s[k + 1] >= last_start || k + 2 == road.size();
      const double piece_end = last ? end : road.s[k + 1];
      const double alt_end = last ? plan->alt[n] : road.alt[k + 1];
      AddSegment(through ? SetSpeed(road, k) : road.vlim[k], start, piece_end, alt_start, alt_end,
                 &plan->segments);
      if (last) break;
      start = piece_end;
      alt_start = alt_end;
    }
  }
  return RoadPlanStatus::kOk;
}

RoadPlan MakeRoadPlan(const Road& road, const RoadPlanOptions& options) {
  RoadPlan plan;
  std::string why;
  const RoadPlanStatus status = BuildRoadPlan(road, options, &plan, &why);
  // The road's own stops are data (exit 1); the rest is how the plan was asked for (exit 2).
  if (status == RoadPlanStatus::kStopWithoutTime || status == RoadPlanStatus::kStopTooClose) {
    throw InputError(why);
  }
  if (status != RoadPlanStatus::kOk) throw OptionError(why);
  return plan;
}

}  // namespace longhaul::prediction
