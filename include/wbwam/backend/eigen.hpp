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

  /// Mutable view: shallow-const like std::span (a const view still writes the elements).
  struct view {
    Scalar* data;  // batch-major, row-major, contiguous
    shape3 shape;
    /// The [B·T, D] Eigen map of the whole tensor.
    Eigen::Map<matrix> as_matrix() const { return Eigen::Map<matrix>(data, shape.batch * shape.horizon, shape.dim); }
  };
  struct const_view {
    const Scalar* data;
    shape3 shape;
    const_view(const Scalar* d, shape3 s) : data(d), shape(s) {}
    const_view(const view& v) : data(v.data), shape(v.shape) {}  // NOLINT: mutable converts to read-only
    Eigen::Map<const matrix> as_matrix() const {
      return Eigen::Map<const matrix>(data, shape.batch * shape.horizon, shape.dim);
    }
  };

  static tensor make(shape3 s) {
    WBWAM_CHECK(s.batch >= 0 && s.horizon >= 0 && s.dim >= 0, "tensor shape: expected non-negative extents, got [",
                s.batch, ", ", s.horizon, ", ", s.dim, "]");
    return tensor{matrix::Zero(s.batch * s.horizon, s.dim), s};
  }
  static view view_of(tensor& t) { return map(t.data.data(), t.shape); }
  static const_view view_of(const tensor& t) { return map(t.data.data(), t.shape); }
  static view map(Scalar* p, shape3 s) { return view{p, s}; }
  static const_view map(const Scalar* p, shape3 s) { return const_view(p, s); }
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
  static Scalar& at(const view& v, index_t b, index_t t, index_t d) {
    return v.data[(b * v.shape.horizon + t) * v.shape.dim + d];
  }
  static Scalar at(const const_view& v, index_t b, index_t t, index_t d) {
    return v.data[(b * v.shape.horizon + t) * v.shape.dim + d];
  }
  static view sample(const view& v, index_t b) {
    return map(v.data + b * v.shape.horizon * v.shape.dim, shape3{1, v.shape.horizon, v.shape.dim});
  }
  static const_view sample(const const_view& v, index_t b) {
    return map(v.data + b * v.shape.horizon * v.shape.dim, shape3{1, v.shape.horizon, v.shape.dim});
  }

  static void fill(const view& out, Scalar a) { out.as_matrix().setConstant(a); }
  static void copy(const view& out, const const_view& x) { out.as_matrix() = x.as_matrix(); }
  static void axpby(const view& out, Scalar a, const const_view& x, Scalar b, const const_view& y) {
    out.as_matrix().noalias() = a * x.as_matrix() + b * y.as_matrix();
  }
  static void axpy(const view& out, Scalar a, const const_view& x) { out.as_matrix().noalias() += a * x.as_matrix(); }
  static void multiply(const view& out, const const_view& m) { out.as_matrix().array() *= m.as_matrix().array(); }
  static Scalar squared_distance(const const_view& x, const const_view& y) {
    return (x.as_matrix() - y.as_matrix()).squaredNorm();
  }
  static Scalar masked_squared_distance(const const_view& x, const const_view& y, const const_view& m) {
    return (m.as_matrix().array() * (x.as_matrix() - y.as_matrix()).array().square()).sum();
  }
  static Scalar sum(const const_view& x) { return x.as_matrix().sum(); }
  static bool all_finite(const const_view& x) {
    for (index_t i = 0; i < x.shape.size(); ++i)
      if (!is_finite(x.data[i])) return false;
    return true;
  }
};

static_assert(TensorBackend<eigen_backend<double>>);
static_assert(TensorBackend<eigen_backend<float>>);

}  // namespace wbwam
