// models/arctangent.h: the polynomial arctangent against long double.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "models/arctangent.h"

namespace longhaul {
namespace {

using models::Arctangent;

// One unit in the last place of a double of magnitude |x|.
double Ulp(double x) {
  return std::nextafter(std::abs(x), std::numeric_limits<double>::infinity()) - std::abs(x);
}

// fdlibm's method errs by less than one ulp; long double's atanl (64-bit mantissa) is accurate to
// 2^-63 relative, 2^-11 of a double's ulp, so the bound is 1 ulp of the result. The grid covers
// the smooth saturation's arguments a(p ± p_max) (|·| ≤ 4 for the thesis's driver, a = 5·10⁻⁶ 1/W
// and p_max = 350 kW, at |p| up to 450 kW) densely, every reduction's edges on both sides, and
// magnitudes from 1e-300 to 1e300 logarithmically.
TEST(Arctangent, WithinOneUlpOfLongDouble) {
  double worst = 0.0;
  auto check = [&](double x) {
    const double f = Arctangent(x);
    const long double exact = atanl(static_cast<long double>(x));
    const double exact_double = static_cast<double>(exact);
    const long double error = std::abs(static_cast<long double>(f) - exact);
    worst = std::max(worst, static_cast<double>(error / Ulp(exact_double)));
    EXPECT_LE(error, Ulp(exact_double)) << "atan at " << x;
  };
  for (int i = -400000; i <= 400000; ++i) check(1e-5 * i);
  for (double x = 1e-300; x < 1e300; x *= 1.37) {
    check(x);
    check(-x);
  }
  for (double edge : {0.4375, 0.6875, 1.1875, 2.4375, 0x1p66, 0x1p-27}) {
    for (double x : {std::nextafter(edge, 0.0), edge, std::nextafter(edge, 10.0 * edge)}) {
      check(x);
      check(-x);
    }
  }
  RecordProperty("worst_ulps", std::to_string(worst));
}

// The odd symmetry holds to the bit, and the ends of the real line and NaN are atan's.
TEST(Arctangent, SymmetryZerosInfinitiesAndNaN) {
  for (int i = 1; i <= 100000; ++i) {
    const double x = 1e-4 * i;
    EXPECT_EQ(Arctangent(-x), -Arctangent(x)) << x;
  }
  EXPECT_EQ(Arctangent(0.0), 0.0);
  EXPECT_TRUE(std::signbit(Arctangent(-0.0)));
  const double infinity = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Arctangent(infinity), std::atan(infinity));
  EXPECT_EQ(Arctangent(-infinity), std::atan(-infinity));
  EXPECT_EQ(Arctangent(1e300), std::atan(1e300));
  EXPECT_TRUE(std::isnan(Arctangent(std::numeric_limits<double>::quiet_NaN())));
  // Subnormal arguments: atan x = x.
  const double tiny = std::numeric_limits<double>::denorm_min();
  EXPECT_EQ(Arctangent(tiny), tiny);
  EXPECT_EQ(Arctangent(-1e-310), -1e-310);
}

}  // namespace
}  // namespace longhaul
