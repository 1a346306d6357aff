// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/simd.hpp: double vectors of the GCC/Clang vector extension at the
// widest width the compiler may use (AVX-512: 8 lanes, AVX: 4, otherwise SSE2: 2), so no wider
// vector ever crosses a function boundary (no ABI change, no -Wpsabi), and the branch-free
// polynomial sin/cos and atan2 on any of these widths.
//
// The native width follows the compiler flags of the translation unit, as Eigen's packets do:
// compile every translation unit of a program with the same target flags.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

#if defined(__SSE2__) || defined(_M_X64)
#include <immintrin.h>
#endif

namespace wbwam::detail {

#if defined(__AVX512F__)
inline constexpr std::size_t native_lanes = 8;
#elif defined(__AVX__)
inline constexpr std::size_t native_lanes = 4;
#else
inline constexpr std::size_t native_lanes = 2;
#endif

template <std::size_t N>
struct vector_types;
template <>
struct vector_types<2> {
  typedef double f64 __attribute__((vector_size(16)));
  typedef std::int64_t i64 __attribute__((vector_size(16)));
};
template <>
struct vector_types<4> {
  typedef double f64 __attribute__((vector_size(32)));
  typedef std::int64_t i64 __attribute__((vector_size(32)));
};
template <>
struct vector_types<8> {
  typedef double f64 __attribute__((vector_size(64)));
  typedef std::int64_t i64 __attribute__((vector_size(64)));
};
/// N doubles in one vector (N <= native_lanes wherever it is used by value).
template <std::size_t N>
using f64v = typename vector_types<N>::f64;
template <std::size_t N>
using i64v = typename vector_types<N>::i64;

typedef f64v<2> f64x2;  // the scalar path's two-joint kernel

/// Lane-wise select: m (all ones / all zeros per lane) ? a : b.
template <class V, class I>
[[gnu::always_inline]] inline V select_bits(const I& m, const V& a, const V& b) {
  return std::bit_cast<V>((std::bit_cast<I>(a) & m) | (std::bit_cast<I>(b) & ~m));
}

/// sin and cos of every lane: Cody–Waite reduction by π/2 (3-part constant, exact products for
/// |x| < 2^20·π/2), degree-15/16 Taylor kernels on |r| ≤ π/4 (truncation < 5e-17), quadrant
/// selection by bit masks. A few ulp for |x| ≤ 1e5. V is a vector type (or double), I its integer twin.
template <class V, class I>
[[gnu::always_inline]] inline void sin_cos_kernel(const V& x, V& s, V& c) {
  // k = round(x · 2/π) with the 1.5·2^52 shifter; the low bits of t's representation are k mod 4.
  constexpr double two_over_pi = 0.63661977236758134308;
  constexpr double shifter = 6755399441055744.0;
  // π/2 = p1 + p2 + p3, each with at most 33 significant bits (k · p1 and k · p2 are exact).
  constexpr double p1 = 1.57079632673412561417e+00;
  constexpr double p2 = 6.07710050630396597660e-11;
  constexpr double p3 = 2.02226624871116645580e-21;
  const V t = x * two_over_pi + shifter;
  const V k = t - shifter;
  const V r = ((x - k * p1) - k * p2) - k * p3;
  const V r2 = r * r;
  // Taylor kernels on |r| ≤ π/4: sin r = r Σ_{n≤7} (−1)^n r^{2n}/(2n+1)!,  cos r = Σ_{n≤8} (−1)^n r^{2n}/(2n)!.
  V ps = r2 * (-1.0 / 1307674368000.0) + 1.0 / 6227020800.0;
  ps = ps * r2 + -1.0 / 39916800.0;
  ps = ps * r2 + 1.0 / 362880.0;
  ps = ps * r2 + -1.0 / 5040.0;
  ps = ps * r2 + 1.0 / 120.0;
  ps = ps * r2 + -1.0 / 6.0;
  const V sr = r + r * r2 * ps;
  V pc = r2 * (1.0 / 20922789888000.0) + -1.0 / 87178291200.0;
  pc = pc * r2 + 1.0 / 479001600.0;
  pc = pc * r2 + -1.0 / 3628800.0;
  pc = pc * r2 + 1.0 / 40320.0;
  pc = pc * r2 + -1.0 / 720.0;
  pc = pc * r2 + 1.0 / 24.0;
  pc = pc * r2 + -0.5;
  const V cr = r2 * pc + 1.0;
  // Quadrant q = k mod 4: (sin, cos) = (sr, cr), (cr, −sr), (−sr, −cr), (−cr, sr).
  const I q = std::bit_cast<I>(t);
  const I swap = -(q & std::int64_t(1));
  const I sign_s = (q & std::int64_t(2)) << 62;
  const I sign_c = ((q + std::int64_t(1)) & std::int64_t(2)) << 62;
  const I srb = std::bit_cast<I>(sr), crb = std::bit_cast<I>(cr);
  s = std::bit_cast<V>(((srb & ~swap) | (crb & swap)) ^ sign_s);
  c = std::bit_cast<V>(((crb & ~swap) | (srb & swap)) ^ sign_c);
}

[[gnu::always_inline]] inline void sin_cos2(const f64x2& x, f64x2& s, f64x2& c) {
  sin_cos_kernel<f64x2, i64v<2>>(x, s, c);
}

/// The same kernel for one double (no libm call, no branches).
[[gnu::always_inline]] inline void sin_cos1(double x, double& s, double& c) {
  f64x2 sv, cv;
  sin_cos2(f64x2{x, x}, sv, cv);
  s = sv[0];
  c = cv[0];
}

/// a·b + c (fused where the target has FMA; GCC contracts by itself, Clang needs the intrinsic).
template <std::size_t N>
[[gnu::always_inline]] inline f64v<N> fmadd_v(const f64v<N>& a, const f64v<N>& b, const f64v<N>& c) {
#if defined(__AVX512F__)
  if constexpr (N == 8) return f64v<8>(_mm512_fmadd_pd(__m512d(a), __m512d(b), __m512d(c)));
#endif
#if defined(__FMA__)
  if constexpr (N == 4) return f64v<4>(_mm256_fmadd_pd(__m256d(a), __m256d(b), __m256d(c)));
  if constexpr (N == 2) return f64v<2>(_mm_fmadd_pd(__m128d(a), __m128d(b), __m128d(c)));
#endif
  return a * b + c;
}

/// Lane-wise square root.
template <std::size_t N>
[[gnu::always_inline]] inline f64v<N> sqrt_v(const f64v<N>& x) {
#if defined(__AVX512F__)
  if constexpr (N == 8) return f64v<8>(_mm512_maskz_sqrt_pd(__mmask8(0xff), __m512d(x)));  // maskz: no undefined source
#endif
#if defined(__AVX__)
  if constexpr (N == 4) return f64v<4>(_mm256_sqrt_pd(__m256d(x)));
#endif
#if defined(__SSE2__) || defined(_M_X64)
  if constexpr (N == 2) return f64v<2>(_mm_sqrt_pd(__m128d(x)));
#endif
  f64v<N> r = x;
  for (std::size_t i = 0; i < N; ++i) r[i] = std::sqrt(x[i]);
  return r;
}

/// atan2(y, x) for y >= 0 (the geodesic's sine part is a norm) on every lane, branch-free: octant
/// reduction to t = min/max ∈ [0, 1], then t > tan(π/8) → (t − 1)/(t + 1) + π/4, then the odd
/// Taylor series of atan to u^41 (|u| ≤ tan(π/8): truncation < 1e-17). Within a few ulp of
/// std::atan2 (tested).
template <std::size_t N>
[[gnu::always_inline]] inline f64v<N> atan2_nonnegative_v(const f64v<N>& y, const f64v<N>& x) {
  using V = f64v<N>;
  using I = i64v<N>;
  constexpr double pi = 3.141592653589793238462643383279502884;
  constexpr double tan_pi_8 = 0.4142135623730950488016887242096981;
  const I sign_bit = I{} + std::int64_t(0x7fffffffffffffff);
  const V ax = std::bit_cast<V>(std::bit_cast<I>(x) & sign_bit);
  const I swap = (I)(y > ax);
  const V num = select_bits(swap, ax, y), den = select_bits(swap, y, ax);
  const I den_pos = (I)(den > 0.0);
  const V t = select_bits(den_pos, V(num / select_bits(den_pos, den, V{} + 1.0)), V{});
  const I reduce = (I)(t > tan_pi_8);
  const V u = select_bits(reduce, V((t - 1.0) / (t + 1.0)), t);
  const V z = u * u;
  V poly = V{} + 1.0 / 41.0;
  for (int n = 19; n >= 0; --n) poly = poly * z + (n % 2 ? -1.0 : 1.0) / double(2 * n + 1);
  V a = u * poly + select_bits(reduce, V{} + pi / 4, V{});
  a = select_bits(swap, V(pi / 2 - a), a);
  const I x_neg = (I)(x < 0.0);
  return select_bits(x_neg, V(pi - a), a);
}

}  // namespace wbwam::detail

