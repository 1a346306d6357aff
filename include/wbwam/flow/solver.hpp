// SPDX-License-Identifier: BSD-3-Clause
// Explicit ODE solvers for dx/dsigma = v(x, sigma), integrated from sigma = 1 (noise) to 0 (data).
// A solver is a small type whose `step` is written against a *stepper*: a handle to the state x
// and a few preallocated registers, so the same solver drives a single tensor (integrate) or the
// video and action tensors in lock-step on their own grids (integrate_lockstep).
#pragma once

#include <concepts>
#include <cstddef>

namespace wbwam {

/// What a solver's `step` may ask of its stepper, for one step sigma_0 -> sigma_1 with
/// h = sigma_1 - sigma_0 (< 0). Register 0 is the state x (updated in place); registers
/// 1..S::buffers are workspace tensors of x's shape. No operation allocates.
///   - `st.eval(src, c, dst)`    r[dst] = v(r[src], sigma_0 + c h)      (src != dst; c = 0 and 1 are exact)
///   - `st.set(dst, src, a, k)`  r[dst] = r[src] + a h r[k]
///   - `st.add(dst, a, k)`       r[dst] += a h r[k]
///   - `st.copy(dst, src)`       r[dst] = r[src]
template <class St>
concept Stepper = requires(St& st, int i, double c) {
  st.eval(i, c, i);
  st.set(i, i, c, i);
  st.add(i, c, i);
  st.copy(i, i);
};

namespace detail {
/// A minimal Stepper, used only to check solvers against OdeSolver.
struct stepper_archetype {
  void eval(int, double, int) {}
  void set(int, int, double, int) {}
  void add(int, double, int) {}
  void copy(int, int) {}
};
}  // namespace detail

/// An ODE solver `O`. Required:
///   - `O::buffers`      (std::size_t) workspace registers its step needs
///   - `O::evaluations`  (int) velocity-field calls per step
///   - `O::order`        (int) global order of accuracy
///   - `O::name`         (const char*) for tables and logs
///   - `o.step(st)`      one step, for any Stepper st
template <class O>
concept OdeSolver = requires(const O& o, detail::stepper_archetype& st) {
  { O::buffers } -> std::convertible_to<std::size_t>;
  { O::evaluations } -> std::convertible_to<int>;
  { O::order } -> std::convertible_to<int>;
  { O::name } -> std::convertible_to<const char*>;
  o.step(st);
};

/// Euler (the Fast-WAM / WB-WAM reference, b.1): x <- x + h v(x, sigma_0). Order 1.
struct euler {
  static constexpr std::size_t buffers = 1;
  static constexpr int evaluations = 1;
  static constexpr int order = 1;
  static constexpr const char* name = "euler";
  template <Stepper St>
  void step(St& st) const {
    st.eval(0, 0.0, 1);
    st.add(0, 1.0, 1);
  }
};

/// Heun (explicit trapezoid): k1 = v(x, sigma_0), k2 = v(x + h k1, sigma_1), x <- x + h (k1 + k2) / 2. Order 2.
struct heun {
  static constexpr std::size_t buffers = 2;
  static constexpr int evaluations = 2;
  static constexpr int order = 2;
  static constexpr const char* name = "heun";
  template <Stepper St>
  void step(St& st) const {
    st.eval(0, 0.0, 1);    // r1 = k1
    st.set(2, 0, 1.0, 1);  // r2 = x + h k1
    st.add(0, 0.5, 1);     // x += h k1 / 2
    st.eval(2, 1.0, 1);    // r1 = k2
    st.add(0, 0.5, 1);     // x += h k2 / 2
  }
};

/// Explicit midpoint: k1 = v(x, sigma_0), k2 = v(x + h k1 / 2, sigma_0 + h / 2), x <- x + h k2. Order 2.
struct midpoint {
  static constexpr std::size_t buffers = 2;
  static constexpr int evaluations = 2;
  static constexpr int order = 2;
  static constexpr const char* name = "midpoint";
  template <Stepper St>
  void step(St& st) const {
    st.eval(0, 0.0, 1);
    st.set(2, 0, 0.5, 1);
    st.eval(2, 0.5, 1);
    st.add(0, 1.0, 1);
  }
};

/// Classical Runge–Kutta: x <- x + h (k1 + 2 k2 + 2 k3 + k4) / 6. Order 4.
struct rk4 {
  static constexpr std::size_t buffers = 3;
  static constexpr int evaluations = 4;
  static constexpr int order = 4;
  static constexpr const char* name = "rk4";
  template <Stepper St>
  void step(St& st) const {
    // r1 = stage velocity, r2 = stage point, r3 = running sum x + h sum_i b_i k_i.
    st.eval(0, 0.0, 1);
    st.set(3, 0, 1.0 / 6.0, 1);
    st.set(2, 0, 0.5, 1);
    st.eval(2, 0.5, 1);
    st.add(3, 1.0 / 3.0, 1);
    st.set(2, 0, 0.5, 1);
    st.eval(2, 0.5, 1);
    st.add(3, 1.0 / 3.0, 1);
    st.set(2, 0, 1.0, 1);
    st.eval(2, 1.0, 1);
    st.add(3, 1.0 / 6.0, 1);
    st.copy(0, 3);
  }
};

}  // namespace wbwam
