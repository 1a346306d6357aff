// SPDX-License-Identifier: BSD-3-Clause
// The task suite (data/task_suite.hpp): the G1 mirror against the URDF axes and the forward
// kinematics of the reflected robot, the cut table against the shipped clips, the demonstrations'
// variations against their closed forms and bounds, determinism and disjoint seeds, the PICO
// retargeting's offsets and smoothing, the Stage I pool and the tails-of-clips split.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "wbwam/data/importers.hpp"
#include "wbwam/data/task_suite.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::data;
using table = episode::table;

template <class F>
void expect_error(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "expected a wbwam::error containing '" << part << "'";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

const std::vector<episode>& clips() {
  static const std::vector<episode> c = import_g1_clips(std::string(WBWAM_DATA_DIR) + "/g1_motions");
  return c;
}
const episode& hand() {
  static const episode h = hand_episode(load_hand_csv(std::string(WBWAM_DATA_DIR) + "/g1_motions/hands/wuji_wave.csv"));
  return h;
}

table random_rows(index_t n, std::uint64_t seed, double scale) {
  pcg32 g(seed, 5);
  table t = table::Zero(n, row_dim);
  for (index_t r = 0; r < n; ++r)
    for (index_t d = 0; d < 72; ++d) t(r, d) = float(uniform(g, -scale, scale));
  return t;
}

// ---- mirror ----

TEST(G1Mirror, PartnersAndSignsByName) {
  // Independent of the URDF: the partner by the left_/right_ prefix, the sign by the joint's name
  // (roll and yaw joints turn the other way in the mirror, pitch joints, knees and elbows do not).
  for (std::size_t i = 0; i < g1::body_dof; ++i) {
    const std::string n(g1::isaaclab_joint_names[i]);
    std::string partner = n;
    if (n.rfind("left_", 0) == 0) partner = "right_" + n.substr(5);
    if (n.rfind("right_", 0) == 0) partner = "left_" + n.substr(6);
    EXPECT_EQ(g1::isaaclab_joint_names[std::size_t(g1_mirror_partner[i])], partner) << n;
    const bool flips = n.find("_roll_") != std::string::npos || n.find("_yaw_") != std::string::npos;
    EXPECT_EQ(g1_mirror_sign[i], flips ? -1.0 : 1.0) << n;
  }
}

TEST(G1Mirror, TwiceIsTheIdentity) {
  const table x = random_rows(7, 1, 1.5);
  EXPECT_EQ(mirror_rows(mirror_rows(x)), x);
  EXPECT_NE(mirror_rows(x), x);
  episode::mask_table m = episode::mask_table::Zero(3, row_dim);
  m.block(0, 0, 1, 5).setOnes();
  m(1, 40) = 1;  // a left hand dim
  m(2, 31) = 1;  // root yaw rate
  const auto mm = mirror_mask(m);
  EXPECT_EQ(mm(1, 60), 1);
  EXPECT_EQ(mm(1, 40), 0);
  EXPECT_EQ(mm(2, 31), 1);
  EXPECT_EQ(mirror_mask(mm), m);
  // Root: roll and yaw rate negated, pitch kept; the hands swapped.
  table one = table::Zero(1, row_dim);
  one(0, 29) = 0.1f;
  one(0, 30) = 0.2f;
  one(0, 31) = 0.3f;
  one(0, 32) = 0.4f;  // left hand joint 0
  const table mo = mirror_rows(one);
  EXPECT_EQ(mo(0, 29), -0.1f);
  EXPECT_EQ(mo(0, 30), 0.2f);
  EXPECT_EQ(mo(0, 31), -0.3f);
  EXPECT_EQ(mo(0, 52), 0.4f);
  EXPECT_EQ(mo(0, 32), 0.0f);
}

// The forward kinematics of the mirrored pose is the reflection of the original's: every frame
// left_X of the mirrored robot is at S p(right_X) with orientation S R S (S = diag(1, −1, 1)), a
// frame without a side at S p(f), to 0.1 mm (the URDF's left and right mounts differ by 10-60 µm) — except the sensor frames mounted off the sagittal plane
// (d435_link, imu_in_torso: |y| > 1 mm in the zero pose), which have no mirror image on the robot.
TEST(G1Mirror, ForwardKinematicsIsReflected) {
  using robot = robots::g1_29dof_rev_1_0<double>;
  const robot model;
  robot::data_type d0(model), d1(model);
  const Eigen::Matrix3d S = Eigen::Vector3d(1, -1, 1).asDiagonal();
  const auto q_of = [](const table& row) {
    Eigen::Matrix<double, 29, 1> q;
    g1::body_sdk_from_action(row.row(0).cast<double>(), q);
    return q;
  };
  std::map<std::string, int> frames;
  forward_kinematics(model, d0, Eigen::Matrix<double, 29, 1>::Zero().eval());
  int off_plane = 0;
  for (int f = 0; f < model.n_frames(); ++f) {
    const std::string n(model.frame_name(f));
    const bool sided = n.rfind("left_", 0) == 0 || n.rfind("right_", 0) == 0;
    if (!sided && std::abs(frame_pose(model, d0, f).p.y()) > 1e-3) {
      ++off_plane;
      continue;
    }
    frames[n] = f;
  }
  EXPECT_EQ(off_plane, 2);  // d435_link, imu_in_torso
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const table x = random_rows(1, seed, 0.6);
    const table xm = mirror_rows(x);
    forward_kinematics(model, d0, q_of(x));
    forward_kinematics(model, d1, q_of(xm));
    int checked = 0;
    for (const auto& [name, f] : frames) {
      std::string other = name;
      if (name.rfind("left_", 0) == 0) other = "right_" + name.substr(5);
      if (name.rfind("right_", 0) == 0) other = "left_" + name.substr(6);
      if (!frames.count(other)) continue;
      const auto& a = frame_pose(model, d0, frames.at(other));
      const auto& b = frame_pose(model, d1, f);
      EXPECT_LT((b.p - S * a.p).norm(), 1e-4) << name << " seed " << seed;
      EXPECT_LT((b.R - S * a.R * S).norm(), 1e-6) << name << " seed " << seed;
      ++checked;
    }
    EXPECT_GE(checked, 30);
  }
}

