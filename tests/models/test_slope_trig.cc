// models/slope_trig.h: the polynomial sine and cosine of a slope against long double.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "models/slope_trig.h"

namespace longhaul {
namespace {

using models::SlopeSinCos;

// One unit in the last place of a double of magnitude |x|.
double Ulp(double x) {
  return std::nextafter(std::abs(x), std::numeric_limits<double>::infinity()) - std::abs(x);
}

// fdlibm's kernels err by less than one ulp; long double's sinl/cosl (64-bit mantissa) are
// accurate to 2^-63 relative, 2^-11 of a double's ulp, so the bound is 1 ulp of the result.
// The grid covers |θ| < 0.25 densely (every 1e-5 rad), tiny angles where sin θ = θ to the last
// bit, and the edges of the polynomial's domain.
TEST(SlopeSinCos, WithinOneUlpOfLongDouble) {
  double worst_sin = 0.0, worst_cos = 0.0;
  auto check = [&](double theta) {
    const models::SinCos<double> f = SlopeSinCos(theta);
    const long double x = theta;
    const double exact_sin = static_cast<double>(sinl(x));
    const double exact_cos = static_cast<double>(cosl(x));
    const long double sin_error = std::abs(static_cast<long double>(f.sin) - sinl(x));
    const long double cos_error = std::abs(static_cast<long double>(f.cos) - cosl(x));
    worst_sin = std::max(worst_sin, static_cast<double>(sin_error / Ulp(exact_sin)));
    worst_cos = std::max(worst_cos, static_cast<double>(cos_error / Ulp(exact_cos)));
    EXPECT_LE(sin_error, Ulp(exact_sin)) << "sin at " << theta;
    EXPECT_LE(cos_error, Ulp(exact_cos)) << "cos at " << theta;
  };
  for (int i = -25000; i <= 25000; ++i) check(1e-5 * i);
  for (double theta = 1e-300; theta < 1e-3; theta *= 3.7) {
    check(theta);
    check(-theta);
  }
  const double edge = std::nextafter(0.25, 0.0);
  for (double theta : {edge, -edge, 0.25, -0.25, 0.0, -0.0}) check(theta);
  RecordProperty("worst_sin_ulps", std::to_string(worst_sin));
  RecordProperty("worst_cos_ulps", std::to_string(worst_cos));
}

// Outside the polynomial's domain, and for NaN, the C library's values exactly.
TEST(SlopeSinCos, OutsideTheDomainIsTheLibrary) {
  for (double theta : {0.25, -0.25, 0.3, 1.0, -2.5, 100.0, 1e10}) {
    const models::SinCos<double> f = SlopeSinCos(theta);
    EXPECT_EQ(f.sin, std::sin(theta)) << theta;
    EXPECT_EQ(f.cos, std::cos(theta)) << theta;
  }
  const models::SinCos<double> nan = SlopeSinCos(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(std::isnan(nan.sin));
  EXPECT_TRUE(std::isnan(nan.cos));
}

}  // namespace
}  // namespace longhaul
