// What the two uncertainty methods share (uncertainty.h): the deviations, the statuses and the
// statistics of the final values.
#include "prediction/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using internal::NumberText;

}  // namespace

bool UncertaintyDeviations::IsValid(std::string* why) const {
  const std::pair<const char*, double> named[] = {
      {"CdAf", CdAf}, {"C_roll", C_roll}, {"W", W}, {"v", v}, {"I", I}, {"theta", theta}};
  for (const auto& [name, value] : named) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      if (why != nullptr) {
        *why = std::string("the deviation of ") + name + " (" + NumberText(value) +
               ") must be finite and not negative";
      }
      return false;
    }
  }
  // The perturbed slope's cos δθ and sin δθ are series to δθ⁴ and δθ⁵ (monte_carlo.cc): what
  // they leave out, δθ⁶/720, is 2e-11 at |δθ| = 0.05 rad, 5σ at σ = 0.01 rad; keep σ below that.
  if (theta > 0.01) {
    if (why != nullptr) {
      *why = "the deviation of theta (" + NumberText(theta) + " rad) must be at most 0.01 rad";
    }
    return false;
  }
  return true;
}

double UncertaintyDeviations::IntegratorDeviation(const ClosedLoop& loop) const {
  return loop.model == models::DriverModel::kModel1 ? I : loop.driver.Ki * I;
}

const char* ToString(UncertaintyStatus status) {
  switch (status) {
    case UncertaintyStatus::kSuccess:
      return "success";
    case UncertaintyStatus::kInvalidInput:
      return "invalid input";
    case UncertaintyStatus::kSpeedBelowFloor:
      return "speed below floor";
    case UncertaintyStatus::kNonFinite:
      return "non-finite state";
  }
  return "unknown";
}

bool FirstOrderOptions::IsValid(std::string* why) const {
  if (!(speed_floor > 0.0) || !std::isfinite(speed_floor)) {
    if (why != nullptr)
      *why = "the speed floor " + NumberText(speed_floor) + " m/s must be positive";
    return false;
  }
  return true;
}

DistributionSummary Summarize(const std::vector<double>& values) {
  DistributionSummary d;
  d.count = values.size();
  if (values.empty()) return d;
  const double n = static_cast<double>(values.size());
  double sum = 0.0;
  for (double x : values) sum += x;
  d.mean = sum / n;
  double m2 = 0.0, m3 = 0.0, m4 = 0.0;
  for (double x : values) {
    const double e = x - d.mean;
    const double e2 = e * e;
    m2 += e2;
    m3 += e2 * e;
    m4 += e2 * e2;
  }
  m2 /= n;
  m3 /= n;
  m4 /= n;
  if (values.size() < 2 || !(m2 > 0.0)) return d;
  d.std = std::sqrt(m2 * n / (n - 1.0));
  d.skewness = m3 / std::pow(m2, 1.5);
  d.excess_kurtosis = m4 / (m2 * m2) - 3.0;
  d.jarque_bera =
      n / 6.0 * (d.skewness * d.skewness + 0.25 * d.excess_kurtosis * d.excess_kurtosis);
  d.jarque_bera_p = std::exp(-0.5 * d.jarque_bera);
  return d;
}

Histogram MakeHistogram(const std::vector<double>& values, std::size_t bins) {
  Histogram h;
  if (values.empty() || bins == 0) return h;
  const auto [low, high] = std::minmax_element(values.begin(), values.end());
  const double width = (*high - *low) / static_cast<double>(bins);
  h.edges.resize(bins + 1);
  for (std::size_t b = 0; b <= bins; ++b) h.edges[b] = *low + width * static_cast<double>(b);
  h.edges[bins] = *high;
  h.counts.assign(bins, 0);
  for (double x : values) {
    std::size_t b = width > 0.0 ? static_cast<std::size_t>((x - *low) / width) : 0;
    ++h.counts[std::min(b, bins - 1)];
  }
  return h;
}

}  // namespace longhaul::prediction
