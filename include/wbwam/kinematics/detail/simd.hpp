// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/simd.hpp: 2-lane double vectors (GCC/Clang vector extension, SSE2
// on baseline x86-64; wider packets are arrays of them, so no AVX ABI is assumed) and the
// branch-free polynomial sin/cos.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace wbwam::detail {

typedef double f64x2 __attribute__((vector_size(16)));
typedef std::int64_t i64x2 __attribute__((vector_size(16)));

inline f64x2 splat2(double x) { return f64x2{x, x}; }

[[gnu::always_inline]] inline void sin_cos2(f64x2 x, f64x2& s, f64x2& c) {
  // k = round(x · 2/π) with the 1.5·2^52 shifter; the low bits of t's representation are k mod 4.
  constexpr double two_over_pi = 0.63661977236758134308;
  constexpr double shifter = 6755399441055744.0;
  // π/2 = p1 + p2 + p3, each with at most 33 significant bits (k · p1 and k · p2 are exact).
  constexpr double p1 = 1.57079632673412561417e+00;
  constexpr double p2 = 6.07710050630396597660e-11;
  constexpr double p3 = 2.02226624871116645580e-21;
  const f64x2 t = x * splat2(two_over_pi) + splat2(shifter);
  const f64x2 k = t - splat2(shifter);
  const f64x2 r = ((x - k * splat2(p1)) - k * splat2(p2)) - k * splat2(p3);
  const f64x2 r2 = r * r;
  // Taylor kernels on |r| ≤ π/4: sin r = r Σ_{n≤7} (−1)^n r^{2n}/(2n+1)!,  cos r = Σ_{n≤8} (−1)^n r^{2n}/(2n)!.
  f64x2 ps = splat2(-1.0 / 1307674368000.0);
  ps = ps * r2 + splat2(1.0 / 6227020800.0);
  ps = ps * r2 + splat2(-1.0 / 39916800.0);
  ps = ps * r2 + splat2(1.0 / 362880.0);
  ps = ps * r2 + splat2(-1.0 / 5040.0);
  ps = ps * r2 + splat2(1.0 / 120.0);
  ps = ps * r2 + splat2(-1.0 / 6.0);
  const f64x2 sr = r + r * r2 * ps;
  f64x2 pc = splat2(1.0 / 20922789888000.0);
  pc = pc * r2 + splat2(-1.0 / 87178291200.0);
  pc = pc * r2 + splat2(1.0 / 479001600.0);
  pc = pc * r2 + splat2(-1.0 / 3628800.0);
  pc = pc * r2 + splat2(1.0 / 40320.0);
  pc = pc * r2 + splat2(-1.0 / 720.0);
  pc = pc * r2 + splat2(1.0 / 24.0);
  pc = pc * r2 + splat2(-0.5);
  const f64x2 cr = splat2(1.0) + r2 * pc;
  // Quadrant q = k mod 4: (sin, cos) = (sr, cr), (cr, −sr), (−sr, −cr), (−cr, sr).
  const i64x2 q = std::bit_cast<i64x2>(t);
  const i64x2 one{1, 1};
  const i64x2 swap = -(q & one);
  const i64x2 sign_s = (q & (one + one)) << 62;
  const i64x2 sign_c = ((q + one) & (one + one)) << 62;
  const i64x2 srb = std::bit_cast<i64x2>(sr), crb = std::bit_cast<i64x2>(cr);
  s = std::bit_cast<f64x2>(((srb & ~swap) | (crb & swap)) ^ sign_s);
  c = std::bit_cast<f64x2>(((crb & ~swap) | (srb & swap)) ^ sign_c);
}

/// The same kernel for one double (the scalar FK path): no libm call, no branches.
[[gnu::always_inline]] inline void sin_cos1(double x, double& s, double& c) {
  constexpr double two_over_pi = 0.63661977236758134308;
  constexpr double shifter = 6755399441055744.0;
  constexpr double p1 = 1.57079632673412561417e+00;
  constexpr double p2 = 6.07710050630396597660e-11;
  constexpr double p3 = 2.02226624871116645580e-21;
  const double t = x * two_over_pi + shifter;
  const double k = t - shifter;
  const double r = ((x - k * p1) - k * p2) - k * p3;
  const double r2 = r * r;
  double ps = -1.0 / 1307674368000.0;
  ps = ps * r2 + 1.0 / 6227020800.0;
  ps = ps * r2 - 1.0 / 39916800.0;
  ps = ps * r2 + 1.0 / 362880.0;
  ps = ps * r2 - 1.0 / 5040.0;
  ps = ps * r2 + 1.0 / 120.0;
  ps = ps * r2 - 1.0 / 6.0;
  const double sr = r + r * r2 * ps;
  double pc = 1.0 / 20922789888000.0;
  pc = pc * r2 - 1.0 / 87178291200.0;
  pc = pc * r2 + 1.0 / 479001600.0;
  pc = pc * r2 - 1.0 / 3628800.0;
  pc = pc * r2 + 1.0 / 40320.0;
  pc = pc * r2 - 1.0 / 720.0;
  pc = pc * r2 + 1.0 / 24.0;
  pc = pc * r2 - 0.5;
  const double cr = 1.0 + r2 * pc;
  const std::uint64_t q = std::bit_cast<std::uint64_t>(t);
  const std::uint64_t swap = std::uint64_t(0) - (q & 1u);
  const std::uint64_t sign_s = (q & 2u) << 62;
  const std::uint64_t sign_c = ((q + 1u) & 2u) << 62;
  const std::uint64_t srb = std::bit_cast<std::uint64_t>(sr), crb = std::bit_cast<std::uint64_t>(cr);
  s = std::bit_cast<double>(((srb & ~swap) | (crb & swap)) ^ sign_s);
  c = std::bit_cast<double>(((crb & ~swap) | (srb & swap)) ^ sign_c);
}

}  // namespace wbwam::detail
