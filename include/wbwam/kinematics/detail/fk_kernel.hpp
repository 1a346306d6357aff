// SPDX-License-Identifier: BSD-3-Clause
// The forward-kinematics kernel of generated (compile-time) models. Every body step is unrolled
// and specialized on the facts of the spec: parent, axis kind, the constant placement (zero and ±1
// weights cost nothing, an identity rotation is skipped). Rotations are held as three columns, so
// a revolute step touches only the two columns its axis mixes: c_i' = c·c_i + s·c_k,
// c_k' = c·c_k − s·c_i. The bodies live in a local array; data receives each evaluated body and
// each requested frame once, at the end.
//
// One template for every Scalar; only the column type differs: three Scalars in general (AD,
// strict scalars, simd<W> packets vectorized across configurations), and for double one simd<4>
// packet (x, y, z, 0) per column, so a column update is one vector multiply-add. For double the
// joint sin/cos run native-width packets across joints (8 joints per call with AVX-512).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <utility>

#include "wbwam/kinematics/detail/spatial.hpp"
#include "wbwam/kinematics/simd.hpp"

namespace wbwam::detail {

/// The frame selection "every frame" (all bodies evaluated).
template <class Spec>
struct every_frame {
  static constexpr std::size_t size = Spec::frames.size();
  static constexpr std::array<int, size> ids = [] {
    std::array<int, size> f{};
    for (std::size_t k = 0; k < size; ++k) f[k] = int(k);
    return f;
  }();
  static constexpr std::array<bool, Spec::joints.size()> bodies = [] {
    std::array<bool, Spec::joints.size()> b{};
    b.fill(true);
    return b;
  }();
};

template <class Scalar>
struct col3 {
  Scalar x, y, z;
};

/// a·b + c for a Scalar (fused on simd packets).
template <class S>
[[gnu::always_inline]] inline S madd(const S& a, const S& b, const S& c) {
  return a * b + c;
}
template <std::size_t W>
[[gnu::always_inline]] inline simd<W> madd(const simd<W>& a, const simd<W>& b, const simd<W>& c) {
  return fma(a, b, c);
}

/// Column arithmetic of the kernel: three Scalars.
template <class Scalar>
struct column_ops {
  using scalar = Scalar;
  using col = col3<Scalar>;
  [[gnu::always_inline]] static col add(const col& a, const col& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  [[gnu::always_inline]] static col sub(const col& a, const col& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  [[gnu::always_inline]] static col neg(const col& a) { return {Scalar(-a.x), Scalar(-a.y), Scalar(-a.z)}; }
  [[gnu::always_inline]] static col mul(const col& a, const Scalar& s) { return {a.x * s, a.y * s, a.z * s}; }
  /// a·s + b
  [[gnu::always_inline]] static col mul_add(const col& a, const Scalar& s, const col& b) {
    return {madd(a.x, s, b.x), madd(a.y, s, b.y), madd(a.z, s, b.z)};
  }
  [[gnu::always_inline]] static Scalar constant(double w) { return Scalar(w); }
  [[gnu::always_inline]] static col constant(double x, double y, double z) { return {Scalar(x), Scalar(y), Scalar(z)}; }
  [[gnu::always_inline]] static void store(const col (&c)[4], transform<Scalar>& X) {
    for (int k = 0; k < 3; ++k) {
      X.R(0, k) = c[k].x;
      X.R(1, k) = c[k].y;
      X.R(2, k) = c[k].z;
    }
    X.p(0) = c[3].x;
    X.p(1) = c[3].y;
    X.p(2) = c[3].z;
  }
};

/// double: one simd<4> (x, y, z, 0) per column.
template <>
struct column_ops<double> {
  using scalar = double;
  using col = simd<4>;
  [[gnu::always_inline]] static col add(const col& a, const col& b) { return a + b; }
  [[gnu::always_inline]] static col sub(const col& a, const col& b) { return a - b; }
  [[gnu::always_inline]] static col neg(const col& a) { return -a; }
  [[gnu::always_inline]] static col mul(const col& a, double s) { return a * col(s); }
  [[gnu::always_inline]] static col mul_add(const col& a, double s, const col& b) { return fma(a, col(s), b); }
  [[gnu::always_inline]] static double constant(double w) { return w; }
  [[gnu::always_inline]] static col constant(double x, double y, double z) {
    const double v[4] = {x, y, z, 0.0};
    return col::load(v);
  }
  /// Overlapping stores: column k's fourth lane lands on the next column's first entry, which the
  /// next store overwrites; the last column and p write three lanes.
  [[gnu::always_inline]] static void store(const col (&c)[4], transform<double>& X) {
    double* R = X.R.data();
    __builtin_memcpy(R, static_cast<const void*>(c[0].v), 4 * sizeof(double));
    __builtin_memcpy(R + 3, static_cast<const void*>(c[1].v), 4 * sizeof(double));
    __builtin_memcpy(R + 6, static_cast<const void*>(c[2].v), 3 * sizeof(double));
    __builtin_memcpy(X.p.data(), static_cast<const void*>(c[3].v), 3 * sizeof(double));
  }
};

/// A transform in column form: c[0..2] = the columns of R, c[3] = p.
template <class Col>
struct ctransform {
  Col c[4];
};

/// Compile-time weights of a generated placement: p, or column C of R (row-major in the spec).
template <class Spec, int J, bool Frame>
struct placement_p {
  static constexpr std::array<double, 3> value = Frame ? Spec::frames[std::size_t(J)].p : Spec::joints[std::size_t(J)].p;
};
template <class Spec, int J, bool Frame, int C>
struct placement_R_column {
  static constexpr std::array<double, 9> R = Frame ? Spec::frames[std::size_t(J)].R : Spec::joints[std::size_t(J)].R;
  static constexpr std::array<double, 3> value{R[std::size_t(C)], R[std::size_t(3 + C)], R[std::size_t(6 + C)]};
};

/// acc + Σ_{k ≥ K} a[k]·w_k for constexpr weights W::value; zero weights cost nothing, ±1 no multiply.
/// Started = false: there is no acc yet (an all-zero combination is the zero column).
template <class Ops, class W, int K, bool Started, class Col>
[[gnu::always_inline]] inline Col const_comb(const Col (&a)[4], const Col& acc) {
  if constexpr (K == 3) {
    if constexpr (Started) return acc;
    else return Ops::constant(0.0, 0.0, 0.0);
  } else {
    constexpr double w = W::value[std::size_t(K)];
    if constexpr (w == 0) {
      return const_comb<Ops, W, K + 1, Started>(a, acc);
    } else if constexpr (!Started) {
      if constexpr (w == 1) return const_comb<Ops, W, K + 1, true>(a, a[K]);
      else if constexpr (w == -1) return const_comb<Ops, W, K + 1, true>(a, Ops::neg(a[K]));
      else return const_comb<Ops, W, K + 1, true>(a, Ops::mul(a[K], Ops::constant(w)));
    } else {
      if constexpr (w == 1) return const_comb<Ops, W, K + 1, true>(a, Ops::add(acc, a[K]));
      else if constexpr (w == -1) return const_comb<Ops, W, K + 1, true>(a, Ops::sub(acc, a[K]));
      else return const_comb<Ops, W, K + 1, true>(a, Ops::mul_add(a[K], Ops::constant(w), acc));
    }
  }
}

/// out = X · X_const for the constexpr placement of joint J (Frame = false) or frame J.
template <class Ops, class Spec, int J, bool Frame, bool RIdentity, class Col>
[[gnu::always_inline]] inline void compose_const_columns(const ctransform<Col>& X, ctransform<Col>& out) {
  out.c[3] = const_comb<Ops, placement_p<Spec, J, Frame>, 0, true>(X.c, X.c[3]);
  if constexpr (RIdentity) {
    out.c[0] = X.c[0];
    out.c[1] = X.c[1];
    out.c[2] = X.c[2];
  } else {
    out.c[0] = const_comb<Ops, placement_R_column<Spec, J, Frame, 0>, 0, false>(X.c, X.c[0]);
    out.c[1] = const_comb<Ops, placement_R_column<Spec, J, Frame, 1>, 0, false>(X.c, X.c[0]);
    out.c[2] = const_comb<Ops, placement_R_column<Spec, J, Frame, 2>, 0, false>(X.c, X.c[0]);
  }
}

/// The constexpr placement itself (a body on the root link, a frame on the root).
template <class Ops, class Spec, int J, bool Frame, class Col>
[[gnu::always_inline]] inline void const_placement(ctransform<Col>& out) {
  constexpr std::array<double, 9> R = placement_R_column<Spec, J, Frame, 0>::R;
  constexpr std::array<double, 3> p = placement_p<Spec, J, Frame>::value;
  for (int k = 0; k < 3; ++k) out.c[k] = Ops::constant(R[std::size_t(k)], R[std::size_t(3 + k)], R[std::size_t(6 + k)]);
  out.c[3] = Ops::constant(p[0], p[1], p[2]);
}

/// R ← R · Rot(K, θ) on the columns, given s = sin θ and c = cos θ (Rodrigues for general axes).
template <axis_kind K, class Ops, class Col, class Scalar>
[[gnu::always_inline]] inline void rotate_columns(Col (&R)[4], const vector3<Scalar>& axis, const Scalar& s_in, const Scalar& c) {
  if constexpr (K == axis_kind::general) {
    const matrix3<Scalar> Rj = rodrigues_sc(axis, s_in, c);
    const Col in[3] = {R[0], R[1], R[2]};
    for (int m = 0; m < 3; ++m)
      R[m] = Ops::mul_add(in[0], Rj(0, m), Ops::mul_add(in[1], Rj(1, m), Ops::mul(in[2], Rj(2, m))));
  } else {
    constexpr bool negative = K == axis_kind::neg_x || K == axis_kind::neg_y || K == axis_kind::neg_z;
    // Rot_x: col1' = c col1 + s col2, col2' = c col2 − s col1 (and cyclically for y, z).
    constexpr int i = (K == axis_kind::x || K == axis_kind::neg_x) ? 1 : (K == axis_kind::y || K == axis_kind::neg_y) ? 2 : 0;
    constexpr int k = (K == axis_kind::x || K == axis_kind::neg_x) ? 2 : (K == axis_kind::y || K == axis_kind::neg_y) ? 0 : 1;
    const Scalar s = negative ? Scalar(-s_in) : s_in;
    const Scalar minus_s = negative ? s_in : Scalar(-s_in);
    const Col a = R[i], b = R[k];
    R[i] = Ops::mul_add(a, c, Ops::mul(b, s));
    R[k] = Ops::mul_add(b, c, Ops::mul(a, minus_s));
  }
}

/// Joint count rounded up to whole sin/cos packets (double) or the joint count (other Scalars).
template <class Model>
inline constexpr std::size_t sin_cos_slots = std::is_same_v<typename Model::scalar_type, double>
                                                 ? (std::size_t(Model::compile_time_nq) + native_lanes - 1) / native_lanes * native_lanes
                                                 : std::size_t(Model::compile_time_nq);

/// sin and cos of every joint angle up front, independent of the chains (so they overlap with
/// them). For double: native-width polynomial packets across joints, and the |q| <= 1e5 check of
/// the kernel (a non-finite q throws through check_configuration_values; a large finite one uses libm).
template <class Model, class ConfigVector, class Scalar, std::size_t N>
[[gnu::always_inline]] inline void joint_sin_cos(const Model& model, const ConfigVector& q, std::array<Scalar, N>& s,
                                                 std::array<Scalar, N>& c) {
  constexpr std::size_t n = std::size_t(Model::compile_time_nq);
  if constexpr (std::is_same_v<Scalar, double>) {
    constexpr std::size_t L = native_lanes;
    using V = f64v<L>;
    using I = i64v<L>;
    alignas(8 * L) double qb[N];
    for (std::size_t j = 0; j < n; ++j) qb[j] = q.coeff(Eigen::Index(j));
    for (std::size_t j = n; j < N; ++j) qb[j] = 0.0;
    I small = I{} - std::int64_t(1);
    for (std::size_t j0 = 0; j0 < N; j0 += L) {
      V x, sv, cv;
      __builtin_memcpy(static_cast<void*>(&x), qb + j0, sizeof(V));
      const V ax = std::bit_cast<V>(std::bit_cast<I>(x) & std::int64_t(0x7fffffffffffffff));
      small &= (I)(ax <= 1e5);  // false for NaN and ±inf
      sin_cos_kernel<V, I>(x, sv, cv);
      __builtin_memcpy(s.data() + j0, static_cast<const void*>(&sv), sizeof(V));
      __builtin_memcpy(c.data() + j0, static_cast<const void*>(&cv), sizeof(V));
    }
    bool all_small = true;
    for (std::size_t i = 0; i < L; ++i) all_small &= small[i] != 0;
    if (all_small) [[likely]] return;
    check_configuration_values(model, q);
    for (std::size_t j = 0; j < n; ++j) {
      s[j] = std::sin(qb[j]);
      c[j] = std::cos(qb[j]);
    }
  } else {
    for (std::size_t j = 0; j < n; ++j) sin_cos(q.coeff(Eigen::Index(j)), s[j], c[j]);
  }
}

/// Body J: T[J] = T[parent] · X_parent_joint · Rot(a_J, q_J); everything but q is a compile-time fact.
template <int J, bool Needed, class Ops, class Model, class Col, class Scalar, std::size_t N>
[[gnu::always_inline]] inline void body_columns(const Model& model, ctransform<Col>* T, const std::array<Scalar, N>& s,
                                                const std::array<Scalar, N>& c) {
  if constexpr (Needed) {
    using Spec = typename Model::spec;
    constexpr joint_spec js = Spec::joints[std::size_t(J)];
    if constexpr (js.parent < 0) const_placement<Ops, Spec, J, false>(T[J]);
    else compose_const_columns<Ops, Spec, J, false, js.R_identity>(T[js.parent], T[J]);
    rotate_columns<js.axis, Ops>(T[J].c, model.joint_axis(J), s[std::size_t(J)], c[std::size_t(J)]);
  }
}

template <int F, class Ops, class Model, class Data, class Col>
[[gnu::always_inline]] inline void frame_columns(const Model& model, Data& data, const ctransform<Col>* T) {
  using Spec = typename Model::spec;
  constexpr frame_spec fs = Spec::frames[std::size_t(F)];
  auto& X = data.X_root_frame[std::size_t(F)];
  if constexpr (fs.body < 0) {
    X = model.frame_placement(F);
  } else if constexpr (fs.identity) {
    Ops::store(T[fs.body].c, X);
  } else {
    ctransform<Col> out;
    compose_const_columns<Ops, Spec, F, true, is_identity_rotation(fs.R)>(T[fs.body], out);
    Ops::store(out.c, X);
  }
}

template <class Sel, class Ops, class Model, class Col, class Scalar, std::size_t N, std::size_t... I>
[[gnu::always_inline]] inline void bodies_unrolled(const Model& model, ctransform<Col>* T, const std::array<Scalar, N>& s,
                                                   const std::array<Scalar, N>& c, std::index_sequence<I...>) {
  (body_columns<Model::compile_time_eval_order[I], Sel::bodies[std::size_t(Model::compile_time_eval_order[I])], Ops>(model, T, s, c),
   ...);
}

/// Evaluates the bodies of Sel::bodies into T (local); nothing is written to data yet.
template <class Sel, class Ops, class Model, class ConfigVector, class Col>
[[gnu::always_inline]] inline void static_bodies(const Model& model, const ConfigVector& q, ctransform<Col>* T) {
  using Scalar = typename Model::scalar_type;
  std::array<Scalar, sin_cos_slots<Model>> s, c;
  joint_sin_cos(model, q, s, c);
  bodies_unrolled<Sel, Ops>(model, T, s, c, std::make_index_sequence<std::size_t(Model::compile_time_nq)>{});
}

template <class Sel, bool WriteBodies, class Ops, class Model, class Data, class Col, std::size_t... I, std::size_t... K>
[[gnu::always_inline]] inline void store_unrolled(const Model& model, Data& data, const ctransform<Col>* T,
                                                  std::index_sequence<I...>, std::index_sequence<K...>) {
  if constexpr (WriteBodies) ((Sel::bodies[I] ? Ops::store(T[I].c, data.X_root_body[I]) : void()), ...);
  (frame_columns<Sel::ids[K], Ops>(model, data, T), ...);
}

/// FK of a compile-time selection Sel (bodies, ids): the evaluated bodies (unless WriteBodies is
/// false) and the listed frames are written to data.
template <class Sel, bool WriteBodies = true, class Model, class Data, class ConfigVector>
inline void static_fk(const Model& model, Data& data, const ConfigVector& q) {
  using Ops = column_ops<typename Model::scalar_type>;
  using Col = typename Ops::col;
  ctransform<Col> T[std::size_t(Model::compile_time_nq)];
  static_bodies<Sel, Ops>(model, q, T);
  store_unrolled<Sel, WriteBodies, Ops>(model, data, T, std::make_index_sequence<std::size_t(Model::compile_time_nq)>{},
                           std::make_index_sequence<Sel::size>{});
}

/// Every body evaluated; only those with needed[j] written to data (run-time frame selections).
template <class Model, class Data, class ConfigVector, class Needed>
inline void static_fk_bodies(const Model& model, Data& data, const ConfigVector& q, const Needed& needed) {
  using Ops = column_ops<typename Model::scalar_type>;
  using Col = typename Ops::col;
  ctransform<Col> T[std::size_t(Model::compile_time_nq)];
  static_bodies<every_frame<typename Model::spec>, Ops>(model, q, T);
  for (std::size_t j = 0; j < std::size_t(Model::compile_time_nq); ++j)
    if (needed[j]) Ops::store(T[j].c, data.X_root_body[j]);
}

}  // namespace wbwam::detail
