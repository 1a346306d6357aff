// SPDX-License-Identifier: BSD-3-Clause
// simd<W>: W doubles processed in lockstep, a Scalar that flows through the same kinematics
// templates (the batch path of kinematics/batch.hpp, the FK-loss lanes). Built on the GCC/Clang
// vector extension as W/C vectors of C = min(W, native) lanes, where native is the widest width
// the translation unit's flags allow (2 on baseline x86-64, 4 with AVX, 8 with AVX-512): the same
// source compiles to SSE2, AVX2 or AVX-512 code, and no vector wider than the target's registers
// is ever passed by value.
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
  /// Lanes per hardware vector and vectors per packet.
  static constexpr std::size_t chunk = W < detail::native_lanes ? W : detail::native_lanes;
  static constexpr std::size_t chunks = W / chunk;
  using chunk_type = detail::f64v<chunk>;

  chunk_type v[chunks];  ///< uninitialized unless set, like a double (so kernels' arrays cost nothing)

  simd() = default;
  /// Every lane = x.
  [[gnu::always_inline]] explicit simd(double x) {
    for (std::size_t k = 0; k < chunks; ++k) v[k] = chunk_type{} + x;
  }
  double operator[](std::size_t i) const {
    double x;
    __builtin_memcpy(&x, reinterpret_cast<const char*>(v) + i * sizeof(double), sizeof(double));
    return x;
  }
  /// Lane i = x (the other lanes are not read, so an uninitialized packet can be filled lane by lane).
  void set(std::size_t i, double x) { __builtin_memcpy(reinterpret_cast<char*>(v) + i * sizeof(double), &x, sizeof(double)); }
  /// Lanes from / to W contiguous doubles.
  [[gnu::always_inline]] static simd load(const double* p) {
    simd r;
    __builtin_memcpy(static_cast<void*>(r.v), p, sizeof(r.v));
    return r;
  }
  [[gnu::always_inline]] void store(double* p) const { __builtin_memcpy(p, static_cast<const void*>(v), sizeof(v)); }

#define WBWAM_SIMD_BINARY(op)                                                            \
  [[gnu::always_inline]] friend simd operator op(const simd& a, const simd& b) {         \
    simd r;                                                                              \
    for (std::size_t k = 0; k < chunks; ++k) r.v[k] = a.v[k] op b.v[k];                  \
    return r;                                                                            \
  }                                                                                      \
  [[gnu::always_inline]] simd& operator op##=(const simd& b) {                           \
    for (std::size_t k = 0; k < chunks; ++k) v[k] = v[k] op b.v[k];                      \
    return *this;                                                                        \
  }
  WBWAM_SIMD_BINARY(+)
  WBWAM_SIMD_BINARY(-)
  WBWAM_SIMD_BINARY(*)
  WBWAM_SIMD_BINARY(/)
#undef WBWAM_SIMD_BINARY
  [[gnu::always_inline]] friend simd operator-(const simd& a) {
    simd r;
    for (std::size_t k = 0; k < chunks; ++k) r.v[k] = -a.v[k];
    return r;
  }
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
[[gnu::always_inline]] inline void sin_cos(const simd<W>& x, simd<W>& s, simd<W>& c) {
  constexpr std::size_t C = simd<W>::chunk;
  for (std::size_t k = 0; k < simd<W>::chunks; ++k)
    detail::sin_cos_kernel<detail::f64v<C>, detail::i64v<C>>(x.v[k], s.v[k], c.v[k]);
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
/// a·b + c on every lane (one fused multiply-add per vector where the target has FMA).
template <std::size_t W>
[[gnu::always_inline]] inline simd<W> fma(const simd<W>& a, const simd<W>& b, const simd<W>& c) {
  simd<W> r;
  for (std::size_t k = 0; k < simd<W>::chunks; ++k) r.v[k] = detail::fmadd_v<simd<W>::chunk>(a.v[k], b.v[k], c.v[k]);
  return r;
}
/// Lane-wise square root.
template <std::size_t W>
[[gnu::always_inline]] inline simd<W> sqrt(const simd<W>& x) {
  simd<W> r;
  for (std::size_t k = 0; k < simd<W>::chunks; ++k) r.v[k] = detail::sqrt_v<simd<W>::chunk>(x.v[k]);
  return r;
}
/// atan2(y, x) for y >= 0 on every lane (branch-free, within a few ulp of std::atan2).
template <std::size_t W>
[[gnu::always_inline]] inline simd<W> atan2_nonnegative(const simd<W>& y, const simd<W>& x) {
  simd<W> r;
  for (std::size_t k = 0; k < simd<W>::chunks; ++k) r.v[k] = detail::atan2_nonnegative_v<simd<W>::chunk>(y.v[k], x.v[k]);
  return r;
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
