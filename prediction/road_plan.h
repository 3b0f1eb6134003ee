// The road plan of Section 5.2.1: the road ahead of the truck on a uniform grid, the input of
// the model integrators (docs/method.md, "Prediction").
//
//   s_i   = s0 + i·ds,  i = 0..n,  n = round(H/ds)          (computed as s0 + i·ds in double)
//   alt_i = alt(s_i), alt(s) the linear interpolation of the road points
//   vlim_i = the speed limit of the last road point at or before s_i
//   θ_i   = atan((alt_{i+1} − alt_i)/ds),  i = 0..n−1
//
// Cuts. A horizon that would pass the road's end or a stop is cut there: the plan ends at the
// last grid point s_i ≤ min(road end, first stop after s0) (within 1e-9 of a step, see
// kCutTolerance) and says so (`cut`, `cut_position`, Describe()).
//
// Stops. A stop is a road point with a stop time > 0 (or, in a road built in memory, a speed
// limit ≤ 0). Its speed limit 0 holds until the next road point, which in VECTO's compressed
// cycles is up to ~200 m later. Two rules (RoadPlanOptions::stops):
//   kCut (the thesis's, closed loops #1 and #2): the plan never integrates into that stretch: a
//     horizon reaching a stop ends at it, and a start inside the stretch [stop, next point) is
//     refused (RoadPlanStatus::kStartInsideStop, or OptionError from MakeRoadPlan), never a
//     division by zero.
//   kThrough (closed loop #3, which brakes to standstill, waits and launches): the horizon goes
//     on past any number of stops (the road's end still cuts it); the plan lists the stops in
//     [s0, s_n] (`stops`, with their times), and the stretch [stop, next point) takes the next
//     point's limit as its speed limit (the plant's rule: the truck drives there at the next
//     limit; at the road's end, the previous one). Refused: a stop without a time
//     (kStopWithoutTime) and a stop inside the first metre of the horizon, s0 < s_stop < s0 + 1 m
//     (kStopTooClose: no truck stops within a metre); a stop at s0 itself is a start at the stop.
//
// The plan also carries the road's own pieces between the breakpoints inside the horizon
// (`segments`: constant slope and speed limit on each, with cos θ and sin θ precomputed), which is
// what the fast integrator steps over. As ds → 0 the grid form and the pieces describe the same
// road: θ(s) = the slope of the piece containing s.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "formats/road.h"

namespace longhaul::prediction {

// A grid point counts as on or before a limit if it passes it by at most this many steps, so that
// s0 + i·ds rounding a hair past the road's end does not drop the last point.
inline constexpr double kCutTolerance = 1e-9;  // [steps]

// Adjacent pieces of the road whose slopes differ by at most this much (and whose speed limits are
// equal) are merged into one piece of their mean slope, which keeps the altitude change exact. A
// VECTO 1 m cycle repeats one gradient over many rows; 1e-9 rad changes the grade force of a
// 36 t truck by 3.5e-4 N, eight orders of magnitude below the forces of the model.
inline constexpr double kSlopeMergeTolerance = 1e-9;  // [-] (dalt/ds)

// The most steps a plan holds (after the cut at the road's end or a stop: a horizon of 1e12 m on
// a 65 km road plans the road). 1e9 steps of the plan's four columns are 32 GB.
inline constexpr double kMaxPlanSteps = 1e9;

// What a horizon does at a stop (see above).
enum class StopRule {
  kCut,      // the thesis's: the horizon ends at the stop (closed loops #1, #2)
  kThrough,  // the horizon goes on past the stop; the plan lists it (closed loop #3)
};

// The first metre of a horizon (kThrough): a stop in (s0, s0 + this) is refused.
inline constexpr double kStopClearance = 1.0;  // [m]

struct RoadPlanOptions {
  double s0 = 0.0;        // where the prediction starts [m]
  double horizon = 3000;  // H, how far ahead [m]; n = round(H/ds) steps, cut at the road's end
                          // or a stop first, then bounded (at most kMaxPlanSteps)
  double ds = 1.0;        // the grid step [m]
  StopRule stops = StopRule::kCut;

  // True if the options are usable; otherwise says why in `why` (if given).
  bool IsValid(std::string* why) const;
};

enum class HorizonCut {
  kNone,     // the whole horizon was planned
  kRoadEnd,  // cut at the road's end
  kStop,     // cut at a stop
};

// One piece of road: constant slope and speed limit on [start, end].
struct RoadSegment {
  double start = 0.0;      // [m]
  double end = 0.0;        // [m]
  double alt_start = 0.0;  // alt(start) [m]
  double vlim = 0.0;       // [m/s]
  double slope = 0.0;      // dalt/ds [-]
  double cos_theta = 1.0;  // cos(atan(slope))
  double sin_theta = 0.0;  // sin(atan(slope))
};

// A stop inside a kThrough plan.
struct PlanStop {
  double s = 0.0;     // its position [m]
  double time = 0.0;  // how long the truck stands there [s] (> 0)
};

struct RoadPlan {
  double s0 = 0.0;
  double ds = 1.0;
  std::vector<double> s;              // s_i, n + 1 points [m]
  std::vector<double> vlim;           // vlim_i, n + 1 points [m/s] (the last may be a stop's 0)
  std::vector<double> alt;            // alt_i, n + 1 points [m]
  std::vector<double> theta;          // θ_i, n values [rad]
  std::vector<RoadSegment> segments;  // the road's pieces covering [s_0, s_n], in order
  std::vector<PlanStop> stops;        // kThrough: the stops in [s_0, s_n], in order; else empty

  std::size_t requested_steps = 0;  // round(H/ds), at most 2^63 (a horizon beyond: that many)
  double horizon = 0.0;             // H as requested [m]
  HorizonCut cut = HorizonCut::kNone;
  double cut_position = 0.0;  // the road's end or the stop's position, when cut [m]
  std::string source;         // the road's source, for messages

  std::size_t steps() const { return theta.size(); }  // n
  double end() const { return s.empty() ? s0 : s.back(); }
  // One sentence for reports and file comments, e.g. "horizon 3000 m planned in full" or
  // "horizon cut at the stop at 899 m: 894 of 3000 m planned".
  std::string Describe() const;
};

enum class RoadPlanStatus {
  kOk,
  kInvalidOptions,    // RoadPlanOptions::IsValid failed
  kStartOutsideRoad,  // s0 before the road's first point or at/after its last
  kStartInsideStop,   // s0 in a stop's stretch [stop, next point), where vlim = 0 (kCut)
  kStopWithoutTime,   // a stop (a limit ≤ 0) with no stop time > 0 in the horizon (kThrough)
  kStopTooClose,      // a stop inside the first metre of the horizon (kThrough)
};

// Builds the plan of `road` into `plan`, reusing its memory (no allocation once the vectors have
// grown to the horizon). On a status other than kOk, `why` (if given) says what to change and
// the plan is left empty.
RoadPlanStatus BuildRoadPlan(const Road& road, const RoadPlanOptions& options, RoadPlan* plan,
                             std::string* why = nullptr);

// The same, throwing with that message instead of returning a status: InputError for the road's
// own stops (kStopWithoutTime, kStopTooClose), OptionError otherwise.
RoadPlan MakeRoadPlan(const Road& road, const RoadPlanOptions& options);

// True if a road point is a stop (stop time > 0, or a speed limit that is not positive).
bool IsStop(const Road& road, std::size_t point);

}  // namespace longhaul::prediction
