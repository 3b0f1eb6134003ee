// Helpers of the prediction tests: roads built in memory, the Appendix A road, comparisons of
// predictions on a common grid, and a count of heap allocations.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "formats/road.h"
#include "prediction/prediction.h"
#include "tests/support/allocation_counter.h"
#include "tests/support/appendix_a.h"

namespace longhaul::prediction::testing {

// A road from points (s, vlim, alt) and, optionally, stop times per point.
inline Road MakeRoad(const std::vector<std::vector<double>>& points,
                     const std::vector<double>& stops = {}) {
  Road road;
  road.source = "test road";
  for (std::size_t i = 0; i < points.size(); ++i) {
    road.s.push_back(points[i][0]);
    road.vlim.push_back(points[i][1]);
    road.alt.push_back(points[i][2]);
    road.stop.push_back(stops.empty() ? 0.0 : stops[i]);
  }
  return road;
}

// Appendix A of the thesis (2.6 km, 85 km/h), as printed (tests/support/appendix_a.h).
using longhaul::testing::kAppendixA;

// The deviation of a prediction from a reference on the prediction's rows: the reference's row
// index is stride·i (a reference on a grid `stride` times finer with the same start).
struct Deviation {
  double v_max = 0.0;    // max |Δv| [m/s]
  double v_rms = 0.0;    // rms Δv [m/s]
  double tau_max = 0.0;  // max |Δτ| [Nm]
  double tau_rms = 0.0;  // rms Δτ [Nm]
};

inline Deviation CompareOnGrid(const Prediction& a, const Prediction& reference,
                               std::size_t stride) {
  Deviation d;
  const std::size_t n = a.rows();
  EXPECT_GE(reference.rows(), stride * (n - 1) + 1) << "the reference is shorter";
  for (std::size_t i = 0; i < n && stride * i < reference.rows(); ++i) {
    EXPECT_NEAR(a.s[i], reference.s[stride * i], 1e-6) << "the grids differ at row " << i;
    const double dv = a.v[i] - reference.v[stride * i];
    const double dtau = a.tau[i] - reference.tau[stride * i];
    d.v_max = std::max(d.v_max, std::abs(dv));
    d.tau_max = std::max(d.tau_max, std::abs(dtau));
    d.v_rms += dv * dv;
    d.tau_rms += dtau * dtau;
  }
  d.v_rms = std::sqrt(d.v_rms / static_cast<double>(n));
  d.tau_rms = std::sqrt(d.tau_rms / static_cast<double>(n));
  return d;
}

// The same for rows at arbitrary positions (the fast integrator's steps): the reference is
// interpolated linearly between its rows (on a 0.01 m grid that adds ~1e-8 m/s, see the test).
inline Deviation CompareInterpolated(const Prediction& a, const Prediction& reference) {
  Deviation d;
  const double s0 = reference.s.front();
  const double ds = reference.s[1] - reference.s[0];
  for (std::size_t i = 0; i < a.rows(); ++i) {
    const double x = (a.s[i] - s0) / ds;
    std::size_t k = static_cast<std::size_t>(std::floor(x));
    if (k + 1 >= reference.rows()) k = reference.rows() - 2;
    const double w = std::clamp(x - static_cast<double>(k), 0.0, 1.0);
    const double v = reference.v[k] * (1 - w) + reference.v[k + 1] * w;
    const double tau = reference.tau[k] * (1 - w) + reference.tau[k + 1] * w;
    const double dv = a.v[i] - v;
    const double dtau = a.tau[i] - tau;
    d.v_max = std::max(d.v_max, std::abs(dv));
    d.tau_max = std::max(d.tau_max, std::abs(dtau));
    d.v_rms += dv * dv;
    d.tau_rms += dtau * dtau;
  }
  d.v_rms = std::sqrt(d.v_rms / static_cast<double>(a.rows()));
  d.tau_rms = std::sqrt(d.tau_rms / static_cast<double>(a.rows()));
  return d;
}

inline std::string Describe(const Deviation& d) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, "v max %.3g rms %.3g m/s, tau max %.3g rms %.3g Nm", d.v_max,
                d.v_rms, d.tau_max, d.tau_rms);
  return buffer;
}

// Heap allocations made by this process so far (tests/support/allocation_counter.h).
using longhaul::testing::AllocatedBytes;
using longhaul::testing::AllocationCount;

}  // namespace longhaul::prediction::testing