// ---- cuts ----

TEST(TaskSuiteCuts, EveryCutInsideItsClipAndMoving) {
  const auto prims = cut_primitives(clips());
  ASSERT_EQ(prims.size(), g1_primitive_cuts.size());
  std::set<std::string> tasks;
  for (std::size_t c = 0; c < prims.size(); ++c) {
    const auto& cut = g1_primitive_cuts[c];
    const auto& p = prims[c];
    const auto it = std::find_if(clips().begin(), clips().end(),
                                 [&](const episode& e) { return e.name == "g1_motions/" + std::string(cut.clip); });
    ASSERT_NE(it, clips().end()) << cut.clip;
    const double dur = double(it->frames() - 1) / it->fps;
    EXPECT_GE(cut.start_s, 0.0);
    EXPECT_LT(cut.start_s, cut.end_s);
    EXPECT_LE(cut.end_s, dur) << cut.clip;
    EXPECT_GE(cut.end_s - cut.start_s, 2.0) << cut.task;  // ~2-4 s
    EXPECT_LE(cut.end_s - cut.start_s, 4.0) << cut.task;
    EXPECT_TRUE(tasks.insert(std::string(cut.task)).second);
    EXPECT_EQ(p.first_row, index_t(std::ceil(cut.start_s * 20.0 - 1e-9)));
    EXPECT_EQ(p.frames(), index_t(std::floor(cut.end_s * 20.0 + 1e-9)) - p.first_row + 1);
    EXPECT_GE(p.frames(), 53);
    EXPECT_EQ(p.rows, it->rows.middleRows(p.first_row, p.frames()).cast<double>());
    EXPECT_EQ(p.text, std::string(cut.text));
    // The motion happens inside the cut: some joint moves by more than 0.3 rad from the first row.
    const double moved = (p.rows.leftCols(29).rowwise() - p.rows.row(0).head(29)).cwiseAbs().maxCoeff();
    EXPECT_GT(moved, 0.3) << cut.task;
  }
}

TEST(TaskSuiteCuts, Errors) {
  const std::array<primitive_cut, 1> outside{{{"x", "kimodo_wave", "wave", 1.0, 9.0, false, ""}}};
  expect_error([&] { cut_primitives(clips(), outside); }, "expected 0 <= start < end <= the clip's duration");
  const std::array<primitive_cut, 1> missing{{{"x", "no_such_clip", "wave", 0.0, 2.0, false, ""}}};
  expect_error([&] { cut_primitives(clips(), missing); }, "no episode named 'g1_motions/no_such_clip'");
  const std::array<primitive_cut, 1> short_cut{{{"x", "kimodo_wave", "wave", 0.0, 1.0, false, ""}}};
  expect_error([&] { cut_primitives(clips(), short_cut); }, "expected at least 53 rows");
  const std::array<primitive_cut, 2> dup{{{"x", "kimodo_wave", "wave", 0.0, 3.0, false, ""},
                                          {"x", "kimodo_high5", "high five", 0.0, 3.0, false, ""}}};
  expect_error([&] { cut_primitives(clips(), dup); }, "duplicate task name");
}

