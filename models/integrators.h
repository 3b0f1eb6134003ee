// One-step integrators with one signature.
//
//   (2.5)  forward Euler:  x_{k+1} = x_k + h f(0, x_k)
//   classic RK4:           k1 = f(0, x), k2 = f(h/2, x + h/2 k1), k3 = f(h/2, x + h/2 k2),
//                          k4 = f(h, x + h k3),  x_{k+1} = x + h/6 (k1 + 2 k2 + 2 k3 + k4)
//
// f(offset, x) returns ẋ at `offset` (0 ≤ offset ≤ h) into the step, so inputs that vary
// inside a step can be evaluated where RK4 asks for them; an f that ignores the offset holds
// its inputs constant over the step. The independent variable is time or position alike.
// Vector is any Eigen vector (fixed size keeps the step allocation-free); h is converted to
// its scalar type, so the integrators work with ceres::Jet as well.
#pragma once

namespace longhaul::models {

enum class Integrator {
  kEuler,  // (2.5), first order
  kRk4,    // classic Runge–Kutta, fourth order
};

template <typename Vector, typename F>
Vector EulerStep(const F& f, const Vector& x, double h) {
  using Scalar = typename Vector::Scalar;
  return x + Scalar(h) * f(0.0, x);
}

template <typename Vector, typename F>
Vector Rk4Step(const F& f, const Vector& x, double h) {
  using Scalar = typename Vector::Scalar;
  const Scalar full(h);
  const Scalar half(0.5 * h);
  const Vector k1 = f(0.0, x);
  const Vector k2 = f(0.5 * h, Vector(x + half * k1));
  const Vector k3 = f(0.5 * h, Vector(x + half * k2));
  const Vector k4 = f(h, Vector(x + full * k3));
  return x + Scalar(h / 6.0) * (k1 + Scalar(2.0) * k2 + Scalar(2.0) * k3 + k4);
}

// Either step, chosen at run time.
template <typename Vector, typename F>
Vector Step(Integrator method, const F& f, const Vector& x, double h) {
  return method == Integrator::kRk4 ? Rk4Step(f, x, h) : EulerStep(f, x, h);
}

}  // namespace longhaul::models
