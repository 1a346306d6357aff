// SPDX-License-Identifier: BSD-3-Clause
// The deployment loop closed on a simulated G1 (MuJoCo 2.2.2, pelvis on a weld gantry): chunks of a
// known joint reference -> scheduler (20 Hz) -> bridge -> PD tracker (50 Hz) -> command writer
// (500 Hz) -> the Unitree motor law on MuJoCo's torque motors -> measured state back into the
// tracker and the writer. Must track within a documented bound with no MuJoCo warning.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "wbwam/deploy/chunk_scheduler.hpp"
#include "wbwam/deploy/command_writer.hpp"
#include "wbwam/deploy/mujoco_g1.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;

const std::string mjcf = std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.xml";

// The reference: every joint (SDK index k) swings around the default pose,
// q_ref,k(t) = q_default,k + A·sin(2π f t + 0.3 k)·(1 − e^{−t/τ}) with A = 0.15 rad, f = 0.5 Hz, τ = 0.3 s.
double q_ref(std::size_t k, double t) {
  return g1::default_pose_sdk[k] + 0.15 * std::sin(2 * M_PI * 0.5 * t + 0.3 * double(k)) * (1 - std::exp(-t / 0.3));
}

// Chunk n (1-based) covers t = (n − 1)·1.0 s + 0.05·row: the scheduler switches every 20 rows.
struct reference_source {
  void operator()(std::uint64_t id, chunk_buffer& out) {
    out.setZero();
    for (int row = 0; row < chunk_horizon; ++row) {
      const double t = double(id - 1) * 1.0 + 0.05 * row;
      for (std::size_t i = 0; i < g1::body_dof; ++i) {
        const std::size_t k = std::size_t(g1::isaaclab_from_sdk[i]);
        out(row, int(i)) = float(q_ref(k, t) - g1::default_pose_sdk[k]);  // IsaacLab-order delta
      }
    }
  }
};

TEST(MujocoG1, AdaptationOfThePublishedMjcf) {
  mujoco_g1 sim(mjcf);
  const mjcf_adaptation& a = sim.adaptation();
  EXPECT_EQ(a.removed_attributes, 30);  // 29 actuatorfrcrange + the free joint's actuatorfrclimited
  EXPECT_EQ(a.removed_mesh_assets, 35);
  EXPECT_GT(a.removed_mesh_geoms, 29);
  EXPECT_TRUE(a.removed_meshdir);
  EXPECT_TRUE(a.added_pelvis_weld);
  const mjModel* m = sim.model();
  EXPECT_EQ(m->nmesh, 0);
  EXPECT_EQ(m->nu, 29);
  EXPECT_EQ(m->neq, 1);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.002);
  // The inertias are the MJCF's: the pelvis mass and its diagonal inertia (<inertial> of 'pelvis').
  const int pelvis = mj_name2id(m, mjOBJ_BODY, "pelvis");
  EXPECT_DOUBLE_EQ(m->body_mass[pelvis], 3.813);
  EXPECT_DOUBLE_EQ(m->body_inertia[3 * pelvis + 0], 0.010549);
  const int knee = mj_name2id(m, mjOBJ_BODY, "left_knee_link");
  EXPECT_DOUBLE_EQ(m->body_mass[knee], 1.932);
  for (int g = 0; g < m->ngeom; ++g) EXPECT_NE(m->geom_type[g], mjGEOM_MESH);
}

