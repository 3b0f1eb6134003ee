// atan x for the smooth saturation (4.17), where the C library's atan was a fifth of the driver
// MHE's real-time iteration step (four per stage: issue 14).
//
// For a double, fdlibm's method (Sun Microsystems, 1993; also in musl's and FreeBSD's libm): the
// odd symmetry atan(−x) = −atan x, then |x| reduced to |t| ≤ 7/16 by one of
//   [0, 7/16)        atan x = t − t³ R(t²),                                   t = x
//   [7/16, 11/16)    atan x = atan ½ + atan t,                                t = (2x − 1)/(2 + x)
//   [11/16, 19/16)   atan x = atan 1 + atan t,                                t = (x − 1)/(x + 1)
//   [19/16, 39/16)   atan x = atan 3/2 + atan t,                              t = (x − 3/2)/(1 +
//   3x/2) [39/16, 2⁶⁶)     atan x = π/2 + atan t,                                   t = −1/x
// with R(z) = a₀ + a₁z + … + a₁₀z¹⁰ the minimax polynomial of fdlibm's s_atan.c, evaluated in
// two interleaved halves (even and odd powers of z), and the constants atan ½, atan 1, atan 3/2,
// π/2 each split into a double and its remainder, so that the sum keeps the last bit. fdlibm's
// bound is an error below one unit in the last place; tests/models/test_arctangent.cc checks it
// against long double over the saturation's range and beyond. Beyond 2⁶⁶ the result is ±π/2
// rounded; NaN gives NaN. The range is chosen without a branch (the four comparisons index a
// table of the reductions' coefficients; the first range's t = x/1 is x exactly), since the
// saturation's arguments a(p ± p_max) move between ranges from stage to stage. About 40
// instructions with one division, inlined, against glibc's call, which also saves and restores
// the floating-point environment (two MXCSR accesses) on every call. The result may
// differ from the C library's in the last bit. Every other scalar type (ceres::Jet through its
// overloads) takes atan.
#pragma once

#include <algorithm>
#include <cmath>

namespace longhaul::models {

template <typename T>
T Arctangent(const T& x) {
  using std::atan;
  return atan(x);
}

inline double Arctangent(const double& x) {
  // t = (a·|x| − c)/(d·|x| + e) and the atan of the range's centre as a double and its remainder
  // (the hexadecimal forms are in fdlibm's source: 0x3FDDAC670561BB4F, …).
  struct Range {
    double a, c, d, e, high, low;
  };
  static constexpr Range kRanges[5] = {
      {1.0, 0.0, 0.0, 1.0, 0.0, 0.0},  // t = x exactly
      {2.0, 1.0, 1.0, 2.0, 4.63647609000806093515e-01, 2.26987774529616870924e-17},
      {1.0, 1.0, 1.0, 1.0, 7.85398163397448278999e-01, 3.06161699786838301793e-17},
      {1.0, 1.5, 1.5, 1.0, 9.82793723247329054082e-01, 1.39033110312309984516e-17},
      {0.0, 1.0, 1.0, 0.0, 1.57079632679489655800e+00, 6.12323399573676603587e-17}};
  constexpr double a0 = 3.33333333333329318027e-01;
  constexpr double a1 = -1.99999999998764832476e-01;
  constexpr double a2 = 1.42857142725034663711e-01;
  constexpr double a3 = -1.11111104054623557880e-01;
  constexpr double a4 = 9.09088713343650656196e-02;
  constexpr double a5 = -7.69187620504482999495e-02;
  constexpr double a6 = 6.66107313738753120669e-02;
  constexpr double a7 = -5.83357013379057348645e-02;
  constexpr double a8 = 4.97687799461593236017e-02;
  constexpr double a9 = -3.65315727442169155270e-02;
  constexpr double a10 = 1.62858201153657823623e-02;
  // |x| capped at 2⁶⁶ (beyond it t = −1/|x| is below the last bit of π/2; the cap keeps ∞ out of
  // 0·|x|); std::min passes NaN through.
  const double magnitude = std::min(std::abs(x), 0x1p66);
  const int range =
      (magnitude >= 0.4375) + (magnitude >= 0.6875) + (magnitude >= 1.1875) + (magnitude >= 2.4375);
  const Range& r = kRanges[range];
  const double t = (r.a * magnitude - r.c) / (r.d * magnitude + r.e);
  // t·R(t²) in two halves: z(a₀ + a₂w + … + a₁₀w⁵) + w(a₁ + a₃w + … + a₉w⁴), z = t², w = z².
  const double z = t * t;
  const double w = z * z;
  const double even = z * (a0 + w * (a2 + w * (a4 + w * (a6 + w * (a8 + w * a10)))));
  const double odd = w * (a1 + w * (a3 + w * (a5 + w * (a7 + w * a9))));
  const double result = r.high - ((t * (even + odd) - r.low) - t);
  return std::copysign(result, x);
}

}  // namespace longhaul::models
