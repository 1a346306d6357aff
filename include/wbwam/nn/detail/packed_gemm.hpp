// SPDX-License-Identifier: BSD-3-Clause
// y = x Wᵀ + b with W packed once, for inference loops that apply the same weights many times
// (the cached action steps of a denoising chunk: a few dozen tokens, widths of a few hundred).
//
// Layout: W [out, in] is cut into panels of P = 2·L output columns (L = the target's float or
// double lanes: AVX-512 16/8, AVX 8/4, SSE2 4/2); panel j holds W[jP .. jP+P−1, k] for k = 0..in−1
// as `in` contiguous rows of P values, zero-padded past `out`. The micro-kernel keeps an R × P
// block of y in registers (R tokens × two vectors, R = 12 with 32 vector registers, else 6),
// starts it from the bias, and adds x[r, k] · W-row-k for every k: two vector loads and R
// broadcasts feed 2R fused multiply-adds. x is read in place (row-major, no packing); each
// element of y is one sequential sum over k, the same order for every token.
//
// The vector types are the GCC/Clang vector extension, so the code is the same on every target
// and no vector wider than the translation unit's registers is used. Scalar types other than
// float and double take a plain loop over the same layout.
#pragma once

#include <cstddef>
#include <cstring>
#include <type_traits>

#include "wbwam/nn/tensor.hpp"

#if defined(__SSE2__) || defined(_M_X64)
#include <immintrin.h>
#endif

