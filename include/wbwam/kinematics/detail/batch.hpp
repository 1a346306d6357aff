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
    for (int jb = 0; jb < NQ; jb += int(C)) {
      // Direct columns: the last block overlaps the previous one instead of reading past row NQ.
      const int j0 = direct_columns<QDerived> && NQ >= int(C) ? std::min(jb, NQ - int(C)) : jb;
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

/// Frames of Set that are not their body's frame (root frames, offset frames) are composed into
/// local[k]; the others are read straight from the kernel's body columns T.
template <class Set, class Ops, class Spec, class Col, std::size_t... K>
[[gnu::always_inline]] inline void offset_frames(const ctransform<Col>* T, ctransform<Col>* local, std::index_sequence<K...>) {
  (
      [&] {
        constexpr int F = Set::ids[K];
        constexpr frame_spec fs = Spec::frames[std::size_t(F)];
        if constexpr (fs.body < 0) const_placement<Ops, Spec, F, true>(local[K]);
        else if constexpr (!fs.identity) compose_const_columns<Ops, Spec, F, true, is_identity_rotation(fs.R)>(T[fs.body], local[K]);
      }(),
      ...);
}

/// Output row M (frame M / 12; p, then R column-major) as a packet, resolved at compile time.
template <class Set, class Spec, int M, class Col>
[[gnu::always_inline]] inline const auto& row_packet(const ctransform<Col>* T, const ctransform<Col>* local) {
  constexpr std::size_t K = std::size_t(M / 12);
  constexpr int e = M % 12;
  constexpr frame_spec fs = Spec::frames[std::size_t(Set::ids[K])];
  constexpr int c = e < 3 ? 3 : (e - 3) / 3;
  constexpr int comp = e < 3 ? e : (e - 3) % 3;
  const ctransform<Col>* X = &local[K];
  if constexpr (fs.body >= 0 && fs.identity) X = &T[fs.body];
  if constexpr (comp == 0) return X->c[c].x;
  else if constexpr (comp == 1) return X->c[c].y;
  else return X->c[c].z;
}

/// Rows M0 .. M0 + Count − 1 of chunk h: one C × C transpose, then one Count-wide store per configuration.
template <class Set, class Spec, int M0, int Count, std::size_t W, class Col, class OutDerived, std::size_t... R>
[[gnu::always_inline]] inline void scatter_block(const ctransform<Col>* T, const ctransform<Col>* local, std::size_t h,
                                                 OutDerived& o, Eigen::Index b0, Eigen::Index n, std::index_sequence<R...>) {
  constexpr std::size_t C = simd<W>::chunk;
  using V = f64v<C>;
  V rows[C] = {(int(R) < Count ? row_packet<Set, Spec, M0 + (int(R) < Count ? int(R) : 0)>(T, local).v[h] : V{})...};
  transpose_block<C>(rows);
  for (std::size_t i = 0; i < C; ++i) {
    if (Eigen::Index(h * C + i) >= n) break;
    const Eigen::Index b = b0 + Eigen::Index(h * C + i);
    if constexpr (direct_columns<OutDerived>) {
      __builtin_memcpy(o.data() + b * o.outerStride() + M0, static_cast<const void*>(&rows[i]), std::size_t(Count) * sizeof(double));
    } else {
      for (int r = 0; r < Count; ++r) o(M0 + r, b) = rows[i][r];
    }
  }
}

template <class Set, class Spec, std::size_t W, class Col, class OutDerived, std::size_t... B>
[[gnu::always_inline]] inline void scatter_blocks(const ctransform<Col>* T, const ctransform<Col>* local, std::size_t h, OutDerived& o,
                                                  Eigen::Index b0, Eigen::Index n, std::index_sequence<B...>) {
  constexpr int C = int(simd<W>::chunk);
  constexpr int rows_total = 12 * int(Set::size);
  (scatter_block<Set, Spec, int(B) * C, std::min(C, rows_total - int(B) * C), W>(T, local, h, o, b0, n,
                                                                                 std::make_index_sequence<std::size_t(C)>{}),
   ...);
}

/// out(12k + i, b0 + l) = p_i and out(12k + 3 + 3c + r, b0 + l) = R(r, c) of frame Set::ids[k], lane l < n.
template <class Set, std::size_t W, class Model, class Col, class OutDerived>
[[gnu::always_inline]] inline void scatter_lanes(const ctransform<Col>* T, OutDerived& o, Eigen::Index b0, Eigen::Index n) {
  using Spec = typename Model::spec;
  constexpr std::size_t C = simd<W>::chunk;
  constexpr std::size_t rows_total = 12 * Set::size;
  ctransform<Col> local[Set::size];
  offset_frames<Set, column_ops<simd<W>>, Spec>(T, local, std::make_index_sequence<Set::size>{});
  for (std::size_t h = 0; h < simd<W>::chunks; ++h) {
    if (Eigen::Index(h * C) >= n) break;
    scatter_blocks<Set, Spec, W>(T, local, h, o, b0, n, std::make_index_sequence<(rows_total + C - 1) / C>{});
  }
}

}  // namespace wbwam::detail
