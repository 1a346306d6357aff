// SPDX-License-Identifier: BSD-3-Clause
// simd<W>: W doubles processed in lockstep, a Scalar that flows through the same kinematics
// templates (the batch path of kinematics/batch.hpp). Built on the GCC/Clang vector extension as
// W/2 two-lane vectors, so it compiles to SSE2 on baseline x86-64 and to wider units when the
// compiler may use them.
#pragma once

#include <cmath>
#include <cstddef>
#include <ostream>

#include <Eigen/Core>

#include "wbwam/kinematics/detail/simd.hpp"

namespace wbwam {

/// A packet of W doubles (W = 2, 4 or 8) with element-wise arithmetic and sin/cos.
template <std::size_t W>
struct simd {
  static_assert(W == 2 || W == 4 || W == 8, "simd<W>: W must be 2, 4 or 8");
  static constexpr std::size_t width = W;
  static constexpr std::size_t chunks = W / 2;

  detail::f64x2 v[chunks]{};  ///< zero unless set (keeps -Wmaybe-uninitialized quiet in users' code)

  simd() = default;
  /// Every lane = x.
  explicit simd(double x) {
    for (std::size_t k = 0; k < chunks; ++k) v[k] = detail::splat2(x);
  }
  double operator[](std::size_t i) const { return v[i / 2][i % 2]; }
  void set(std::size_t i, double x) {
    const detail::f64x2 old = v[i / 2];
    v[i / 2] = i % 2 == 0 ? detail::f64x2{x, old[1]} : detail::f64x2{old[0], x};
  }

  friend simd operator+(const simd& a, const simd& b) { simd r; for (std::size_t k = 0; k < chunks; ++k) r.v[k] = a.v[k] + b.v[k]; return r; }
  friend simd operator-(const simd& a, const simd& b) { simd r; for (std::size_t k = 0; k < chunks; ++k) r.v[k] = a.v[k] - b.v[k]; return r; }
  friend simd operator*(const simd& a, const simd& b) { simd r; for (std::size_t k = 0; k < chunks; ++k) r.v[k] = a.v[k] * b.v[k]; return r; }
  friend simd operator/(const simd& a, const simd& b) { simd r; for (std::size_t k = 0; k < chunks; ++k) r.v[k] = a.v[k] / b.v[k]; return r; }
  friend simd operator-(const simd& a) { simd r; for (std::size_t k = 0; k < chunks; ++k) r.v[k] = -a.v[k]; return r; }
  simd& operator+=(const simd& b) { for (std::size_t k = 0; k < chunks; ++k) v[k] += b.v[k]; return *this; }
  simd& operator-=(const simd& b) { for (std::size_t k = 0; k < chunks; ++k) v[k] -= b.v[k]; return *this; }
  simd& operator*=(const simd& b) { for (std::size_t k = 0; k < chunks; ++k) v[k] *= b.v[k]; return *this; }
  friend std::ostream& operator<<(std::ostream& os, const simd& a) {
    os << "[";
    for (std::size_t i = 0; i < W; ++i) os << (i ? ", " : "") << a[i];
    return os << "]";
  }
};

/// sin and cos of every lane in one branch-free polynomial evaluation: Cody–Waite reduction by π/2
/// (3-part constant, exact products for |x| < 2^20·π/2), degree-15/16 Taylor kernels on |r| ≤ π/4
/// (truncation < 5e-17), quadrant selection by bit masks. A few ulp for |x| ≤ 1e5.
template <std::size_t W>
inline void sin_cos(const simd<W>& x, simd<W>& s, simd<W>& c) {
  for (std::size_t k = 0; k < simd<W>::chunks; ++k) detail::sin_cos2(x.v[k], s.v[k], c.v[k]);
}
template <std::size_t W>
inline simd<W> sin(const simd<W>& x) {
  simd<W> s, c;
  sin_cos(x, s, c);
  return s;
}
template <std::size_t W>
inline simd<W> cos(const simd<W>& x) {
  simd<W> s, c;
  sin_cos(x, s, c);
  return c;
}
/// True when every lane is finite.
template <std::size_t W>
inline bool is_finite(const simd<W>& x) {
  for (std::size_t i = 0; i < W; ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

}  // namespace wbwam

template <std::size_t W>
struct Eigen::NumTraits<wbwam::simd<W>> : Eigen::GenericNumTraits<double> {
  using Real = wbwam::simd<W>;
  using NonInteger = wbwam::simd<W>;
  using Nested = wbwam::simd<W>;
  using Literal = wbwam::simd<W>;
  static constexpr int IsComplex = 0;
  static constexpr int IsInteger = 0;
  static constexpr int IsSigned = 1;
  static constexpr int RequireInitialization = 1;
  static constexpr int ReadCost = 1;
  static constexpr int AddCost = 1;
  static constexpr int MulCost = 1;
};