TEST(MujocoG1, ClosedLoopTracksAKnownReferenceWithoutWarnings) {
  mujoco_g1 sim(mjcf);
  body_vector<double> q0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) q0(Eigen::Index(k)) = q_ref(k, 0.0);
  sim.reset(q0);

  fake_clock clock(0.0);
  reference_source source;
  chunk_scheduler sched(source, clock);
  joint_pd_tracker<double> tracker;
  joint_targets<double> hold;
  hold.q = q0;
  hold.kp = tracker.kp();
  hold.kd = tracker.kd();
  command_writer<double> writer(writer_config::g1_defaults(), hold, sim.state(), 0.0);
  sched.start(false);
  sched.serve_one();  // inference inline: each request is served right after it is made

  motion_chunk<double> motion;
  motion_window<double> window;
  bool have_window = false;
  body_vector<double> last_command = q0;
  double sq_sum = 0, max_err = 0;
  std::array<double, 29> joint_sq{}, joint_max{};
  long samples = 0;
  int torque_clamps = 0;
  const int steps = 1500;  // 3 s of simulated time at 500 Hz
  for (int n = 0; n < steps; ++n) {
    const double t = 0.002 * n;
    clock.set(t);
    const robot_state<double> s = sim.state();
    writer.set_state(s, t);
    if (n % 25 == 0) {  // 20 Hz: the scheduler and the bridge
      const tick_result r = sched.tick();
      sched.serve_one();
      ASSERT_TRUE(r.what == tick_result::kind::row) << "tick " << n / 25;
      if (r.new_chunk) chunk_to_motion(r.chunk->cast<double>(), last_command, motion);
      motion_window_of(motion, r.row, window);
      have_window = true;
    }
    if (n % 10 == 0 && have_window) {  // 50 Hz: the tracker
      joint_targets<double> target;
      tracker.update(window, s, target);
      writer.set_target(target, t);
      last_command = target.q;
    }
    torque_clamps += sim.apply(writer.step(t));
    sim.step();
    if (t >= 0.5) {  // after the start-up transient
      for (std::size_t k = 0; k < g1::body_dof; ++k) {
        // The command runs one 20 Hz row behind the sample time plus the 20 ms interpolation: compare
        // with the reference at the row being executed.
        const double row_time = 0.05 * std::floor(t / 0.05 + 1e-9);
        const double e = sim.state().q(Eigen::Index(k)) - q_ref(k, row_time);
        sq_sum += e * e;
        joint_sq[k] += e * e;
        joint_max[k] = std::max(joint_max[k], std::abs(e));
        max_err = std::max(max_err, std::abs(e));
        ++samples;
      }
    }
  }
  const double rms = std::sqrt(sq_sum / double(samples));
  for (std::size_t k = 0; k < 29; ++k)
    std::printf("  %-28s rms %.4f max %.4f\n", std::string(g1::sdk_joint_names[k]).c_str(),
                std::sqrt(joint_sq[k] / double(samples / 29)), joint_max[k]);
  std::printf("closed loop (3 s, gantry): joint RMS error %.4f rad, max %.4f rad, torque clamps %d\n", rms, max_err,
              torque_clamps);
  EXPECT_EQ(sim.warning_count(), 0);
  EXPECT_FALSE(writer.latched());
  EXPECT_FALSE(sched.faulted());
  // Bounds (docs/deploy.md): with Unitree's example gains and no gravity feed-forward, the waist roll
  // and pitch (kp = 40) sag under the torso's weight; every other joint tracks within 0.15 rad.
  EXPECT_LT(rms, 0.08);
  for (std::size_t k = 0; k < 29; ++k) {
    const bool waist_tilt = k == 13 || k == 14;
    EXPECT_LT(joint_max[k], waist_tilt ? 0.45 : 0.15) << g1::sdk_joint_names[k];
  }
  EXPECT_NEAR(sim.time(), 3.0, 1e-9);
}

TEST(MujocoG1, LinkPositionsAgreeWithTheLibraryFk) {
  // The 13 FK-loss links in the pelvis frame: MuJoCo's body positions of the adapted model against
  // wbwam's compile-time FK of the same joint angles (an independent implementation).
  mujoco_g1 sim(mjcf);
  body_vector<double> q;
  for (std::size_t k = 0; k < g1::body_dof; ++k) q(Eigen::Index(k)) = q_ref(k, 0.37 + 0.11 * double(k)) + 0.1;
  sim.reset(q);
  using Model = wbwam::robots::g1<double>;
  const Model model;
  Model::data_type data(model);
  wbwam::forward_kinematics(model, data, q);
  const mjModel* m = sim.model();
  const mjData* d = sim.data();
  const int pelvis = mj_name2id(m, mjOBJ_BODY, "pelvis");
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Rp(d->xmat + 9 * pelvis);
  const Eigen::Map<const Eigen::Vector3d> pp(d->xpos + 3 * pelvis);
  for (int f : wbwam::robots::g1_fk_loss_frames::ids) {
    const std::string name(wbwam::robots::g1_spec::frames[std::size_t(f)].name);
    const int b = mj_name2id(m, mjOBJ_BODY, name.c_str());
    ASSERT_GE(b, 0) << name;
    const Eigen::Vector3d p_mj = Rp.transpose() * (Eigen::Map<const Eigen::Vector3d>(d->xpos + 3 * b) - pp);
    EXPECT_LT((p_mj - wbwam::frame_pose(model, data, f).p).norm(), 1e-5) << name;
  }
}

TEST(MujocoG1, NonFiniteTargetNeverReachesTheSimulator) {
  mujoco_g1 sim(mjcf);
  const body_vector<double> q0 = g1::default_pose_sdk_vector<double>();
  sim.reset(q0);
  joint_targets<double> hold;
  hold.q = q0;
  hold.kp.setConstant(40);
  hold.kd.setConstant(1);
  command_writer<double> writer(writer_config::g1_defaults(), hold, sim.state(), 0.0);
  for (int n = 0; n < 200; ++n) {
    const double t = 0.002 * n;
    writer.set_state(sim.state(), t);
    if (n == 50) {
      joint_targets<double> bad = hold;
      bad.q(4) = NAN;
      writer.set_target(bad, t);
    } else if (n % 10 == 0) {
      writer.set_target(hold, t);
    }
    sim.apply(writer.step(t));
    sim.step();
  }
  EXPECT_TRUE(writer.latched());
  EXPECT_EQ(sim.warning_count(), 0);  // MuJoCo would only warn (mjWARN_BADCTRL) on a NaN control
  EXPECT_TRUE(sim.state().q.allFinite());
  EXPECT_LT((sim.state().q - q0).cwiseAbs().maxCoeff(), 0.3);  // the waist sag under kp × 0.5 (docs/deploy.md)
}

}  // namespace
