// The embedded default road: a 64 km long-haul road written by the project (not copied from any
// map or cycle), the road of `longhaul demo` and of `longhaul simulate` without --road. Its file,
// data/roads/default.csv, is exactly FormatDefaultRoadCsv() (a test checks it byte for byte).
//
// How it is made (deterministic: a fixed seed drives NormalGenerator, whose sequence the project
// fixes, so every platform builds the same road):
//   - Grid: points every kDefaultRoadSpacing = 25 m from 0 to kDefaultRoadLength = 64 km; the
//     altitude is linear between points, so the gradient is constant on each 25 m interval.
//   - Design gradients: the road is a chain of stretches. With probability 0.3 a stretch is a
//     hill of 400–1500 m at 2.5–5 % (uniform), otherwise rolling terrain of 500–2500 m with a
//     gradient N(0, 1.0 %) clipped to ±2.5 %. A hill climbs with probability
//     0.5 − clamp((alt − 150 m)/250 m, −0.35, 0.35), so the altitude wanders around 150 m
//     instead of drifting. In the lower-speed stretches (towns, junctions) the design gradient
//     is clipped to ±1.5 %.
//   - Vertical curves: the design gradient is smoothed by a centred moving average over 9
//     intervals (225 m), so a change of gradient is spread linearly over about 200 m, as road
//     design does with parabolic vertical curves. Smoothing never raises |gradient| above 5 %.
//   - Altitude: alt(0) = 150 m, alt(s + 25) = alt(s) + 25·gradient, rounded to 1 mm.
//   - Speed limits [km/h] by stretch: 0–11 km 80, 11–27.5 km 90, 27.5–29 km 60 (a village),
//     29–41 km 85, 41–42 km 50 (a junction), 42–55.5 km 90, 55.5–56.5 km 70, 56.5–64 km 80.
//     vlim [m/s] = limit/3.6. No stops.
#pragma once

#include <string>

#include "formats/road.h"

namespace longhaul {

inline constexpr double kDefaultRoadLength = 64000.0;  // [m]
inline constexpr double kDefaultRoadSpacing = 25.0;    // [m]

// The road, with source "default road (data/roads/default.csv)" and format kCsv.
Road DefaultRoad();

// The CSV text of data/roads/default.csv: '#' comment lines saying how it was made, then
// s,vlim,alt with every number printed as %.17g (reads back to the same doubles).
std::string FormatDefaultRoadCsv();

}  // namespace longhaul