namespace wbwam::detail {

/// Index k of the rows (a, b) after the butterfly stage that swaps bit d of the row and column
/// index: a' = (k & d) ? b[k − d] : a[k],  b' = (k & d) ? b[k] : a[k + d].
template <std::size_t N, std::size_t D>
consteval int butterfly_low(std::size_t k) {
  return int((k & D) ? N + k - D : k);
}
template <std::size_t N, std::size_t D>
consteval int butterfly_high(std::size_t k) {
  return int((k & D) ? N + k : k + D);
}

template <std::size_t N, std::size_t D, std::size_t... K>
[[gnu::always_inline]] inline void butterfly_stage(f64v<N>* rows, std::index_sequence<K...>) {
  for (std::size_t r = 0; r < N; ++r) {
    if (r & D) continue;
    const f64v<N> a = rows[r], b = rows[r + D];
    rows[r] = __builtin_shufflevector(a, b, butterfly_low<N, D>(K)...);
    rows[r + D] = __builtin_shufflevector(a, b, butterfly_high<N, D>(K)...);
  }
}

/// In-place transpose of an N × N block held as N vectors (rows ↔ lanes): log2 N butterfly stages.
template <std::size_t N>
[[gnu::always_inline]] inline void transpose_block(f64v<N>* rows) {
  butterfly_stage<N, 1>(rows, std::make_index_sequence<N>{});
  if constexpr (N >= 4) butterfly_stage<N, 2>(rows, std::make_index_sequence<N>{});
  if constexpr (N >= 8) butterfly_stage<N, 4>(rows, std::make_index_sequence<N>{});
}

}  // namespace wbwam::detail
