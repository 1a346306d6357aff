// SPDX-License-Identifier: BSD-3-Clause
// wbwam's own seeded random numbers. The engine (PCG32, XSH-RR 64/32) and every transform below
// are fully specified here, so the same seed gives the same numbers with g++ and clang++ on any
// platform with IEEE doubles and a correctly rounded libm (glibc). std::normal_distribution and
// friends are implementation-defined and are never used. Generators are passed explicitly.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>

#include "wbwam/config.hpp"

namespace wbwam {

/// PCG32 (O'Neill 2014, "PCG: a family of simple fast space-efficient statistically good
/// algorithms"): a 64-bit LCG state with an xorshift-high / random-rotate output permutation.
/// `stream` selects one of 2^63 independent sequences, e.g. one per data worker.
/// Satisfies std::uniform_random_bit_generator.
class pcg32 {
 public:
  using result_type = std::uint32_t;

  explicit constexpr pcg32(std::uint64_t seed = 0x853c49e6748fea9bULL, std::uint64_t stream = 0xda3e39cb94b95bdbULL)
      : inc_((stream << 1u) | 1u) {
    state_ = 0;
    step();
    state_ += seed;
    step();
  }

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }

  constexpr result_type operator()() {
    const std::uint64_t old = state_;
    step();
    const auto xorshifted = static_cast<std::uint32_t>(((old >> 18u) ^ old) >> 27u);
    const auto rot = static_cast<std::uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }

  /// Advance by `delta` draws in O(log delta) (Brown, "Random number generation with arbitrary strides").
  constexpr void discard(std::uint64_t delta) {
    std::uint64_t acc_mult = 1, acc_plus = 0, cur_mult = kMultiplier, cur_plus = inc_;
    while (delta > 0) {
      if (delta & 1u) {
        acc_mult *= cur_mult;
        acc_plus = acc_plus * cur_mult + cur_plus;
      }
      cur_plus = (cur_mult + 1) * cur_plus;
      cur_mult *= cur_mult;
      delta >>= 1u;
    }
    state_ = acc_mult * state_ + acc_plus;
  }

  friend constexpr bool operator==(const pcg32&, const pcg32&) = default;

 private:
  static constexpr std::uint64_t kMultiplier = 6364136223846793005ULL;
  constexpr void step() { state_ = state_ * kMultiplier + inc_; }
  std::uint64_t state_;
  std::uint64_t inc_;
};

/// A 64-bit word from two 32-bit draws (high word first).
template <std::uniform_random_bit_generator G>
std::uint64_t next_u64(G& g) {
  static_assert(G::min() == 0 && G::max() == 0xffffffffu, "wbwam transforms expect a 32-bit generator");
  const std::uint64_t hi = g();
  const std::uint64_t lo = g();
  return (hi << 32u) | lo;
}

/// Uniform double in [0, 1) with 53 random bits.
template <std::uniform_random_bit_generator G>
double uniform01(G& g) {
  return static_cast<double>(next_u64(g) >> 11u) * 0x1.0p-53;
}

/// Uniform double in the open interval (0, 1): safe for log and for inverse CDFs.
template <std::uniform_random_bit_generator G>
double uniform_open01(G& g) {
  return (static_cast<double>(next_u64(g) >> 11u) + 0.5) * 0x1.0p-53;
}

/// Uniform double in [a, b).
template <std::uniform_random_bit_generator G>
double uniform(G& g, double a, double b) {
  return a + (b - a) * uniform01(g);
}

/// Standard normal by Box–Muller (the cosine branch): r = sqrt(-2 ln u1), z = r cos(2π u2).
/// Two uniforms per draw, no hidden state, so draws are reproducible in any order.
template <std::uniform_random_bit_generator G>
double standard_normal(G& g) {
  const double u1 = uniform_open01(g);
  const double u2 = uniform01(g);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

/// Normal with mean mu and standard deviation s.
template <std::uniform_random_bit_generator G>
double normal(G& g, double mu, double s) {
  return mu + s * standard_normal(g);
}

/// Gamma(alpha, 1) by Marsaglia & Tsang (2000), "A simple method for generating gamma variables";
/// alpha < 1 uses Gamma(alpha + 1) · U^(1/alpha).
template <std::uniform_random_bit_generator G>
double gamma(G& g, double alpha) {
  WBWAM_CHECK(alpha > 0.0 && std::isfinite(alpha), "gamma: expected a finite shape alpha > 0, got ", alpha);
  if (alpha < 1.0) {
    const double u = uniform_open01(g);
    return gamma(g, alpha + 1.0) * std::pow(u, 1.0 / alpha);
  }
  const double d = alpha - 1.0 / 3.0;
  const double c = 1.0 / std::sqrt(9.0 * d);
  for (;;) {
    double x = 0.0, v = 0.0;
    do {
      x = standard_normal(g);
      v = 1.0 + c * x;
    } while (v <= 0.0);
    v = v * v * v;
    const double u = uniform_open01(g);
    if (u < 1.0 - 0.0331 * (x * x) * (x * x)) return d * v;
    if (std::log(u) < 0.5 * x * x + d * (1.0 - v + std::log(v))) return d * v;
  }
}

/// Beta(a, b) = X / (X + Y) with X ~ Gamma(a), Y ~ Gamma(b). Always in [0, 1].
template <std::uniform_random_bit_generator G>
double beta(G& g, double a, double b) {
  WBWAM_CHECK(a > 0.0 && b > 0.0, "beta: expected shapes a > 0 and b > 0, got a = ", a, ", b = ", b);
  const double x = gamma(g, a);
  const double y = gamma(g, b);
  return x / (x + y);
}

}  // namespace wbwam
