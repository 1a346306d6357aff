// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/batch.hpp: moving configurations into simd lanes and poses out of
// them with in-register block transposes (C × C, C = the packet's hardware vector width), so the
// batch path never round-trips single doubles through memory.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "wbwam/kinematics/detail/fk_kernel.hpp"
#include "wbwam/kinematics/simd.hpp"

namespace wbwam::detail {

/// Q is a plain column-major matrix with unit inner stride (direct column access).
template <class Derived>
inline constexpr bool direct_columns = requires(const Derived& d) {
  d.data();
  d.outerStride();
} && Derived::InnerStrideAtCompileTime == 1 && !(int(Derived::Flags) & int(Eigen::RowMajorBit));

/// q(j) lane i = Q(j, b0 + min(i, n − 1)) for the W lanes; returns false when some entry is not
/// finite or exceeds 1e5 in magnitude.
template <std::size_t W, int NQ, class QDerived>
[[gnu::always_inline]] inline bool gather_lanes(const Eigen::MatrixBase<QDerived>& Q, Eigen::Index b0, Eigen::Index n,
                                                Eigen::Matrix<simd<W>, NQ, 1>& q) {
  constexpr std::size_t C = simd<W>::chunk;
  using V = f64v<C>;
  using I = i64v<C>;
  I small = I{} - std::int64_t(1);
  for (std::size_t h = 0; h < simd<W>::chunks; ++h) {
    for (int j0 = 0; j0 < NQ; j0 += int(C)) {
      V rows[C];
      for (std::size_t i = 0; i < C; ++i) {
        const Eigen::Index b = b0 + std::min<Eigen::Index>(Eigen::Index(h * C + i), n - 1);
        if constexpr (direct_columns<QDerived>) {
          const double* col = Q.derived().data() + b * Q.derived().outerStride();
          if (j0 + int(C) <= NQ) {
            __builtin_memcpy(static_cast<void*>(&rows[i]), col + j0, sizeof(V));
            continue;
          }
        }
        double tmp[C];
        for (std::size_t r = 0; r < C; ++r) tmp[r] = j0 + int(r) < NQ ? Q.coeff(j0 + Eigen::Index(r), b) : 0.0;
        __builtin_memcpy(static_cast<void*>(&rows[i]), tmp, sizeof(V));
      }
      transpose_block<C>(rows);
      for (std::size_t r = 0; r < C && j0 + int(r) < NQ; ++r) {
        q(j0 + int(r)).v[h] = rows[r];
        const V a = std::bit_cast<V>(std::bit_cast<I>(rows[r]) & std::int64_t(0x7fffffffffffffff));
        small &= (I)(a <= 1e5);  // false for NaN and ±inf
      }
    }
  }
  bool all = true;
  for (std::size_t i = 0; i < C; ++i) all &= small[i] != 0;
  return all;
}

/// Rows m0 .. m0 + Count − 1 of chunk h: one C × C transpose, then one Count-wide store per configuration.
template <int Count, std::size_t W, class OutDerived>
[[gnu::always_inline]] inline void scatter_block(const simd<W>* const* src, int m0, std::size_t h, OutDerived& o,
                                                 Eigen::Index b0, Eigen::Index n) {
  constexpr std::size_t C = simd<W>::chunk;
  using V = f64v<C>;
  V rows[C];
  for (std::size_t r = 0; r < C; ++r) rows[r] = int(r) < Count ? src[m0 + int(r)]->v[h] : V{};
  transpose_block<C>(rows);
  for (std::size_t i = 0; i < C; ++i) {
    if (Eigen::Index(h * C + i) >= n) break;
    const Eigen::Index b = b0 + Eigen::Index(h * C + i);
    if constexpr (direct_columns<OutDerived>) {
      __builtin_memcpy(o.data() + b * o.outerStride() + m0, static_cast<const void*>(&rows[i]), std::size_t(Count) * sizeof(double));
    } else {
      for (int r = 0; r < Count; ++r) o(m0 + r, b) = rows[i][r];
    }
  }
}

/// The 12 packets of each frame of Set, in output row order (p, then R column-major), straight
/// from the kernel's body columns T (frames that are their body's frame: no copy; others are
/// composed into `local`).
template <class Set, class Ops, class Model, class Col>
[[gnu::always_inline]] inline void frame_rows(const ctransform<Col>* T, ctransform<Col>* local, const typename Ops::scalar** src) {
  using Spec = typename Model::spec;
  [&]<std::size_t... K>(std::index_sequence<K...>) {
    (
        [&] {
          constexpr int F = Set::ids[K];
          constexpr frame_spec fs = Spec::frames[std::size_t(F)];
          const ctransform<Col>* X = &local[K];
          if constexpr (fs.body < 0) const_placement<Ops, Spec, F, true>(local[K]);
          else if constexpr (fs.identity) X = &T[fs.body];
          else compose_const_columns<Ops, Spec, F, true, is_identity_rotation(fs.R)>(T[fs.body], local[K]);
          const std::size_t m = 12 * K;
          for (int c = 0; c < 4; ++c) {
            const Col& col = X->c[c == 0 ? 3 : c - 1];
            src[m + 3 * std::size_t(c) + 0] = &col.x;
            src[m + 3 * std::size_t(c) + 1] = &col.y;
            src[m + 3 * std::size_t(c) + 2] = &col.z;
          }
        }(),
        ...);
  }(std::make_index_sequence<Set::size>{});
}

/// out(12k + i, b0 + l) = p_i and out(12k + 3 + 3c + r, b0 + l) = R(r, c) of frame Set::ids[k], lane l < n.
template <class Set, std::size_t W, class Model, class Col, class OutDerived>
[[gnu::always_inline]] inline void scatter_lanes(const ctransform<Col>* T, OutDerived& o, Eigen::Index b0, Eigen::Index n) {
  constexpr std::size_t C = simd<W>::chunk;
  constexpr int rows_total = 12 * int(Set::size);
  constexpr int full = rows_total / int(C) * int(C);
  ctransform<Col> local[Set::size];
  const simd<W>* src[rows_total];
  frame_rows<Set, column_ops<simd<W>>, Model>(T, local, src);
  for (std::size_t h = 0; h < simd<W>::chunks; ++h) {
    if (Eigen::Index(h * C) >= n) break;
    for (int m0 = 0; m0 < full; m0 += int(C)) scatter_block<int(C)>(src, m0, h, o, b0, n);
    if constexpr (full < rows_total) scatter_block<rows_total - full>(src, full, h, o, b0, n);
  }
}

}  // namespace wbwam::detail
