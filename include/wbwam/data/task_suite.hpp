// SPDX-License-Identifier: BSD-3-Clause
// A task suite on which learning is visible (issue 11, docs/data.md "The task suite"):
//  - motion primitives cut out of the shipped G1 clips (data/g1_motions), each with one instruction;
//  - a task's robot demonstrations: seeded variations of its primitive (amplitude of the deltas from
//    the primitive's first row scaled by a ∈ [1 − 0.1, 1 + 0.1], a smooth time warp, a perturbed
//    start state that decays, a left/right mirror where the motion is symmetric);
//  - its "PICO" demonstrations: the same task through a documented imperfect retargeting
//    (systematic per-joint offsets, timing jitter, smoothing), plentiful;
//  - the Stage I pool: the other clips (never a cut's source clip) and the Wuji hand episode;
//  - the old tails-of-clips split (the last 20 % of every clip held out), kept as a hard
//    generalisation benchmark.
// Training and held-out demonstrations use disjoint seed ranges (task_suite_seeds).
// The G1 left/right mirror's signs come from the URDF joint axes of robots/g1_29dof_rev_1_0.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "wbwam/data/episode.hpp"
#include "wbwam/data/windows.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

namespace wbwam::data {

// ---------------------------------------------------------------------------------------------
// The G1 left/right mirror (reflection y → −y of the pelvis frame, the sagittal plane).
// ---------------------------------------------------------------------------------------------

namespace detail {
constexpr int g1_joint_index_by_name(std::string_view name) {
  for (std::size_t j = 0; j < g1::body_dof; ++j)
    if (g1::isaaclab_joint_names[j] == name) return static_cast<int>(j);
  throw "g1 mirror: no joint of that name";  // not a constant expression
}
constexpr int g1_mirror_partner_of(std::size_t i) {
  const std::string_view n = g1::isaaclab_joint_names[i];
  constexpr std::string_view l = "left_", r = "right_";
  std::array<char, 64> buf{};
  std::size_t len = 0;
  const auto put = [&](std::string_view s) {
    for (char c : s) buf[len++] = c;
  };
  if (n.substr(0, l.size()) == l) {
    put(r);
    put(n.substr(l.size()));
  } else if (n.substr(0, r.size()) == r) {
    put(l);
    put(n.substr(r.size()));
  } else {
    return static_cast<int>(i);
  }
  return g1_joint_index_by_name(std::string_view(buf.data(), len));
}
constexpr const joint_spec& g1_urdf_joint(std::string_view name) {
  for (const auto& j : robots::g1_29dof_rev_1_0_spec::joints)
    if (j.name == name) return j;
  throw "g1 mirror: joint not in the URDF model";
}
constexpr double g1_mirror_sign_of(std::size_t i) {
  const auto& a = g1_urdf_joint(g1::isaaclab_joint_names[i]).axis_xyz;
  const auto& b = g1_urdf_joint(g1::isaaclab_joint_names[std::size_t(g1_mirror_partner_of(i))]).axis_xyz;
  if (a != b) throw "g1 mirror: a joint and its partner have different URDF axes";
  if (a[0] == 0 && a[2] == 0 && (a[1] == 1 || a[1] == -1)) return 1.0;  // y: S a = -a, angle kept
  if (a[1] == 0) return -1.0;                                           // in the x-z plane: S a = a, angle negated
  throw "g1 mirror: a joint axis neither along y nor in the x-z plane";
}
}  // namespace detail

/// `g1_mirror_partner[i]`: the IsaacLab index of the mirror joint of IsaacLab joint i (left_… ↔
/// right_…, a waist joint is its own partner), by name.
inline constexpr std::array<int, g1::body_dof> g1_mirror_partner = [] {
  std::array<int, g1::body_dof> p{};
  for (std::size_t i = 0; i < g1::body_dof; ++i) p[i] = detail::g1_mirror_partner_of(i);
  return p;
}();

/// `g1_mirror_sign[i]`: conjugating a rotation about axis a by θ with the reflection S = diag(1, −1, 1)
/// gives the rotation about S·a by −θ. An axis in the x–z plane (roll x, yaw z: S·a = a) turns by −θ,
/// a y axis (pitch: S·a = −a) by +θ. Read from the URDF axis of the joint (robots/g1_29dof_rev_1_0.hpp),
/// checked equal to its partner's at compile time.
inline constexpr std::array<double, g1::body_dof> g1_mirror_sign = [] {
  std::array<double, g1::body_dof> s{};
  for (std::size_t i = 0; i < g1::body_dof; ++i) s[i] = detail::g1_mirror_sign_of(i);
  return s;
}();

static_assert(
    [] {
      for (std::size_t i = 0; i < g1::body_dof; ++i) {
        const auto k = std::size_t(g1_mirror_partner[i]);
        if (g1_mirror_partner[k] != int(i)) return false;
        if (g1::default_pose_sdk[std::size_t(g1::isaaclab_from_sdk[i])] !=
            g1_mirror_sign[i] * g1::default_pose_sdk[std::size_t(g1::isaaclab_from_sdk[k])])
          return false;
      }
      return true;
    }(),
    "the G1 mirror must be an involution and the default pose mirror-symmetric (mirror_row works on deltas)");

/// The mirror of one 96-D row, in place of `out` (`out` must not alias `in`): body Δq_i' =
/// sign_i · Δq_partner(i) (valid on deltas because the default pose is mirror-symmetric, checked at
/// compile time), root roll → −roll, pitch kept, yaw rate → −yaw rate, the left and right hand blocks
/// swapped (hand joint values kept as recorded: the hand convention is not checked), padding kept.
template <class In, class Out>
void mirror_row(const Eigen::MatrixBase<In>& in, Eigen::MatrixBase<Out>& out);

/// The mirror of every row of a table [N, 96] and of its mask (the mask's entries permuted alike).
inline episode::table mirror_rows(const episode::table& rows);
inline episode::mask_table mirror_mask(const episode::mask_table& mask);

// ---------------------------------------------------------------------------------------------
// Motion primitives.
// ---------------------------------------------------------------------------------------------

/// One cut: rows of clip `clip` (episode "g1_motions/<clip>" of import_g1_clips, 20 Hz) with
/// start_s ≤ k / fps ≤ end_s, the task's name and instruction, whether the motion is left/right
/// symmetric (mirrored demonstrations are then the same task), and why the cut is there.
struct primitive_cut {
  std::string_view task, clip, text;
  double start_s = 0, end_s = 0;
  bool symmetric = false;
  std::string_view why;
};

/// The eight primitives of the suite (docs/data.md, table "The cuts"; times picked from the joint
/// speeds of the clips).
inline constexpr std::array<primitive_cut, 8> g1_primitive_cuts{{
    {"raise_hands", "g1moves_B_HandsUp", "raise the right hand, then the left hand", 0.90, 3.50, false,
     "the right arm rises from 1.0 s (peak 2.0 s), the left from 2.25 s (peak 3.0 s); the clip then repeats"},
    {"wave", "kimodo_wave", "wave with the right hand", 0.20, 4.20, false,
     "the right arm rises from 0.25 s, waves 0.9-3.4 s and is lowered by 4.2 s"},
    {"high_five", "kimodo_high5", "give a high five with the left hand", 0.60, 3.20, false,
     "the left arm moves from 0.7 s and is back near rest by 3.0 s; still before and after"},
    {"squat", "asap_squat_level1", "squat down and stand up", 0.90, 4.00, true,
     "knees bend from 1.1 s (lowest 2.5 s) and the robot is up again by 3.9 s"},
    {"kick", "asap_kick_level1", "kick with the right leg", 0.90, 3.60, false,
     "the right hip pitches from 1.2 s, kick 1.6-2.6 s, settled by 3.2 s"},
    {"bow", "g1moves_B_BowKarate", "bow", 10.90, 13.80, true,
     "arms to the sides 10.9-11.3 s, waist and hips pitch forward to 13.5 s; karate follows from 13.75 s"},
    {"step", "asap_step_forward_back_level1", "step forward and back with the right foot", 0.60, 3.70, false,
     "the right leg steps out from 0.7 s and back, settled by 3.6 s"},
    {"jumping_jacks", "kimodo_jumpjack", "do jumping jacks", 0.00, 3.40, true,
     "jumping jacks from the first frame; still after 3.3 s"},
}};

/// A cut primitive: rows [n, 96] (double) of its clip from row `first_row`, at `fps`.
struct motion_primitive {
  std::string task, clip, text;
  bool symmetric = false;
  double fps = 0;
  index_t first_row = 0;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows;
  episode::mask_table mask;
  index_t frames() const { return rows.rows(); }
};

/// The primitives of `cuts` from the imported clips (episode name "g1_motions/<clip>"). Throws
/// wbwam::error naming the cut for a missing clip, a cut outside the clip or with fewer than
/// 33 + 20 rows, duplicate task names.
inline std::vector<motion_primitive> cut_primitives(std::span<const episode> clips,
                                                    std::span<const primitive_cut> cuts = g1_primitive_cuts);

// ---------------------------------------------------------------------------------------------
// Demonstrations.
// ---------------------------------------------------------------------------------------------

/// Bounds of a demonstration's variation (each parameter drawn uniformly, the offsets normally).
struct demo_variation_options {
  double amplitude = 0.10;         ///< a ∈ [1 − amplitude, 1 + amplitude]: deltas from row 0 scaled by a
  double duration = 0.10;          ///< d ∈ [1 − duration, 1 + duration]: the demo lasts d times the primitive
  double warp = 0.05;              ///< b ∈ [−warp, warp]: φ(u) = u + b/π sin(πu), local rate (1 + b cos πu) / d
  double start_offset_std = 0.03;  ///< [rad] per body joint, clipped to ±2.5 std
  double start_decay_s = 0.4;      ///< τ: the offset decays as exp(−t / τ)
  double mirror_probability = 0.5; ///< symmetric primitives only
};

/// The drawn parameters of one demonstration.
struct demo_variation {
  std::uint64_t seed = 0;
  double amplitude = 1, duration = 1, warp = 0;
  Eigen::Matrix<double, 29, 1> start_offset = Eigen::Matrix<double, 29, 1>::Zero();  ///< IsaacLab order [rad]
  bool mirrored = false;
};

/// The variation of demonstration `seed` of `task`: a pure function of (task, seed), drawn from a
/// pcg32 seeded with SplitMix64(seed ⊕ SplitMix64(FNV-1a(task))). Throws for bad options.
inline demo_variation draw_variation(std::string_view task, bool symmetric, std::uint64_t seed,
                                     const demo_variation_options& options = {});

/// The source time [s] of every demo row: N_d = round((N − 1) · d) + 1 rows, u_i = i / (N_d − 1),
/// t_i = φ(u_i) · (N − 1) / fps.
inline std::vector<double> warped_source_times(index_t source_rows, double fps, const demo_variation& v);

/// The rows of a demonstration [N_d, 96]: at source times `t` (linear interpolation, clamped), body
/// and root roll, pitch as x_0 + a (x(t) − x_0), the yaw rate as a · ẏ(t) · dt_src/dt_demo (heading
/// deltas scaled by a and by the local playback rate), plus offset · exp(−i / (fps τ)) on the body,
/// then mirrored when `v.mirrored`.
inline episode::table vary_primitive(const motion_primitive& p, const demo_variation& v, std::span<const double> t,
                                     const demo_variation_options& options = {});

/// A robot demonstration: source "robot", name "tasks/<task>/robot/<seed>", text = the primitive's.
inline episode robot_demo(const motion_primitive& p, std::uint64_t seed, const demo_variation_options& options = {});

/// The documented imperfect retargeting of a human (PICO) demonstration onto the G1.
struct pico_retargeting {
  double joint_offset_std = 0.05;   ///< [rad] systematic per-joint offsets, the same for every PICO demo
  std::uint64_t offset_seed = 7;    ///< draws the offsets (clipped to ±2.5 std)
  double timing_jitter_s = 0.015;   ///< per-row N(0, σ²) on the source time, clipped to ±2.5 σ
  index_t smoothing = 5;            ///< centred moving average of this many rows (odd; 1: none; ends clamped)
};

/// The systematic offsets [29] (IsaacLab order) of `r`.
inline Eigen::Matrix<double, 29, 1> pico_joint_offsets(const pico_retargeting& r);

/// A PICO demonstration: the variation of `seed` (its own draw, as a robot demo of that seed), the
/// source times jittered, vary_primitive, + the systematic offsets on the body joints, then smoothed
/// (every one of dims 0..31). Source "pico", name "tasks/<task>/pico/<seed>", body + root valid.
inline episode pico_demo(const motion_primitive& p, std::uint64_t seed, const demo_variation_options& variation = {},
                         const pico_retargeting& retargeting = {});

// ---------------------------------------------------------------------------------------------
// The suite.
// ---------------------------------------------------------------------------------------------

/// Disjoint seed ranges: robot training demos robot_train + [0, n), held-out robot demos
/// robot_held_out + [0, n), PICO demos pico + [0, n), validation robot demos robot_validation +
/// [0, n) (each n < 10⁶, checked).
struct task_suite_seeds {
  static constexpr std::uint64_t robot_train = 0, robot_held_out = 1'000'000, pico = 2'000'000,
                                 robot_validation = 3'000'000, span = 1'000'000;
};

struct task_suite_options {
  index_t robot_train_demos = 6;     ///< per task
  index_t robot_held_out_demos = 3;  ///< per task
  index_t pico_demos = 48;           ///< per task (8× the robot training demos)
  /// per task: robot demos for choosing training settings (learning rate, steps) without looking at
  /// the held-out ones; 0 by default
  index_t robot_validation_demos = 0;
  demo_variation_options variation;
  pico_retargeting pico;
};

struct task_suite {
  std::vector<motion_primitive> primitives;
  std::vector<episode> robot_train, robot_held_out, pico;  ///< task by task, seed by seed
  std::vector<episode> robot_validation;                   ///< task by task (robot_validation_demos)
  std::vector<episode> pool;                               ///< the Stage I pool (stage1_pool)
};

/// The Stage I pool: every clip that is no cut's source clip (as imported, source "text_body") and
/// the hand episode (source "hand"). The source clips of the cuts are left out whole, not only the
/// cut segments, so nothing of an evaluated motion is seen in Stage I.
inline std::vector<episode> stage1_pool(std::span<const episode> clips, const episode& hand,
                                        std::span<const primitive_cut> cuts = g1_primitive_cuts);

/// The whole suite from the imported clips and the hand episode.
inline task_suite make_task_suite(std::span<const episode> clips, const episode& hand,
                                  const task_suite_options& options = {},
                                  std::span<const primitive_cut> cuts = g1_primitive_cuts);

// ---------------------------------------------------------------------------------------------
// The hard generalisation benchmark: the tails of the clips.
// ---------------------------------------------------------------------------------------------

/// Split at s = ⌊(1 − fraction) N⌋ of every clip: `train` holds rows [0, s) of each clip (same name,
/// source and text), `held_out` the chunk starts k = s, s + stride, … with k + executed ≤ N − 1 in the
/// clips as given (examples/g1_motion_policy's split before issue 11).
struct tail_split {
  std::vector<episode> train;
  std::vector<window_ref> held_out;
};
inline tail_split clip_tail_split(std::span<const episode> clips, double fraction = 0.2, index_t executed = 20,
                                  index_t stride = 20);

}  // namespace wbwam::data

#include "wbwam/data/detail/task_suite_impl.hpp"
