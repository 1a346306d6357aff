// SPDX-License-Identifier: BSD-3-Clause
// The TensorBackend concept: what a tensor library must provide for wbwam's flow-matching,
// masking and normalization algorithms. Algorithms are written once against it.
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>

namespace wbwam {

using index_t = std::ptrdiff_t;

/// The shape of a [B, T, D] tensor: batch, horizon (chunk index), feature dim.
struct shape3 {
  index_t batch = 0;
  index_t horizon = 0;
  index_t dim = 0;
  constexpr index_t size() const { return batch * horizon * dim; }
  friend constexpr bool operator==(const shape3&, const shape3&) = default;
};

/// A backend `B` (one per scalar type) provides, for rank-3 [B, T, D] tensors:
///
///  types
///   - `B::scalar`                      the element type
///   - `B::tensor`                      owning storage
///   - `B::view`, `B::const_view`       non-owning handles (cheap to copy)
///  creation and mapping (cold: may allocate)
///   - `B::make(shape3)`                a zero-filled tensor
///   - `B::view_of(tensor&)`, `B::view_of(const tensor&)`
///   - `B::map(scalar*, shape3)`        a view over external memory (batch-major, row-major,
///                                       contiguous: any inference runtime's buffer), no copy
///   - `B::map(const scalar*, shape3)`  the same, read-only
///  inspection
///   - `B::shape(const_view)`           -> shape3
///   - `B::at(view, b, t, d)`           -> scalar&   (`B::at(const_view, ...)` -> scalar)
///   - `B::sample(view, b)`             -> view of sample b, shape {1, T, D} (same for const_view)
///  elementwise primitives (hot: never allocate; shapes must already match)
///   - `B::fill(view out, scalar a)`                         out = a
///   - `B::copy(view out, const_view x)`                     out = x
///   - `B::axpby(view out, scalar a, const_view x, scalar b, const_view y)`   out = a·x + b·y
///   - `B::axpy(view out, scalar a, const_view x)`           out += a·x
///   - `B::multiply(view out, const_view m)`                 out ⊙= m
///  reductions
///   - `B::squared_distance(const_view x, const_view y)`           Σ (x − y)²
///   - `B::masked_squared_distance(const_view x, const_view y, const_view m)`   Σ m·(x − y)²
///   - `B::sum(const_view x)`                                      Σ x
///   - `B::all_finite(const_view x)`                               no NaN / inf
///
/// Two models ship: `eigen_backend<Scalar>` (backend/eigen.hpp) and `plain_backend<Scalar>`
/// (backend/plain.hpp), a deliberately naive loop implementation used to cross-check.
template <class B>
concept TensorBackend =
    requires { typename B::scalar; typename B::tensor; typename B::view; typename B::const_view; } &&
    std::convertible_to<typename B::view, typename B::const_view> &&
    requires(typename B::tensor& t, const typename B::tensor& ct, typename B::view v, typename B::const_view cv,
             typename B::scalar a, typename B::scalar* p, const typename B::scalar* cp, shape3 s, index_t i) {
      { B::make(s) } -> std::same_as<typename B::tensor>;
      { B::view_of(t) } -> std::same_as<typename B::view>;
      { B::view_of(ct) } -> std::same_as<typename B::const_view>;
      { B::map(p, s) } -> std::same_as<typename B::view>;
      { B::map(cp, s) } -> std::same_as<typename B::const_view>;
      { B::shape(cv) } -> std::same_as<shape3>;
      { B::at(v, i, i, i) } -> std::same_as<typename B::scalar&>;
      { B::at(cv, i, i, i) } -> std::convertible_to<typename B::scalar>;
      { B::sample(v, i) } -> std::same_as<typename B::view>;
      { B::sample(cv, i) } -> std::same_as<typename B::const_view>;
      B::fill(v, a);
      B::copy(v, cv);
      B::axpby(v, a, cv, a, cv);
      B::axpy(v, a, cv);
      B::multiply(v, cv);
      { B::squared_distance(cv, cv) } -> std::convertible_to<typename B::scalar>;
      { B::masked_squared_distance(cv, cv, cv) } -> std::convertible_to<typename B::scalar>;
      { B::sum(cv) } -> std::convertible_to<typename B::scalar>;
      { B::all_finite(cv) } -> std::same_as<bool>;
    };

}  // namespace wbwam

#include <ostream>
#include "wbwam/config.hpp"

namespace wbwam {

inline std::ostream& operator<<(std::ostream& os, const shape3& s) {
  return os << '[' << s.batch << ", " << s.horizon << ", " << s.dim << ']';
}

/// Throws wbwam::error "what: expected [B, T, D], got [B', T', D']" unless the shapes match.
inline void check_shape(const shape3& actual, const shape3& expected, const char* what) {
  WBWAM_CHECK(actual == expected, what, ": expected shape ", expected, ", got ", actual);
}

}  // namespace wbwam
