// SPDX-License-Identifier: BSD-3-Clause
// The Eigen model of TensorBackend: a [B, T, D] tensor is a row-major [B·T, D] Eigen matrix,
// so every primitive is one vectorized Eigen expression, and a view over external memory is an
// Eigen::Map (no copy).
#pragma once

#include <Eigen/Core>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"

namespace wbwam {

template <class Scalar>
struct eigen_backend {
  using scalar = Scalar;
  using matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// Owning [B, T, D] tensor. `data` is [B·T, D]; sample b occupies rows [b·T, (b+1)·T).
  struct tensor {
    matrix data;
    shape3 shape;
  };

  template <class M>
  struct basic_view {
    M data;  // Eigen::Map of [B·T, D]
    shape3 shape;
    auto sample_rows(index_t b) const { return data.middleRows(b * shape.horizon, shape.horizon); }
  };
  using view = basic_view<Eigen::Map<matrix>>;
  struct const_view : basic_view<Eigen::Map<const matrix>> {
    const_view(Eigen::Map<const matrix> m, shape3 s) : basic_view<Eigen::Map<const matrix>>{m, s} {}
    const_view(const view& v)  // NOLINT: a mutable view converts to a read-only one
        : basic_view<Eigen::Map<const matrix>>{Eigen::Map<const matrix>(v.data.data(), v.data.rows(), v.data.cols()),
                                               v.shape} {}
  };

  static tensor make(shape3 s) {
    WBWAM_CHECK(s.batch >= 0 && s.horizon >= 0 && s.dim >= 0, "tensor shape: expected non-negative extents, got [",
                s.batch, ", ", s.horizon, ", ", s.dim, "]");
    return tensor{matrix::Zero(s.batch * s.horizon, s.dim), s};
  }
  static view view_of(tensor& t) { return map(t.data.data(), t.shape); }
  static const_view view_of(const tensor& t) { return map(t.data.data(), t.shape); }
  static view map(Scalar* p, shape3 s) { return view{Eigen::Map<matrix>(p, s.batch * s.horizon, s.dim), s}; }
  static const_view map(const Scalar* p, shape3 s) {
    return const_view(Eigen::Map<const matrix>(p, s.batch * s.horizon, s.dim), s);
  }
  /// A view of any row-major Eigen matrix holding one [T, D] chunk (batch 1), no copy.
  template <class Derived>
  static view map_chunk(Eigen::PlainObjectBase<Derived>& m) {
    static_assert(Derived::IsRowMajor || Derived::ColsAtCompileTime == 1, "map_chunk needs row-major storage");
    return map(m.data(), shape3{1, m.rows(), m.cols()});
  }
  template <class Derived>
  static const_view map_chunk(const Eigen::PlainObjectBase<Derived>& m) {
    static_assert(Derived::IsRowMajor || Derived::ColsAtCompileTime == 1, "map_chunk needs row-major storage");
    return map(m.data(), shape3{1, m.rows(), m.cols()});
  }

  static shape3 shape(const const_view& v) { return v.shape; }
  static Scalar& at(const view& v, index_t b, index_t t, index_t d) { return v.data(b * v.shape.horizon + t, d); }
  static Scalar at(const const_view& v, index_t b, index_t t, index_t d) { return v.data(b * v.shape.horizon + t, d); }
  static view sample(const view& v, index_t b) {
    return map(v.data.data() + b * v.shape.horizon * v.shape.dim, shape3{1, v.shape.horizon, v.shape.dim});
  }
  static const_view sample(const const_view& v, index_t b) {
    return map(v.data.data() + b * v.shape.horizon * v.shape.dim, shape3{1, v.shape.horizon, v.shape.dim});
  }

  static void fill(view out, Scalar a) { out.data.setConstant(a); }
  static void copy(view out, const const_view& x) { out.data = x.data; }
  static void axpby(view out, Scalar a, const const_view& x, Scalar b, const const_view& y) {
    out.data.noalias() = a * x.data + b * y.data;
  }
  static void axpy(view out, Scalar a, const const_view& x) { out.data.noalias() += a * x.data; }
  static void multiply(view out, const const_view& m) { out.data.array() *= m.data.array(); }
  static Scalar squared_distance(const const_view& x, const const_view& y) { return (x.data - y.data).squaredNorm(); }
  static Scalar masked_squared_distance(const const_view& x, const const_view& y, const const_view& m) {
    return (m.data.array() * (x.data - y.data).array().square()).sum();
  }
  static Scalar sum(const const_view& x) { return x.data.sum(); }
  static bool all_finite(const const_view& x) {
    for (index_t i = 0; i < x.data.size(); ++i)
      if (!is_finite(x.data.data()[i])) return false;
    return true;
  }
};

static_assert(TensorBackend<eigen_backend<double>>);
static_assert(TensorBackend<eigen_backend<float>>);

}  // namespace wbwam