// ---- demonstrations ----

motion_primitive ramp_primitive(index_t n, bool symmetric) {
  motion_primitive p;
  p.task = "ramp";
  p.clip = "synthetic";
  p.text = "ramp";
  p.symmetric = symmetric;
  p.fps = 20;
  p.rows.setZero(n, row_dim);
  p.mask.setZero(n, row_dim);
  p.mask.leftCols(32).setOnes();
  for (index_t r = 0; r < n; ++r)
    for (index_t d = 0; d < 32; ++d) p.rows(r, d) = 0.01 * double(d + 1) * double(r) + 0.02 * double(d);
  return p;
}

TEST(TaskSuiteDemos, VariationBounds) {
  const demo_variation_options o;
  for (std::uint64_t s = 0; s < 300; ++s) {
    const auto v = draw_variation("squat", true, s, o);
    EXPECT_GE(v.amplitude, 0.9);
    EXPECT_LE(v.amplitude, 1.1);
    EXPECT_GE(v.duration, 0.9);
    EXPECT_LE(v.duration, 1.1);
    EXPECT_LE(std::abs(v.warp), 0.05);
    EXPECT_LE(v.start_offset.cwiseAbs().maxCoeff(), 2.5 * 0.03 + 1e-15);
    const auto t = warped_source_times(60, 20.0, v);
    EXPECT_EQ(index_t(t.size()), std::lround(59 * v.duration) + 1);
    EXPECT_EQ(t.front(), 0.0);
    EXPECT_NEAR(t.back(), 59 / 20.0, 1e-12);
    // Local playback rate dt_src / dt_demo within (1 ± warp) / (1 ∓ duration), about ±15 %.
    for (std::size_t i = 1; i < t.size(); ++i) {
      const double rate = (t[i] - t[i - 1]) * 20.0;
      EXPECT_GT(rate, 0.95 / 1.1 - 1e-3);
      EXPECT_LT(rate, 1.05 / 0.9 + 1e-3);
    }
    EXPECT_FALSE(draw_variation("wave", false, s, o).mirrored);  // never for an asymmetric task
  }
  int mirrored = 0;
  for (std::uint64_t s = 0; s < 400; ++s) mirrored += draw_variation("squat", true, s, o).mirrored;
  EXPECT_GT(mirrored, 140);  // p = 0.5: 200 ± 10 (1 std); 140 is 6 std below
  EXPECT_LT(mirrored, 260);
}

TEST(TaskSuiteDemos, AmplitudeClosedForm) {
  const motion_primitive p = ramp_primitive(60, false);
  demo_variation v;
  v.amplitude = 1.07;
  const auto t = warped_source_times(p.frames(), p.fps, v);  // d = 1, b = 0: t_i = i / fps
  ASSERT_EQ(t.size(), 60u);
  const table y = vary_primitive(p, v, t);
  for (index_t r = 0; r < 60; ++r) {
    for (index_t d = 0; d < 31; ++d)
      EXPECT_NEAR(y(r, d), p.rows(0, d) + 1.07 * (p.rows(r, d) - p.rows(0, d)), 2e-6) << r << "," << d;
    EXPECT_NEAR(y(r, 31), 1.07 * p.rows(r, 31), 2e-6);  // the yaw rate at playback rate 1
  }
  // The start offset decays as exp(-t / tau).
  v.amplitude = 1;
  v.start_offset.setConstant(0.04);
  const table z = vary_primitive(p, v, t);
  for (index_t r : {0, 8, 20})
    EXPECT_NEAR(z(r, 5) - p.rows(r, 5), 0.04 * std::exp(-double(r) / (20.0 * 0.4)), 2e-6);
  EXPECT_NEAR(z(10, 30), p.rows(10, 30), 2e-6);  // not on the root
}

TEST(TaskSuiteDemos, TimeWarpOnARamp) {
  // On a linear ramp x(t) = x0 + c t the demo row i is x0 + a c t_i, and the yaw-rate dim (also a
  // ramp here) is scaled by a and the local rate.
  const motion_primitive p = ramp_primitive(60, false);
  demo_variation v;
  v.amplitude = 0.95;
  v.duration = 1.12;
  v.warp = -0.04;
  const auto t = warped_source_times(p.frames(), p.fps, v);
  const table y = vary_primitive(p, v, t);
  ASSERT_EQ(y.rows(), index_t(t.size()));
  for (index_t r = 0; r < y.rows(); ++r) {
    const double src_row = t[std::size_t(r)] * 20.0;
    for (index_t d : {0, 7, 28, 30})
      EXPECT_NEAR(y(r, d), p.rows(0, d) + 0.95 * 0.01 * double(d + 1) * src_row, 5e-6) << r;
  }
}

