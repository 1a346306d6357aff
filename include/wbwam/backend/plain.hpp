// SPDX-License-Identifier: BSD-3-Clause
// A plain, deliberately naive model of TensorBackend: std::vector storage and index loops.
// It exists so the tests can run every algorithm on a second backend and cross-check the Eigen
// one (and to prove the concept is not secretly Eigen-shaped).
#pragma once

#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"

namespace wbwam {

template <class Scalar>
struct plain_backend {
  using scalar = Scalar;
  struct tensor {
    std::vector<Scalar> values;
    shape3 shape;
  };
  struct view {
    Scalar* data;
    shape3 shape;
  };
  struct const_view {
    const Scalar* data;
    shape3 shape;
    const_view(const Scalar* d, shape3 s) : data(d), shape(s) {}
    const_view(const view& v) : data(v.data), shape(v.shape) {}  // NOLINT: mutable converts to read-only
  };

  static tensor make(shape3 s) {
    WBWAM_CHECK(s.batch >= 0 && s.horizon >= 0 && s.dim >= 0, "tensor shape: expected non-negative extents, got [",
                s.batch, ", ", s.horizon, ", ", s.dim, "]");
    return tensor{std::vector<Scalar>(static_cast<std::size_t>(s.size()), Scalar(0)), s};
  }
  static view view_of(tensor& t) { return view{t.values.data(), t.shape}; }
  static const_view view_of(const tensor& t) { return const_view(t.values.data(), t.shape); }
  static view map(Scalar* p, shape3 s) { return view{p, s}; }
  static const_view map(const Scalar* p, shape3 s) { return const_view(p, s); }

  static shape3 shape(const const_view& v) { return v.shape; }
  static Scalar& at(const view& v, index_t b, index_t t, index_t d) {
    return v.data[(b * v.shape.horizon + t) * v.shape.dim + d];
  }
  static Scalar at(const const_view& v, index_t b, index_t t, index_t d) {
    return v.data[(b * v.shape.horizon + t) * v.shape.dim + d];
  }
  static view sample(const view& v, index_t b) {
    return view{v.data + b * v.shape.horizon * v.shape.dim, shape3{1, v.shape.horizon, v.shape.dim}};
  }
  static const_view sample(const const_view& v, index_t b) {
    return const_view(v.data + b * v.shape.horizon * v.shape.dim, shape3{1, v.shape.horizon, v.shape.dim});
  }

  static void fill(view out, Scalar a) {
    for (index_t i = 0; i < out.shape.size(); ++i) out.data[i] = a;
  }
  static void copy(view out, const const_view& x) {
    for (index_t i = 0; i < out.shape.size(); ++i) out.data[i] = x.data[i];
  }
  static void axpby(view out, Scalar a, const const_view& x, Scalar b, const const_view& y) {
    for (index_t i = 0; i < out.shape.size(); ++i) out.data[i] = a * x.data[i] + b * y.data[i];
  }
  static void axpy(view out, Scalar a, const const_view& x) {
    for (index_t i = 0; i < out.shape.size(); ++i) out.data[i] += a * x.data[i];
  }
  static void multiply(view out, const const_view& m) {
    for (index_t i = 0; i < out.shape.size(); ++i) out.data[i] *= m.data[i];
  }
  static Scalar squared_distance(const const_view& x, const const_view& y) {
    Scalar s(0);
    for (index_t i = 0; i < x.shape.size(); ++i) s += (x.data[i] - y.data[i]) * (x.data[i] - y.data[i]);
    return s;
  }
  static Scalar masked_squared_distance(const const_view& x, const const_view& y, const const_view& m) {
    Scalar s(0);
    for (index_t i = 0; i < x.shape.size(); ++i) s += m.data[i] * (x.data[i] - y.data[i]) * (x.data[i] - y.data[i]);
    return s;
  }
  static Scalar sum(const const_view& x) {
    Scalar s(0);
    for (index_t i = 0; i < x.shape.size(); ++i) s += x.data[i];
    return s;
  }
  static bool all_finite(const const_view& x) {
    for (index_t i = 0; i < x.shape.size(); ++i)
      if (!is_finite(x.data[i])) return false;
    return true;
  }
};

static_assert(TensorBackend<plain_backend<double>>);

}  // namespace wbwam