namespace wbwam::nn::detail {

#if defined(__AVX512F__)
inline constexpr int gemm_vector_bytes = 64, gemm_vector_registers = 32;
#elif defined(__AVX__)
inline constexpr int gemm_vector_bytes = 32, gemm_vector_registers = 16;
#else
inline constexpr int gemm_vector_bytes = 16, gemm_vector_registers = 16;
#endif

template <class Scalar>
inline constexpr bool gemm_vectorized = std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>;

/// Lanes of one vector register for Scalar (1 for scalar types the kernel does not vectorize).
template <class Scalar>
inline constexpr index_t gemm_lanes = gemm_vectorized<Scalar> ? gemm_vector_bytes / index_t(sizeof(Scalar)) : 1;

/// A weight W [out, in] (PyTorch layout) in P-column panels, plus a copy of the bias (empty: none).
/// A snapshot: repack after the weights change.
template <class Scalar>
struct packed_weight {
  static constexpr index_t panel_width = 2 * gemm_lanes<Scalar>;  // P
  vector<Scalar> panels;  // ⌈out/P⌉ panels of [in, P]
  row_vector<Scalar> bias;
  index_t out = 0, in = 0;
  bool empty() const { return out == 0; }
  index_t panel_count() const { return (out + panel_width - 1) / panel_width; }
};

/// Pack W [out, in] = scale · w (w row-major with row stride ldw) into `p` (its bias is left as it was).
template <class Scalar>
void pack_rows(const Scalar* w, index_t ldw, index_t out, index_t in, Scalar scale, packed_weight<Scalar>& p) {
  constexpr index_t P = packed_weight<Scalar>::panel_width;
  p.out = out;
  p.in = in;
  ensure_size(p.panels, p.panel_count() * in * P);
  for (index_t j = 0; j < p.panel_count(); ++j) {
    Scalar* d = p.panels.data() + j * in * P;
    for (index_t c = 0; c < P; ++c) {
      const index_t o = j * P + c;
      if (o < out)
        for (index_t k = 0; k < in; ++k) d[k * P + c] = scale * w[o * ldw + k];
      else
        for (index_t k = 0; k < in; ++k) d[k * P + c] = Scalar(0);
    }
  }
}

/// Pack W [out, in] = wtᵀ (wt [in, out] row-major with row stride ldwt) into `p`: each panel row
/// is a contiguous run of wt (its bias is left as it was).
template <class Scalar>
void pack_transposed(const Scalar* wt, index_t ldwt, index_t out, index_t in, packed_weight<Scalar>& p) {
  constexpr index_t P = packed_weight<Scalar>::panel_width;
  p.out = out;
  p.in = in;
  ensure_size(p.panels, p.panel_count() * in * P);
  for (index_t j = 0; j < p.panel_count(); ++j) {
    Scalar* d = p.panels.data() + j * in * P;
    const index_t cols = out - j * P < P ? out - j * P : P;
    for (index_t k = 0; k < in; ++k) {
      const Scalar* src = wt + k * ldwt + j * P;
      for (index_t c = 0; c < cols; ++c) d[k * P + c] = src[c];
      for (index_t c = cols; c < P; ++c) d[k * P + c] = Scalar(0);
    }
  }
}

/// Pack W [out, in] and its bias [1, out] (nullptr: none) into `p`.
template <class Scalar>
void pack_weight(const matrix<Scalar>& w, const matrix<Scalar>* bias, packed_weight<Scalar>& p) {
  if (bias) check_shape(*bias, 1, w.rows(), "packed linear bias");
  pack_rows(w.data(), w.cols(), w.rows(), w.cols(), Scalar(1), p);
  if (bias)
    p.bias = bias->row(0);
  else
    p.bias.resize(0);
}

namespace gemm {

template <class Scalar>
struct vec {
  typedef Scalar type __attribute__((vector_size(gemm_vector_bytes)));
};

template <class V, class Scalar>
[[gnu::always_inline]] inline V load(const Scalar* s) {
  V v;
  std::memcpy(&v, s, sizeof(V));
  return v;
}
template <class V, class Scalar>
[[gnu::always_inline]] inline void store(Scalar* d, const V& v) {
  std::memcpy(d, &v, sizeof(V));
}

/// Every lane = s (a broadcast; `V{} + s` would be an addition the compiler may not drop).
template <class V, class Scalar>
[[gnu::always_inline]] inline V splat(Scalar s) {
  constexpr bool f = std::is_same_v<Scalar, float>;
#if defined(__AVX512F__)
  if constexpr (sizeof(V) == 64) {
    if constexpr (f) return V(_mm512_set1_ps(s));
    else return V(_mm512_set1_pd(s));
  }
#endif
#if defined(__AVX__)
  if constexpr (sizeof(V) == 32) {
    if constexpr (f) return V(_mm256_set1_ps(s));
    else return V(_mm256_set1_pd(s));
  }
#endif
#if defined(__SSE2__) || defined(_M_X64)
  if constexpr (sizeof(V) == 16) {
    if constexpr (f) return V(_mm_set1_ps(s));
    else return V(_mm_set1_pd(s));
  }
#endif
  V v;
  for (std::size_t i = 0; i < sizeof(V) / sizeof(Scalar); ++i) v[i] = s;
  return v;
}

/// a·b + c, fused where the target has FMA (GCC contracts by itself, Clang needs the intrinsic).
template <class V>
[[gnu::always_inline]] inline V fmadd(const V& a, const V& b, const V& c) {
#if defined(__AVX512F__)
  if constexpr (sizeof(V) == 64) {
    if constexpr (std::is_same_v<std::remove_cvref_t<decltype(a[0])>, float>)
      return V(_mm512_fmadd_ps(__m512(a), __m512(b), __m512(c)));
    else
      return V(_mm512_fmadd_pd(__m512d(a), __m512d(b), __m512d(c)));
  }
#endif
#if defined(__FMA__)
  if constexpr (sizeof(V) == 32) {
    if constexpr (std::is_same_v<std::remove_cvref_t<decltype(a[0])>, float>)
      return V(_mm256_fmadd_ps(__m256(a), __m256(b), __m256(c)));
    else
      return V(_mm256_fmadd_pd(__m256d(a), __m256d(b), __m256d(c)));
  }
#endif
  return a * b + c;
}

/// Rows of the register block: 2R accumulators + 2 weight vectors + 1 broadcast fit the registers.
inline constexpr index_t block_rows = gemm_vector_registers >= 32 ? 12 : 6;

// y[r0 .. r0+R−1, c0 .. c0+cols−1] for one panel: the R × P register block (cols ≤ P are stored).
// Accumulate: the block starts from y itself instead of the bias (y += x Wᵀ, the same sequential
// sum over k continued from y's value).
template <index_t R, bool Accumulate, class Scalar>
[[gnu::always_inline]] inline void block(const Scalar* panel,
                                         const Scalar* bias,  // bias + c0, or nullptr
                                         const Scalar* x,
                                         index_t ldx,
                                         index_t in,
                                         Scalar* y,
                                         index_t ldy,
                                         index_t cols) {
  using V = typename vec<Scalar>::type;
  constexpr index_t L = gemm_lanes<Scalar>, P = 2 * L;
  V a0[R], a1[R];
  if constexpr (Accumulate) {
    for (index_t r = 0; r < R; ++r) {
      if (cols == P) {
        a0[r] = load<V>(y + r * ldy);
        a1[r] = load<V>(y + r * ldy + L);
      } else {
        Scalar tmp[P] = {};
        for (index_t c = 0; c < cols; ++c) tmp[c] = y[r * ldy + c];
        a0[r] = load<V>(tmp);
        a1[r] = load<V>(tmp + L);
      }
    }
  } else {
    V b0 = splat<V>(Scalar(0)), b1 = b0;
    if (bias) {
      Scalar tmp[P] = {};
      for (index_t c = 0; c < cols; ++c) tmp[c] = bias[c];
      b0 = load<V>(tmp);
      b1 = load<V>(tmp + L);
    }
    for (index_t r = 0; r < R; ++r) {
      a0[r] = b0;
      a1[r] = b1;
    }
  }
  for (index_t k = 0; k < in; ++k) {
    const V w0 = load<V>(panel + k * P), w1 = load<V>(panel + k * P + L);
    for (index_t r = 0; r < R; ++r) {
      const V xr = splat<V>(x[r * ldx + k]);
      a0[r] = fmadd(xr, w0, a0[r]);
      a1[r] = fmadd(xr, w1, a1[r]);
    }
  }
  if (cols == P) {
    for (index_t r = 0; r < R; ++r) {
      store(y + r * ldy, a0[r]);
      store(y + r * ldy + L, a1[r]);
    }
  } else {
    for (index_t r = 0; r < R; ++r) {
      Scalar tmp[P];
      store(tmp, a0[r]);
      store(tmp + L, a1[r]);
      for (index_t c = 0; c < cols; ++c) y[r * ldy + c] = tmp[c];
    }
  }
}

template <index_t R, bool Accumulate, class Scalar>
void rows_tail(index_t rows,
               const Scalar* panel,
               const Scalar* bias,
               const Scalar* x,
               index_t ldx,
               index_t in,
               Scalar* y,
               index_t ldy,
               index_t cols) {
  if constexpr (R > 0) {
    if (rows == R)
      block<R, Accumulate>(panel, bias, x, ldx, in, y, ldy, cols);
    else
      rows_tail<R - 1, Accumulate>(rows, panel, bias, x, ldx, in, y, ldy, cols);
  }
}

template <bool Accumulate = false, class Scalar>
void apply(const packed_weight<Scalar>& p, const Scalar* x, index_t ldx, index_t n, Scalar* y, index_t ldy) {
  constexpr index_t P = packed_weight<Scalar>::panel_width, R = block_rows;
  const Scalar* bias = !Accumulate && p.bias.size() != 0 ? p.bias.data() : nullptr;
  for (index_t j = 0; j < p.panel_count(); ++j) {
    const index_t c0 = j * P, cols = p.out - c0 < P ? p.out - c0 : P;
    const Scalar* panel = p.panels.data() + j * p.in * P;
    const Scalar* bj = bias ? bias + c0 : nullptr;
    index_t r = 0;
    for (; r + R <= n; r += R)
      block<R, Accumulate>(panel, bj, x + r * ldx, ldx, p.in, y + r * ldy + c0, ldy, cols);
    if (r < n) rows_tail<R - 1, Accumulate>(n - r, panel, bj, x + r * ldx, ldx, p.in, y + r * ldy + c0, ldy, cols);
  }
}

// Types the kernel does not vectorize (AutoDiff, strict scalars): the same sums, one at a time.
template <bool Accumulate = false, class Scalar>
void apply_scalar(const packed_weight<Scalar>& p, const Scalar* x, index_t ldx, index_t n, Scalar* y, index_t ldy) {
  constexpr index_t P = packed_weight<Scalar>::panel_width;
  for (index_t i = 0; i < n; ++i)
    for (index_t o = 0; o < p.out; ++o) {
      const Scalar* panel = p.panels.data() + (o / P) * p.in * P + o % P;
      Scalar s = Accumulate ? y[i * ldy + o] : p.bias.size() != 0 ? p.bias(o) : Scalar(0);
      for (index_t k = 0; k < p.in; ++k) s += x[i * ldx + k] * panel[k * P];
      y[i * ldy + o] = s;
    }
}

}  // namespace gemm

/// y [n, out] = x [n, in] Wᵀ + b with W from `pack_weight`. x and y are row-major with unit inner
/// stride and must not overlap. No allocation.
template <class Scalar>
void packed_apply(const packed_weight<Scalar>& p, const cref<Scalar>& x, mref<Scalar>& y) {
  check_shape(x, x.rows(), p.in, "packed linear input");
  check_shape(y, x.rows(), p.out, "packed linear output");
  if constexpr (gemm_vectorized<Scalar>)
    gemm::apply(p, x.data(), x.outerStride(), x.rows(), y.data(), y.outerStride());
  else
    gemm::apply_scalar(p, x.data(), x.outerStride(), x.rows(), y.data(), y.outerStride());
}

/// y [n, out] += x [n, in] Wᵀ (the packed bias, if any, is not added): each element continues the
/// sequential sum over k from y's value, so splitting the inner dimension of one product into two
/// packed weights, [0, c) by `packed_apply` then [c, in) by `packed_apply_add`, gives the unsplit
/// product bit for bit. x and y are row-major with unit inner stride and must not overlap.
template <class Scalar>
void packed_apply_add(const packed_weight<Scalar>& p, const cref<Scalar>& x, mref<Scalar>& y) {
  check_shape(x, x.rows(), p.in, "packed product input");
  check_shape(y, x.rows(), p.out, "packed product output");
  if constexpr (gemm_vectorized<Scalar>)
    gemm::apply<true>(p, x.data(), x.outerStride(), x.rows(), y.data(), y.outerStride());
  else
    gemm::apply_scalar<true>(p, x.data(), x.outerStride(), x.rows(), y.data(), y.outerStride());
}

}  // namespace wbwam::nn::detail