TEST(TaskSuiteDemos, MirroredDemoIsTheMirrorOfTheUnmirrored) {
  const motion_primitive p = ramp_primitive(60, true);
  std::uint64_t s = 0;
  while (!draw_variation(p.task, true, s).mirrored) ++s;
  demo_variation v = draw_variation(p.task, true, s);
  const auto t = warped_source_times(p.frames(), p.fps, v);
  const table a = vary_primitive(p, v, t);
  v.mirrored = false;
  EXPECT_EQ(a, mirror_rows(vary_primitive(p, v, t)));
}

TEST(TaskSuiteDemos, DeterministicPerSeed) {
  const auto prims = cut_primitives(clips());
  for (const auto& p : prims) {
    const episode a = robot_demo(p, 3), b = robot_demo(p, 3), c = robot_demo(p, 4);
    EXPECT_EQ(a.rows, b.rows);
    EXPECT_NE(a.rows.rows() == c.rows.rows() ? (a.rows - c.rows).cwiseAbs().maxCoeff() : 1.0f, 0.0f);
    EXPECT_EQ(a.name, "tasks/" + p.task + "/robot/3");
    EXPECT_EQ(a.source, "robot");
    EXPECT_EQ(a.text, p.text);
    EXPECT_EQ(pico_demo(p, 9).rows, pico_demo(p, 9).rows);
  }
}

TEST(TaskSuiteDemos, PicoOffsetsAsDocumented) {
  const motion_primitive p = ramp_primitive(60, false);
  pico_retargeting r;
  const auto off = pico_joint_offsets(r);
  EXPECT_LE(off.cwiseAbs().maxCoeff(), 2.5 * 0.05 + 1e-15);
  const double rms = std::sqrt(off.squaredNorm() / 29);
  EXPECT_GT(rms, 0.02);  // 29 draws of std 0.05
  EXPECT_LT(rms, 0.08);
  EXPECT_EQ(pico_joint_offsets(r), off);  // the same for every demo
  // Without jitter and smoothing a PICO demo is the robot demo of its seed + the offsets.
  r.timing_jitter_s = 0;
  r.smoothing = 1;
  const episode pico = pico_demo(p, 11, {}, r);
  const episode robot = robot_demo(p, 11);
  ASSERT_EQ(pico.rows.rows(), robot.rows.rows());
  for (index_t i = 0; i < pico.rows.rows(); ++i) {
    for (index_t d = 0; d < 29; ++d) EXPECT_NEAR(pico.rows(i, d) - robot.rows(i, d), off(d), 1e-6);
    for (index_t d = 29; d < 96; ++d) EXPECT_EQ(pico.rows(i, d), robot.rows(i, d));
  }
  EXPECT_EQ(pico.source, "pico");
  EXPECT_EQ(pico.name, "tasks/ramp/pico/11");
  EXPECT_EQ(pico.mask.leftCols(32).minCoeff(), 1);
  EXPECT_EQ(pico.mask.rightCols(64).maxCoeff(), 0);
  // Smoothing: row i is the mean of rows i-2 … i+2 of the unsmoothed demo (ends clamped).
  r.smoothing = 5;
  const episode sm = pico_demo(p, 11, {}, r);
  for (index_t i : {0, 1, 10, 59}) {
    const index_t n = pico.rows.rows();
    if (i >= n) continue;
    for (index_t d : {0, 12, 30}) {
      double s = 0;
      for (index_t j = i - 2; j <= i + 2; ++j) s += pico.rows(std::clamp<index_t>(j, 0, n - 1), d);
      EXPECT_NEAR(sm.rows(i, d), s / 5, 1e-5) << i << "," << d;
    }
  }
  // Jitter moves the rows (a ramp, so any time shift shows) but stays within 2.5 sigma of time.
  r.timing_jitter_s = 0.015;
  r.smoothing = 1;
  const episode j = pico_demo(p, 11, {}, r);
  // Joint 28 of the ramp moves 0.29 per source row = 5.8 rad/s, so |Δx| ≤ a · 5.8 · 2.5 σ.
  const double dx = (j.rows - pico.rows).col(28).cwiseAbs().maxCoeff();
  EXPECT_GT(dx, 1e-3);
  EXPECT_LE(dx, 1.1 * 5.8 * 2.5 * 0.015 + 1e-5);
}

