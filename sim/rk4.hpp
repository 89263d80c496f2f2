// One classical Runge-Kutta (RK4) step, written once for every plant.
// Fixed-size, no allocation: State is a fixed-size Eigen vector (or any type
// with + and scalar *), and the derivative is evaluated at three stage times
// (start, middle, end of the step), each described by a Stage value the
// caller computed once (e.g. the disturbance force and mass at that time).
#pragma once

namespace cdpr {

// x <- x + h/6 (k1 + 2 (k2 + k3) + k4), with
//   k1 = f(x, start), k2 = f(x + h/2 k1, mid), k3 = f(x + h/2 k2, mid), k4 = f(x + h k3, end).
// f(const State&, const Stage&) returns dx/dt as a State.
template <class State, class Stage, class Derivative>
void rk4_step(State& x, double h, const Stage& start, const Stage& mid, const Stage& end, Derivative&& f) noexcept {
  const State k1 = f(x, start);
  const State k2 = f(x + (0.5 * h) * k1, mid);
  const State k3 = f(x + (0.5 * h) * k2, mid);
  const State k4 = f(x + h * k3, end);
  x += (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
}

}  // namespace cdpr
