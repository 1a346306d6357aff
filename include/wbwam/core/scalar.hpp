// SPDX-License-Identifier: BSD-3-Clause
// Scalar traits: what generic code may ask of a Scalar (double, float, AD types, strict test scalars).
#pragma once

#include <cmath>
#include <type_traits>

namespace wbwam {

/// The underlying real of a scalar: double for double and for AutoDiffScalar<VectorXd>, etc.
/// Specialize for AD types whose value type is not found by the default rule.
template <class Scalar, class = void>
struct scalar_traits {
  using real = Scalar;
  static constexpr real value(const Scalar& s) { return s; }
};

/// Types with a `.value()` (Eigen::AutoDiffScalar, our dual) expose its real part.
template <class Scalar>
struct scalar_traits<Scalar, std::void_t<decltype(std::declval<const Scalar&>().value())>> {
  using real = std::remove_cvref_t<decltype(std::declval<const Scalar&>().value())>;
  static real value(const Scalar& s) { return s.value(); }
};

/// The real value of a scalar, for checks and printing (never for math that must carry derivatives).
template <class Scalar>
auto value_of(const Scalar& s) {
  return scalar_traits<Scalar>::value(s);
}

/// True when the real part is finite (NaN/inf checks at public boundaries).
template <class Scalar>
bool is_finite(const Scalar& s) {
  using std::isfinite;
  return isfinite(value_of(s));
}

}  // namespace wbwam