TEST(TaskSuite, SeedsDisjointAndCounts) {
  task_suite_options o;
  o.pico_demos = 10;
  o.robot_validation_demos = 2;
  const auto s = make_task_suite(clips(), hand(), o);
  EXPECT_EQ(s.primitives.size(), 8u);
  EXPECT_EQ(s.robot_validation.size(), 8u * 2);
  EXPECT_EQ(s.robot_train.size(), 8u * 6);
  EXPECT_EQ(s.robot_held_out.size(), 8u * 3);
  EXPECT_EQ(s.pico.size(), 8u * 10);
  std::set<std::uint64_t> train_seeds, held_seeds;
  std::set<std::string> names;
  const auto seed_of = [](const episode& e) { return std::stoull(e.name.substr(e.name.rfind('/') + 1)); };
  for (const auto& e : s.robot_train) {
    train_seeds.insert(seed_of(e));
    EXPECT_LT(seed_of(e), task_suite_seeds::robot_held_out);
    EXPECT_TRUE(names.insert(e.name).second);
  }
  for (const auto& e : s.robot_held_out) {
    held_seeds.insert(seed_of(e));
    EXPECT_GE(seed_of(e), task_suite_seeds::robot_held_out);
    EXPECT_LT(seed_of(e), task_suite_seeds::pico);
    EXPECT_TRUE(names.insert(e.name).second);
  }
  for (const auto& e : s.pico) {
    EXPECT_GE(seed_of(e), task_suite_seeds::pico);
    EXPECT_LT(seed_of(e), task_suite_seeds::robot_validation);
    EXPECT_TRUE(names.insert(e.name).second);
  }
  for (const auto& e : s.robot_validation) {
    EXPECT_GE(seed_of(e), task_suite_seeds::robot_validation);
    EXPECT_EQ(e.source, s.robot_train.front().source);
    EXPECT_TRUE(names.insert(e.name).second);
  }
  // The validation demonstrations are new variations too (none equals a training or held-out one).
  for (const auto& v : s.robot_validation)
    for (const auto* set : {&s.robot_train, &s.robot_held_out})
      for (const auto& t : *set)
        if (v.text == t.text && v.rows.rows() == t.rows.rows()) {
          EXPECT_GT((v.rows - t.rows).cwiseAbs().maxCoeff(), 1e-3);
        }
  for (auto x : held_seeds) EXPECT_EQ(train_seeds.count(x), 0u);
  // No held-out demonstration equals a training one.
  for (const auto& h : s.robot_held_out)
    for (const auto& t : s.robot_train)
      if (h.text == t.text && h.rows.rows() == t.rows.rows()) {
        EXPECT_GT((h.rows - t.rows).cwiseAbs().maxCoeff(), 1e-3);
      }
  // The pool: the 27 clips minus the 8 source clips, plus the hand episode.
  ASSERT_EQ(s.pool.size(), 27u - 8u + 1u);
  for (const auto& e : s.pool) {
    for (const auto& c : g1_primitive_cuts) EXPECT_NE(e.name, "g1_motions/" + std::string(c.clip));
    EXPECT_TRUE(e.source == "text_body" || e.source == "hand") << e.source;
  }
  EXPECT_EQ(s.pool.back().source, "hand");
  for (const auto& e : s.robot_train) EXPECT_GE(e.frames(), 53 * 9 / 10);
}

TEST(TaskSuite, TailSplitHandComputed) {
  std::vector<episode> eps(2);
  for (int i = 0; i < 2; ++i) {
    eps[std::size_t(i)].name = "c" + std::to_string(i);
    eps[std::size_t(i)].source = "text_body";
    eps[std::size_t(i)].text = "t";
    eps[std::size_t(i)].fps = 20;
    eps[std::size_t(i)].rows.setZero(i == 0 ? 100 : 150, row_dim);
    eps[std::size_t(i)].mask.setZero(i == 0 ? 100 : 150, row_dim);
  }
  const auto s = clip_tail_split(eps, 0.2, 20, 20);
  ASSERT_EQ(s.train.size(), 2u);
  EXPECT_EQ(s.train[0].frames(), 80);   // ⌊0.8 · 100⌋
  EXPECT_EQ(s.train[1].frames(), 120);  // ⌊0.8 · 150⌋
  // clip 0: k = 80 needs rows 81..100 but the last is 99: none; clip 1: k = 120 (140 ≤ 149), not 140 (160 > 149)
  const std::vector<window_ref> want{{1, 120}};
  EXPECT_EQ(s.held_out, want);
  expect_error([&] { clip_tail_split(eps, 0.0); }, "fraction");
}

}  // namespace
