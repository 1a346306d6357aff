// SPDX-License-Identifier: BSD-3-Clause
// The normalizer: maps raw actions/states to the model's normalized space and back, exactly.
//
// Built once (cold, allocates) from `normalization_stats`; every call afterwards is allocation-free and
// generic over Scalar (double, float, Eigen::AutoDiffScalar: derivatives flow through unnormalize, which
// the FK loss needs). Parameters are stored in double and enter the math as `Scalar(p)`.
#pragma once

#include <Eigen/Core>
#include <limits>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam {

/// The reference's clip threshold: a normalized value with |y| > 5 lies outside the clamp range
/// (the FK loss masks such joints, reference `g1_fk_loss.py`).
inline constexpr double normalized_clip_threshold = 5.0;

/// True when |value(y)| > threshold (5 by default): y is a normalized value outside the clamp range.
template <class Scalar>
bool is_clipped(const Scalar& y, double threshold = normalized_clip_threshold) {
  using std::abs;
  return abs(value_of(y)) > threshold;
}

/// Normalizer for one field (actions or states) of width W ≥ dim().
///
/// Conventions, all from the WB-WAM reference:
///  - a chunk is a [T, W] matrix (row t = chunk index t). Step-wise stats ([T_s, D]) use row t of the
///    stats for chunk index t; a chunk with T < T_s uses the first T rows (horizon slicing); T > T_s is
///    a wbwam::error. Per-dim stats ([D]) apply to every row.
///  - columns d ≥ dim() pass through untouched (stats for 72 dims, data 96 wide); W < dim() is an error.
///  - normalize: y = clamp(scale·tail(x) + offset, ±5) (tanh: y = tanh(scale·x + offset), no clamp;
///    q99-clamped: clamp ±1; dummy: clamp every column ±5; raw: identity). See `norm_mode`.
///  - unnormalize is the exact inverse of the unclamped map and NEVER clips first (FlashRT PR #209):
///    x = tail⁻¹((y − offset)/scale). Only tanh guards its domain: y is limited to ±(1 − 1e-7) before
///    atanh, as the reference does. Round trips are exact to rounding inside the clamp range.
///  - non-finite input to a chunk-level call is a wbwam::error naming the position.
class normalizer {
 public:
  using table = normalization_stats::table;

  /// Identity ("raw") normalizer.
  normalizer() = default;
  /// Validates `stats` (see `validate`) and precomputes scale, offset and tail parameters.
  explicit normalizer(const normalization_stats& stats);

  norm_mode mode() const { return mode_; }
  /// Stats width D (0 for raw / dummy).
  index_t dim() const { return dim_; }
  /// Stats horizon (0 for per-dim stats).
  index_t horizon() const { return horizon_; }
  bool step_wise() const { return horizon_ > 0; }
  /// The value normalize clamps to (5, or 1 for q99-clamped); +inf for raw and tanh.
  double clamp_bound() const { return clamp_; }
  /// The per-(row, dim) affine y = scale·x + offset (rows: 1 or the stats horizon).
  const table& scale() const { return scale_; }
  const table& offset() const { return offset_; }

  /// One element: raw x at chunk index t, dim d → normalized. Unchecked (WBWAM_ASSERT only).
  template <class Scalar>
  Scalar normalize_value(const Scalar& x, index_t t, index_t d) const;
  /// One element: normalized y at chunk index t, dim d → raw. Unchecked (WBWAM_ASSERT only); d ≥ dim()
  /// passes through.
  template <class Scalar>
  Scalar unnormalize_value(const Scalar& y, index_t t, index_t d) const;

  /// Normalize / un-normalize a whole [T, W] chunk in place.
  template <class Derived>
  void normalize(Eigen::MatrixBase<Derived>& chunk) const;
  template <class Derived>
  void normalize(Eigen::MatrixBase<Derived>&& chunk) const {
    normalize(chunk);
  }
  template <class Derived>
  void unnormalize(Eigen::MatrixBase<Derived>& chunk) const;
  template <class Derived>
  void unnormalize(Eigen::MatrixBase<Derived>&& chunk) const {
    unnormalize(chunk);
  }

  /// Un-normalize only dims [first, last) of a [T, W] chunk in place (e.g. the 29 body dims for the
  /// FK loss: `unnormalize_dims(x0_hat, 0, 29)`); other columns are untouched. Needs 0 ≤ first ≤ last ≤ W.
  template <class Derived>
  void unnormalize_dims(Eigen::MatrixBase<Derived>& chunk, index_t first, index_t last) const;
  template <class Derived>
  void unnormalize_dims(Eigen::MatrixBase<Derived>&& chunk, index_t first, index_t last) const {
    unnormalize_dims(chunk, first, last);
  }

  /// Un-normalize dims [first, last) of one row vector (length W ≥ last) that sits at chunk index t.
  template <class Derived>
  void unnormalize_row(Eigen::MatrixBase<Derived>& row, index_t t, index_t first, index_t last) const;
  template <class Derived>
  void unnormalize_row(Eigen::MatrixBase<Derived>&& row, index_t t, index_t first, index_t last) const {
    unnormalize_row(row, t, first, last);
  }

  /// Un-normalize a vector `seg` whose entry i is dim `first_dim + i` at chunk index t (e.g. a 29-vector
  /// of body joints: `unnormalize_segment(q_body, t, g1_wuji_layout::offset<"body">)`).
  template <class Derived>
  void unnormalize_segment(Eigen::MatrixBase<Derived>& seg, index_t t, index_t first_dim) const;
  template <class Derived>
  void unnormalize_segment(Eigen::MatrixBase<Derived>&& seg, index_t t, index_t first_dim) const {
    unnormalize_segment(seg, t, first_dim);
  }

  /// Normalize / un-normalize every sample of a backend [B, T, W] tensor view in place.
  template <TensorBackend Backend>
  void normalize_tensor(typename Backend::view x) const;
  template <TensorBackend Backend>
  void unnormalize_tensor(typename Backend::view x) const;

  /// True when the normalized value y lies outside the clamp range (|y| > 5, the FK-loss rule).
  template <class Scalar>
  static bool is_clipped(const Scalar& y) {
    return ::wbwam::is_clipped(y, normalized_clip_threshold);
  }

  /// The stats row used for chunk index t (0 for per-dim stats).
  index_t stats_row(index_t t) const { return horizon_ > 0 ? t : 0; }
  /// Throws unless a chunk of `rows` × `cols` can be (un)normalized.
  void check_chunk(index_t rows, index_t cols, const char* what) const;

 private:
  template <class Scalar>
  Scalar tail_forward(const Scalar& x, index_t r, index_t d) const;
  template <class Scalar>
  Scalar tail_backward(const Scalar& y, index_t r, index_t d) const;
  template <class Derived, bool Forward>
  void apply_chunk(Eigen::MatrixBase<Derived>& chunk, index_t first, index_t last, const char* what) const;

  norm_mode mode_ = norm_mode::raw;
  index_t dim_ = 0;
  index_t horizon_ = 0;
  double clamp_ = std::numeric_limits<double>::infinity();
  bool tail_ = false;
  table scale_, offset_;
  table tail_q01_, tail_q99_, tail_c_pos_, tail_c_neg_;
};

}  // namespace wbwam

#include "wbwam/normalize/detail/normalizer_impl.hpp"
