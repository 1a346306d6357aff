// SPDX-License-Identifier: BSD-3-Clause
// Implementation of wbwam::normalizer (see normalize/normalizer.hpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

namespace wbwam {
namespace detail {

/// Constants of the reference (`SingleFieldLinearNormalizer`).
inline constexpr double norm_std_reg = 1e-8;      // z-score denominator regularizer
inline constexpr double norm_range_tol = 1e-4;    // range / std below this: degenerate dim
inline constexpr double norm_tanh_eps = 1e-7;     // atanh domain guard
inline constexpr double norm_tail_scale = 0.075;  // c± = 0.075·(q99 − mean), 0.075·(mean − q01)

// Scalar shims: std:: for arithmetic types, the defining identity for AD types (Eigen's AutoDiffScalar
// has log/exp/tanh but no log1p/expm1/atanh).
template <class Scalar>
Scalar log1p_s(const Scalar& x) {
  if constexpr (std::is_floating_point_v<Scalar>) {
    return std::log1p(x);
  } else {
    using std::log;
    const Scalar one_plus = Scalar(1) + x;
    return log(one_plus);
  }
}
template <class Scalar>
Scalar expm1_s(const Scalar& x) {
  if constexpr (std::is_floating_point_v<Scalar>) {
    return std::expm1(x);
  } else {
    using std::exp;
    const Scalar e = exp(x);
    return e - Scalar(1);
  }
}
template <class Scalar>
Scalar tanh_s(const Scalar& x) {
  using std::tanh;
  return tanh(x);
}
template <class Scalar>
Scalar atanh_s(const Scalar& x) {
  if constexpr (std::is_floating_point_v<Scalar>) {
    return std::atanh(x);
  } else {
    using std::log;
    const Scalar ratio = (Scalar(1) + x) / (Scalar(1) - x);
    return Scalar(0.5) * log(ratio);
  }
}
/// Clamp by the real part (an AD scalar that hits the bound becomes the constant bound).
template <class Scalar>
Scalar clamp_s(const Scalar& y, double bound) {
  if (value_of(y) > bound) return Scalar(bound);
  if (value_of(y) < -bound) return Scalar(-bound);
  return y;
}

/// The (lo, hi) tables an affine mode maps to [−1, 1].
inline std::pair<const normalization_stats::table*, const normalization_stats::table*> affine_tables(
    const normalization_stats& s) {
  switch (s.mode) {
    case norm_mode::min_max:
      return {&s.min, &s.max};
    case norm_mode::q001_q999:
      return {&s.q001, &s.q999};
    case norm_mode::q0001_q9999:
      return {&s.q0001, &s.q9999};
    case norm_mode::q00001_q99999:
      return {&s.q00001, &s.q99999};
    default:
      return {&s.q01, &s.q99};
  }
}

}  // namespace detail

inline normalizer::normalizer(const normalization_stats& s) {
  validate(s);
  mode_ = s.mode;
  if (mode_ == norm_mode::raw || mode_ == norm_mode::tanh)
    clamp_ = std::numeric_limits<double>::infinity();
  else if (mode_ == norm_mode::q99_clamped)
    clamp_ = 1.0;
  else
    clamp_ = normalized_clip_threshold;
  if (mode_ == norm_mode::raw || mode_ == norm_mode::dummy) return;  // no parameters, any width

  dim_ = s.dim;
  horizon_ = s.horizon;
  const index_t rows = s.rows();
  scale_.resize(rows, dim_);
  offset_.resize(rows, dim_);
  const bool z = mode_ == norm_mode::z_score || mode_ == norm_mode::z_score_tail;
  for (index_t r = 0; r < rows; ++r) {
    for (index_t d = 0; d < dim_; ++d) {
      if (z) {
        const double sd = s.std(r, d), mu = s.mean(r, d);
        if (sd < detail::norm_range_tol) {  // near-constant: identity offset
          scale_(r, d) = 1.0;
          offset_(r, d) = -mu;
        } else {
          scale_(r, d) = 1.0 / (sd + detail::norm_std_reg);
          offset_(r, d) = -mu / (sd + detail::norm_std_reg);
        }
      } else {
        const auto [lo_table, hi_table] = detail::affine_tables(s);
        const double lo = (*lo_table)(r, d);
        const double hi = (*hi_table)(r, d);
        const double range = hi - lo;
        if (range < detail::norm_range_tol) {  // near-constant: y = x − lo (0 at the constant)
          scale_(r, d) = 1.0;
          offset_(r, d) = -lo;
        } else {
          scale_(r, d) = 2.0 / range;
          offset_(r, d) = -1.0 - scale_(r, d) * lo;
        }
      }
    }
  }
  tail_ = mode_ == norm_mode::q01_q99_tail || mode_ == norm_mode::z_score_tail;
  if (tail_) {
    tail_q01_ = s.q01;
    tail_q99_ = s.q99;
    tail_c_pos_.resize(rows, dim_);
    tail_c_neg_.resize(rows, dim_);
    for (index_t r = 0; r < rows; ++r) {
      for (index_t d = 0; d < dim_; ++d) {
        const double lo = s.q01(r, d), hi = s.q99(r, d), mu = s.mean(r, d);
        const bool degenerate = hi <= lo || mu <= lo || mu >= hi;
        tail_c_pos_(r, d) = degenerate ? 1.0 : detail::norm_tail_scale * (hi - mu);
        tail_c_neg_(r, d) = degenerate ? 1.0 : detail::norm_tail_scale * (mu - lo);
      }
    }
  }
}

template <class Scalar>
Scalar normalizer::tail_forward(const Scalar& x, index_t r, index_t d) const {
  const double hi = tail_q99_(r, d), lo = tail_q01_(r, d);
  if (value_of(x) > hi) {
    const double c = tail_c_pos_(r, d);
    const Scalar arg = (x - Scalar(hi)) / Scalar(c);
    return Scalar(hi) + Scalar(c) * detail::log1p_s(arg);
  }
  if (value_of(x) < lo) {
    const double c = tail_c_neg_(r, d);
    const Scalar arg = (Scalar(lo) - x) / Scalar(c);
    return Scalar(lo) - Scalar(c) * detail::log1p_s(arg);
  }
  return x;
}

template <class Scalar>
Scalar normalizer::tail_backward(const Scalar& y, index_t r, index_t d) const {
  const double hi = tail_q99_(r, d), lo = tail_q01_(r, d);
  if (value_of(y) > hi) {
    const double c = tail_c_pos_(r, d);
    const Scalar arg = (y - Scalar(hi)) / Scalar(c);
    return Scalar(hi) + Scalar(c) * detail::expm1_s(arg);
  }
  if (value_of(y) < lo) {
    const double c = tail_c_neg_(r, d);
    const Scalar arg = (Scalar(lo) - y) / Scalar(c);
    return Scalar(lo) - Scalar(c) * detail::expm1_s(arg);
  }
  return y;
}

template <class Scalar>
Scalar normalizer::normalize_value(const Scalar& x, index_t t, index_t d) const {
  if (mode_ == norm_mode::raw) return x;
  if (mode_ == norm_mode::dummy) return detail::clamp_s(x, clamp_);
  if (d >= dim_) return x;
  const index_t r = stats_row(t);
  WBWAM_ASSERT(r >= 0 && r < scale_.rows() && d >= 0);
  Scalar v = x;
  if (tail_) v = tail_forward(v, r, d);
  const Scalar y = v * Scalar(scale_(r, d)) + Scalar(offset_(r, d));
  if (mode_ == norm_mode::tanh) return detail::tanh_s(y);
  return detail::clamp_s(y, clamp_);
}

template <class Scalar>
Scalar normalizer::unnormalize_value(const Scalar& y, index_t t, index_t d) const {
  if (mode_ == norm_mode::raw || mode_ == norm_mode::dummy) return y;
  if (d >= dim_) return y;
  const index_t r = stats_row(t);
  WBWAM_ASSERT(r >= 0 && r < scale_.rows() && d >= 0);
  Scalar v = y;
  if (mode_ == norm_mode::tanh) {
    v = detail::clamp_s(v, 1.0 - detail::norm_tanh_eps);  // atanh domain guard (reference)
    v = detail::atanh_s(v);
  }
  Scalar x = (v - Scalar(offset_(r, d))) / Scalar(scale_(r, d));
  if (tail_) x = tail_backward(x, r, d);
  return x;
}

inline void normalizer::check_chunk(index_t rows, index_t cols, const char* what) const {
  if (mode_ == norm_mode::raw || mode_ == norm_mode::dummy) return;
  WBWAM_CHECK(cols >= dim_, what, ": expected at least ", dim_, " columns (the stats width), got ", cols);
  WBWAM_CHECK(horizon_ == 0 || rows <= horizon_, what, ": data horizon ", rows, " exceeds the step-wise stats horizon ",
              horizon_, " (expected at most ", horizon_, " rows)");
}

template <class Derived, bool Forward>
void normalizer::apply_chunk(Eigen::MatrixBase<Derived>& chunk, index_t first, index_t last, const char* what) const {
  Derived& m = chunk.derived();
  // A whole-chunk call needs the full stats width; a dim-range call only needs its own range.
  const bool whole = first == 0 && last == m.cols();
  check_chunk(m.rows(), whole ? m.cols() : std::max<index_t>(m.cols(), dim_), what);
  WBWAM_CHECK(0 <= first && first <= last && last <= m.cols(), what, ": expected a dim range within [0, ", m.cols(),
              "], got [", first, ", ", last, ")");
  for (index_t t = 0; t < m.rows(); ++t) {
    for (index_t d = first; d < last; ++d) {
      WBWAM_CHECK(is_finite(m(t, d)), what, ": expected finite values, got ", value_of(m(t, d)), " at row ", t,
                  ", dim ", d);
      if constexpr (Forward)
        m(t, d) = normalize_value(m(t, d), t, d);
      else
        m(t, d) = unnormalize_value(m(t, d), t, d);
    }
  }
}

template <class Derived>
void normalizer::normalize(Eigen::MatrixBase<Derived>& chunk) const {
  apply_chunk<Derived, true>(chunk, 0, chunk.cols(), "normalize");
}

template <class Derived>
void normalizer::unnormalize(Eigen::MatrixBase<Derived>& chunk) const {
  apply_chunk<Derived, false>(chunk, 0, chunk.cols(), "unnormalize");
}

template <class Derived>
void normalizer::unnormalize_dims(Eigen::MatrixBase<Derived>& chunk, index_t first, index_t last) const {
  apply_chunk<Derived, false>(chunk, first, last, "unnormalize_dims");
}

template <class Derived>
void normalizer::unnormalize_row(Eigen::MatrixBase<Derived>& row, index_t t, index_t first, index_t last) const {
  Derived& v = row.derived();
  WBWAM_CHECK(t >= 0 && (horizon_ == 0 || t < horizon_ || mode_ == norm_mode::raw || mode_ == norm_mode::dummy),
              "unnormalize_row: chunk index ", t, " outside the stats horizon [0, ", horizon_, ")");
  WBWAM_CHECK(0 <= first && first <= last && last <= v.size(), "unnormalize_row: expected a dim range within [0, ",
              v.size(), "], got [", first, ", ", last, ")");
  for (index_t d = first; d < last; ++d) {
    WBWAM_CHECK(is_finite(v(d)), "unnormalize_row: expected finite values, got ", value_of(v(d)), " at dim ", d);
    v(d) = unnormalize_value(v(d), t, d);
  }
}

template <class Derived>
void normalizer::unnormalize_segment(Eigen::MatrixBase<Derived>& seg, index_t t, index_t first_dim) const {
  Derived& v = seg.derived();
  WBWAM_CHECK(t >= 0 && (horizon_ == 0 || t < horizon_ || mode_ == norm_mode::raw || mode_ == norm_mode::dummy),
              "unnormalize_segment: chunk index ", t, " outside the stats horizon [0, ", horizon_, ")");
  WBWAM_CHECK(first_dim >= 0, "unnormalize_segment: expected first_dim >= 0, got ", first_dim);
  for (index_t i = 0; i < v.size(); ++i) {
    WBWAM_CHECK(is_finite(v(i)), "unnormalize_segment: expected finite values, got ", value_of(v(i)), " at dim ",
                first_dim + i);
    v(i) = unnormalize_value(v(i), t, first_dim + i);
  }
}

template <TensorBackend Backend>
void normalizer::normalize_tensor(typename Backend::view x) const {
  const shape3 s = Backend::shape(x);
  check_chunk(s.horizon, s.dim, "normalize_tensor");
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        auto& e = Backend::at(x, b, t, d);
        WBWAM_CHECK(is_finite(e), "normalize_tensor: expected finite values, got ", value_of(e), " at [", b, ", ", t,
                    ", ", d, "]");
        e = normalize_value(e, t, d);
      }
}

template <TensorBackend Backend>
void normalizer::unnormalize_tensor(typename Backend::view x) const {
  const shape3 s = Backend::shape(x);
  check_chunk(s.horizon, s.dim, "unnormalize_tensor");
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        auto& e = Backend::at(x, b, t, d);
        WBWAM_CHECK(is_finite(e), "unnormalize_tensor: expected finite values, got ", value_of(e), " at [", b, ", ", t,
                    ", ", d, "]");
        e = unnormalize_value(e, t, d);
      }
}

}  // namespace wbwam
