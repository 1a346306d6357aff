// SPDX-License-Identifier: BSD-3-Clause
// Implementation of data/task_suite.hpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <utility>

#include "wbwam/core/random.hpp"
#include "wbwam/data/detail/draw.hpp"
#include "wbwam/data/task_suite.hpp"

namespace wbwam::data {

namespace detail {

using L96 = g1_wuji_layout;
inline constexpr index_t root_at = index_t(L96::offset<"root">);
inline constexpr index_t left_hand_at = index_t(L96::offset<"left_hand">);
inline constexpr index_t right_hand_at = index_t(L96::offset<"right_hand">);
inline constexpr index_t hand_dof = index_t(L96::size<"left_hand">);
inline constexpr index_t body_root = root_at + 3;  // dims 0..31: body + root

/// FNV-1a (64-bit) of a task name: the per-task part of a demonstration's seed.
constexpr std::uint64_t fnv1a(std::string_view s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

inline pcg32 demo_generator(std::string_view task, std::uint64_t seed, std::uint64_t stream) {
  return pcg32(splitmix64(seed ^ splitmix64(fnv1a(task))), stream);
}

inline double clipped_normal(pcg32& g, double std) {
  return std * std::clamp(standard_normal(g), -2.5, 2.5);
}

/// Row at source time t [s] of a [N, 96] table at fps (linear interpolation, clamped to the ends).
template <class Table>
Eigen::RowVectorXd interpolate_row(const Table& rows, double fps, double t) {
  const index_t n = rows.rows();
  const double x = std::clamp(t * fps, 0.0, static_cast<double>(n - 1));
  const auto i0 = std::min(static_cast<index_t>(std::floor(x)), n - 1);
  const index_t i1 = std::min(i0 + 1, n - 1);
  const double w = x - static_cast<double>(i0);
  return (1.0 - w) * rows.row(i0).template cast<double>() + w * rows.row(i1).template cast<double>();
}

inline void check_variation_options(const demo_variation_options& o) {
  const auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  WBWAM_CHECK(in(o.amplitude, 0, 0.9), "demo variation: amplitude: expected in [0, 0.9], got ", o.amplitude);
  WBWAM_CHECK(in(o.duration, 0, 0.9), "demo variation: duration: expected in [0, 0.9], got ", o.duration);
  WBWAM_CHECK(in(o.warp, 0, 0.9), "demo variation: warp: expected in [0, 0.9] (|b| < 1 keeps the warp monotone), got ",
              o.warp);
  WBWAM_CHECK(in(o.start_offset_std, 0, 1), "demo variation: start_offset_std: expected in [0, 1] rad, got ",
              o.start_offset_std);
  WBWAM_CHECK(std::isfinite(o.start_decay_s) && o.start_decay_s > 0,
              "demo variation: start_decay_s: expected > 0, got ", o.start_decay_s);
  WBWAM_CHECK(in(o.mirror_probability, 0, 1), "demo variation: mirror_probability: expected in [0, 1], got ",
              o.mirror_probability);
}

inline episode demo_episode(const motion_primitive& p, episode::table rows, std::string kind, std::uint64_t seed) {
  episode e;
  e.name = "tasks/" + p.task + "/" + kind + "/" + std::to_string(seed);
  e.source = std::move(kind);
  e.text = p.text;
  e.fps = p.fps;
  e.mask.setZero(rows.rows(), row_dim);
  e.mask.leftCols(body_root).setOnes();
  e.rows = std::move(rows);
  e.rows.rightCols(row_dim - body_root).setZero();
  validate(e, "task suite: " + e.name);
  return e;
}

}  // namespace detail

// ---- mirror ----

template <class In, class Out>
void mirror_row(const Eigen::MatrixBase<In>& in, Eigen::MatrixBase<Out>& out) {
  WBWAM_CHECK_SIZE(in.size(), Eigen::Index(row_dim), "mirror_row input");
  WBWAM_CHECK_SIZE(out.size(), Eigen::Index(row_dim), "mirror_row output");
  using S = typename Out::Scalar;
  auto& o = out.derived();
  const auto& x = in.derived();
  for (std::size_t i = 0; i < g1::body_dof; ++i)
    o(Eigen::Index(i)) = S(g1_mirror_sign[i]) * S(x(Eigen::Index(g1_mirror_partner[i])));
  o(detail::root_at) = -S(x(detail::root_at));                   // roll (x axis)
  o(detail::root_at + 1) = S(x(detail::root_at + 1));            // pitch (y axis)
  o(detail::root_at + 2) = -S(x(detail::root_at + 2));           // yaw rate (z axis)
  for (index_t j = 0; j < detail::hand_dof; ++j) {
    o(detail::left_hand_at + j) = S(x(detail::right_hand_at + j));
    o(detail::right_hand_at + j) = S(x(detail::left_hand_at + j));
  }
  for (index_t d = detail::right_hand_at + detail::hand_dof; d < row_dim; ++d) o(d) = S(x(d));
}

inline episode::table mirror_rows(const episode::table& rows) {
  WBWAM_CHECK(rows.cols() == row_dim, "mirror_rows: expected [N, 96] rows, got [", rows.rows(), ", ", rows.cols(), "]");
  episode::table out(rows.rows(), rows.cols());
  for (index_t r = 0; r < rows.rows(); ++r) {
    auto o = out.row(r);
    mirror_row(rows.row(r), o);
  }
  return out;
}

inline episode::mask_table mirror_mask(const episode::mask_table& mask) {
  WBWAM_CHECK(mask.cols() == row_dim, "mirror_mask: expected [N, 96], got [", mask.rows(), ", ", mask.cols(), "]");
  episode::mask_table out(mask.rows(), mask.cols());
  for (index_t r = 0; r < mask.rows(); ++r) {
    for (std::size_t i = 0; i < g1::body_dof; ++i) out(r, index_t(i)) = mask(r, g1_mirror_partner[i]);
    for (index_t d = detail::root_at; d < detail::left_hand_at; ++d) out(r, d) = mask(r, d);
    for (index_t j = 0; j < detail::hand_dof; ++j) {
      out(r, detail::left_hand_at + j) = mask(r, detail::right_hand_at + j);
      out(r, detail::right_hand_at + j) = mask(r, detail::left_hand_at + j);
    }
    for (index_t d = detail::right_hand_at + detail::hand_dof; d < row_dim; ++d) out(r, d) = mask(r, d);
  }
  return out;
}

// ---- primitives ----

inline std::vector<motion_primitive> cut_primitives(std::span<const episode> clips, std::span<const primitive_cut> cuts) {
  WBWAM_CHECK(!cuts.empty(), "cut_primitives: expected at least one cut, got none");
  std::vector<motion_primitive> out;
  std::set<std::string_view> tasks;
  for (const auto& c : cuts) {
    const std::string who = "cut_primitives: cut '" + std::string(c.task) + "' (clip '" + std::string(c.clip) + "')";
    WBWAM_CHECK(!c.task.empty() && !c.text.empty(), who, ": expected a task name and an instruction");
    WBWAM_CHECK(tasks.insert(c.task).second, who, ": duplicate task name");
    const std::string name = "g1_motions/" + std::string(c.clip);
    const auto it = std::find_if(clips.begin(), clips.end(), [&](const episode& e) { return e.name == name; });
    WBWAM_CHECK(it != clips.end(), who, ": no episode named '", name, "' among the ", clips.size(), " clips");
    const episode& e = *it;
    const double dur = static_cast<double>(e.frames() - 1) / e.fps;
    WBWAM_CHECK(std::isfinite(c.start_s) && std::isfinite(c.end_s) && c.start_s >= 0 && c.start_s < c.end_s &&
                    c.end_s <= dur + 1e-9,
                who, ": expected 0 <= start < end <= the clip's duration ", dur, " s, got [", c.start_s, ", ",
                c.end_s, "]");
    const auto first = static_cast<index_t>(std::ceil(c.start_s * e.fps - 1e-9));
    const auto last = static_cast<index_t>(std::floor(c.end_s * e.fps + 1e-9));
    const index_t n = last - first + 1;
    WBWAM_CHECK(n >= window_rows + 20, who, ": expected at least ", window_rows + 20, " rows (a 33-row window and 20 ",
                "executed steps), got ", n);
    motion_primitive p;
    p.task = std::string(c.task);
    p.clip = std::string(c.clip);
    p.text = std::string(c.text);
    p.symmetric = c.symmetric;
    p.fps = e.fps;
    p.first_row = first;
    p.rows = e.rows.middleRows(first, n).cast<double>();
    p.mask = e.mask.middleRows(first, n);
    out.push_back(std::move(p));
  }
  return out;
}

// ---- demonstrations ----

inline demo_variation draw_variation(std::string_view task, bool symmetric, std::uint64_t seed,
                                     const demo_variation_options& o) {
  detail::check_variation_options(o);
  pcg32 g = detail::demo_generator(task, seed, 0x64656d6fULL);  // stream "demo"
  demo_variation v;
  v.seed = seed;
  v.amplitude = uniform(g, 1.0 - o.amplitude, 1.0 + o.amplitude);
  v.duration = uniform(g, 1.0 - o.duration, 1.0 + o.duration);
  v.warp = uniform(g, -o.warp, o.warp);
  for (index_t i = 0; i < 29; ++i) v.start_offset(i) = detail::clipped_normal(g, o.start_offset_std);
  const double m = uniform01(g);
  v.mirrored = symmetric && m < o.mirror_probability;
  return v;
}

inline std::vector<double> warped_source_times(index_t source_rows, double fps, const demo_variation& v) {
  WBWAM_CHECK(source_rows >= 2, "warped_source_times: expected >= 2 source rows, got ", source_rows);
  WBWAM_CHECK(std::isfinite(fps) && fps > 0, "warped_source_times: fps: expected > 0, got ", fps);
  WBWAM_CHECK(std::isfinite(v.duration) && v.duration > 0 && std::isfinite(v.warp) && std::abs(v.warp) < 1,
              "warped_source_times: expected duration > 0 and |warp| < 1, got ", v.duration, ", ", v.warp);
  const double span = static_cast<double>(source_rows - 1);
  const auto nd = std::max<index_t>(2, static_cast<index_t>(std::lround(span * v.duration)) + 1);
  std::vector<double> t(static_cast<std::size_t>(nd));
  for (index_t i = 0; i < nd; ++i) {
    const double u = static_cast<double>(i) / static_cast<double>(nd - 1);
    t[std::size_t(i)] = (u + v.warp / std::numbers::pi * std::sin(std::numbers::pi * u)) * span / fps;
  }
  return t;
}

inline episode::table vary_primitive(const motion_primitive& p, const demo_variation& v, std::span<const double> t,
                                     const demo_variation_options& o) {
  detail::check_variation_options(o);
  WBWAM_CHECK(p.rows.rows() >= 2 && p.rows.cols() == row_dim && std::isfinite(p.fps) && p.fps > 0,
              "vary_primitive: primitive '", p.task, "': expected [N >= 2, 96] rows and fps > 0");
  WBWAM_CHECK(t.size() >= 2, "vary_primitive: expected >= 2 source times, got ", t.size());
  const auto nd = static_cast<index_t>(t.size());
  const Eigen::RowVectorXd x0 = p.rows.row(0);
  episode::table out(nd, row_dim);
  for (index_t i = 0; i < nd; ++i) {
    const auto si = std::size_t(i);
    WBWAM_CHECK(std::isfinite(t[si]) && (i == 0 || t[si] >= t[si - 1]), "vary_primitive: source time ", i,
                " is not finite or not ascending (", t[si], ")");
    Eigen::RowVectorXd x = detail::interpolate_row(p.rows, p.fps, t[si]);
    // Playback rate dt_src / dt_demo at row i (central difference of the source times, one-sided at the ends).
    const index_t a = std::max<index_t>(0, i - 1), b = std::min<index_t>(nd - 1, i + 1);
    const double rate = (t[std::size_t(b)] - t[std::size_t(a)]) * p.fps / static_cast<double>(b - a);
    Eigen::RowVectorXd y = x0 + v.amplitude * (x - x0);
    y(detail::root_at + 2) = v.amplitude * x(detail::root_at + 2) * rate;
    const double decay = std::exp(-static_cast<double>(i) / (p.fps * o.start_decay_s));
    y.head(29) += decay * v.start_offset.transpose();
    out.row(i) = y.cast<float>();
  }
  return v.mirrored ? mirror_rows(out) : out;
}

inline episode robot_demo(const motion_primitive& p, std::uint64_t seed, const demo_variation_options& o) {
  const demo_variation v = draw_variation(p.task, p.symmetric, seed, o);
  const auto t = warped_source_times(p.frames(), p.fps, v);
  return detail::demo_episode(p, vary_primitive(p, v, t, o), "robot", seed);
}

inline Eigen::Matrix<double, 29, 1> pico_joint_offsets(const pico_retargeting& r) {
  WBWAM_CHECK(std::isfinite(r.joint_offset_std) && r.joint_offset_std >= 0 && r.joint_offset_std <= 1,
              "pico_retargeting: joint_offset_std: expected in [0, 1] rad, got ", r.joint_offset_std);
  pcg32 g = detail::demo_generator("pico offsets", r.offset_seed, 0x7069636fULL);  // stream "pico"
  Eigen::Matrix<double, 29, 1> off;
  for (index_t i = 0; i < 29; ++i) off(i) = detail::clipped_normal(g, r.joint_offset_std);
  return off;
}

inline episode pico_demo(const motion_primitive& p, std::uint64_t seed, const demo_variation_options& o,
                         const pico_retargeting& r) {
  WBWAM_CHECK(std::isfinite(r.timing_jitter_s) && r.timing_jitter_s >= 0 && r.timing_jitter_s <= 1,
              "pico_retargeting: timing_jitter_s: expected in [0, 1] s, got ", r.timing_jitter_s);
  WBWAM_CHECK(r.smoothing >= 1 && r.smoothing % 2 == 1 && r.smoothing <= 101,
              "pico_retargeting: smoothing: expected an odd number of rows in [1, 101], got ", r.smoothing);
  const demo_variation v = draw_variation(p.task, p.symmetric, seed, o);
  auto t = warped_source_times(p.frames(), p.fps, v);
  pcg32 g = detail::demo_generator(p.task, seed, 0x6a697474ULL);  // stream "jitt"
  const double t_end = static_cast<double>(p.frames() - 1) / p.fps;
  for (auto& ti : t) ti = std::clamp(ti + detail::clipped_normal(g, r.timing_jitter_s), 0.0, t_end);
  std::sort(t.begin(), t.end());  // a jittered clock still runs forwards
  episode::table rows = vary_primitive(p, v, t, o);
  const Eigen::Matrix<double, 29, 1> off = pico_joint_offsets(r);
  for (index_t i = 0; i < rows.rows(); ++i) rows.row(i).head(29) += off.transpose().cast<float>();
  if (r.smoothing > 1) {
    const index_t h = r.smoothing / 2, n = rows.rows();
    const episode::table raw = rows;
    for (index_t i = 0; i < n; ++i) {
      Eigen::RowVectorXd s = Eigen::RowVectorXd::Zero(detail::body_root);
      for (index_t j = i - h; j <= i + h; ++j)
        s += raw.row(std::clamp<index_t>(j, 0, n - 1)).head(detail::body_root).cast<double>();
      rows.row(i).head(detail::body_root) = (s / static_cast<double>(r.smoothing)).cast<float>();
    }
  }
  return detail::demo_episode(p, std::move(rows), "pico", seed);
}

// ---- the suite ----

inline std::vector<episode> stage1_pool(std::span<const episode> clips, const episode& hand,
                                        std::span<const primitive_cut> cuts) {
  std::vector<episode> out;
  for (const auto& e : clips) {
    const bool is_source = std::any_of(cuts.begin(), cuts.end(), [&](const primitive_cut& c) {
      return e.name == "g1_motions/" + std::string(c.clip);
    });
    if (!is_source) out.push_back(e);
  }
  WBWAM_CHECK(!out.empty(), "stage1_pool: every one of the ", clips.size(), " clips is a cut's source clip");
  validate(hand, "stage1_pool: the hand episode");
  out.push_back(hand);
  return out;
}

inline task_suite make_task_suite(std::span<const episode> clips, const episode& hand, const task_suite_options& o,
                                  std::span<const primitive_cut> cuts) {
  using S = task_suite_seeds;
  const auto count_ok = [](index_t n) { return n >= 0 && static_cast<std::uint64_t>(n) < S::span; };
  WBWAM_CHECK(count_ok(o.robot_train_demos) && o.robot_train_demos >= 1,
              "task suite: robot_train_demos: expected in [1, 10^6), got ", o.robot_train_demos);
  WBWAM_CHECK(count_ok(o.robot_held_out_demos) && o.robot_held_out_demos >= 1,
              "task suite: robot_held_out_demos: expected in [1, 10^6), got ", o.robot_held_out_demos);
  WBWAM_CHECK(count_ok(o.pico_demos), "task suite: pico_demos: expected in [0, 10^6), got ", o.pico_demos);
  WBWAM_CHECK(count_ok(o.robot_validation_demos), "task suite: robot_validation_demos: expected in [0, 10^6), got ",
              o.robot_validation_demos);
  task_suite s;
  s.primitives = cut_primitives(clips, cuts);
  for (const auto& p : s.primitives) {
    for (index_t i = 0; i < o.robot_train_demos; ++i)
      s.robot_train.push_back(robot_demo(p, S::robot_train + std::uint64_t(i), o.variation));
    for (index_t i = 0; i < o.robot_held_out_demos; ++i)
      s.robot_held_out.push_back(robot_demo(p, S::robot_held_out + std::uint64_t(i), o.variation));
    for (index_t i = 0; i < o.pico_demos; ++i)
      s.pico.push_back(pico_demo(p, S::pico + std::uint64_t(i), o.variation, o.pico));
    for (index_t i = 0; i < o.robot_validation_demos; ++i)
      s.robot_validation.push_back(robot_demo(p, S::robot_validation + std::uint64_t(i), o.variation));
  }
  s.pool = stage1_pool(clips, hand, cuts);
  return s;
}

inline tail_split clip_tail_split(std::span<const episode> clips, double fraction, index_t executed, index_t stride) {
  WBWAM_CHECK(std::isfinite(fraction) && fraction > 0 && fraction <= 0.9,
              "clip_tail_split: fraction: expected in (0, 0.9], got ", fraction);
  WBWAM_CHECK(executed >= 1 && stride >= 1, "clip_tail_split: expected executed >= 1 and stride >= 1, got ", executed,
              ", ", stride);
  tail_split out;
  for (std::size_t c = 0; c < clips.size(); ++c) {
    const episode& e = clips[c];
    const index_t n = e.frames();
    const auto s = static_cast<index_t>(std::floor((1.0 - fraction) * static_cast<double>(n)));
    WBWAM_CHECK(s >= 2, "clip_tail_split: clip '", e.name, "' (", n, " rows) leaves fewer than 2 training rows");
    episode head = e;
    head.rows = e.rows.topRows(s);
    head.mask = e.mask.topRows(s);
    head.video = {};
    out.train.push_back(std::move(head));
    for (index_t k = s; k + executed <= n - 1; k += stride) out.held_out.push_back({std::uint32_t(c), k});
  }
  return out;
}

}  // namespace wbwam::data
