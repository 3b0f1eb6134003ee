// sin θ and cos θ of a road slope θ [rad], for the model evaluations of the MHE's real-time
// iteration, where the library's sincos was about a sixth of the step's instructions (issue 14).
//
// For a double with |θ| < 0.25 (a grade of 25.5 %, steeper than any road a truck drives) the two
// are the minimax polynomials of fdlibm's __kernel_sin and __kernel_cos (Sun Microsystems, 1993;
// also in musl's and FreeBSD's libm), needing no argument reduction there:
//   sin θ = θ + θ³ (S1 + z (S2 + z (S3 + z (S4 + z (S5 + z S6))))),              z = θ²
//   cos θ = 1 − (z/2 − z² (C1 + z (C2 + z (C3 + z (C4 + z (C5 + z C6)))))),
// each with an error below one unit in the last place (fdlibm's bound; the cosine's form holds it
// without correction for |θ| < 0.3). tests/models/test_slope_trig.cc checks the bound against
// long double. Any other θ (and NaN) takes std::sin and std::cos, as does every other scalar type
// (ceres::Jet through its overloads). The results may differ from the C library's in the last bit.
#pragma once

#include <cmath>

namespace longhaul::models {

template <typename T>
struct SinCos {
  T sin;
  T cos;
};

template <typename T>
SinCos<T> SlopeSinCos(const T& theta) {
  using std::cos;
  using std::sin;
  return {sin(theta), cos(theta)};
}

inline SinCos<double> SlopeSinCos(const double& theta) {
  if (!(std::abs(theta) < 0.25)) return {std::sin(theta), std::cos(theta)};
  constexpr double S1 = -1.66666666666666324348e-01;
  constexpr double S2 = 8.33333333332248946124e-03;
  constexpr double S3 = -1.98412698298579493134e-04;
  constexpr double S4 = 2.75573137070700676789e-06;
  constexpr double S5 = -2.50507602534068634195e-08;
  constexpr double S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02;
  constexpr double C2 = -1.38888888888741095749e-03;
  constexpr double C3 = 2.48015872894767294178e-05;
  constexpr double C4 = -2.75573143513906633035e-07;
  constexpr double C5 = 2.08757232129817482790e-09;
  constexpr double C6 = -1.13596475577881948265e-11;
  const double z = theta * theta;
  const double sin_tail = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  const double cos_tail = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  return {theta + (z * theta) * (S1 + z * sin_tail), 1.0 - (0.5 * z - z * cos_tail)};
}

}  // namespace longhaul::models
