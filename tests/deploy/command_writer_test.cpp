// SPDX-License-Identifier: BSD-3-Clause
// The 500 Hz command writer: every safety latch and the re-arm on synthetic streams (fake time),
// interpolation, limits, the LowCmd_ frame and its CRC, no allocation.
#include <cmath>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/command_writer.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;
using Targets = joint_targets<double>;
using State = robot_state<double>;

Targets pose_targets(const body_vector<double>& q) {
  Targets t;
  t.q = q;
  for (int k = 0; k < 29; ++k) {
    t.kp(k) = unitree_g1_example_kp[std::size_t(k)];
    t.kd(k) = unitree_g1_example_kd[std::size_t(k)];
  }
  return t;
}

State standing() {
  State s;
  s.q = g1::default_pose_sdk_vector<double>();
  return s;
}

struct CommandWriter : ::testing::Test {
  writer_config cfg = writer_config::g1_defaults();
  State s0 = standing();
  Targets t0 = pose_targets(s0.q);
  command_writer<double> w{cfg, t0, s0, 0.0};
  // Steps from t to t_end at 2 ms, feeding a fresh state every step.
  double run(double t, double t_end, bool feed_state = true) {
    for (; t < t_end - 1e-12; t += 0.002) {
      if (feed_state) w.set_state(s0, t);
      w.step(t);
    }
    return t;
  }
};

TEST_F(CommandWriter, DefaultsAreTheG1UrdfAndTheReferenceFigures) {
  // left_hip_pitch_joint: -2.5307 .. 2.8798 rad, 32 rad/s (data/robots/g1/g1_29dof_rev_1_0.urdf).
  EXPECT_DOUBLE_EQ(cfg.lower[0], -2.5307);
  EXPECT_DOUBLE_EQ(cfg.upper[0], 2.8798);
  EXPECT_DOUBLE_EQ(cfg.max_step[0], 32 * 0.002);
  EXPECT_DOUBLE_EQ(cfg.command_timeout, 0.2);
  EXPECT_DOUBLE_EQ(cfg.state_late, 0.05);
  EXPECT_DOUBLE_EQ(cfg.state_absent, 0.5);
  EXPECT_DOUBLE_EQ(cfg.safe_kd_scale * cfg.safe_kd_scale, 0.5);
}

TEST_F(CommandWriter, InterpolatesOverTwentyMilliseconds) {
  Targets t1 = t0;
  t1.q(15) += 0.05;  // left shoulder pitch, well within the 0.3 rad/step... limit (37 rad/s URDF)
  w.set_state(s0, 0.002);
  w.set_target(t1, 0.002);
  for (int i = 0; i <= 12; ++i) {
    const double t = 0.002 + 0.002 * i;
    w.set_state(s0, t);
    const unitree::low_cmd& f = w.step(t);
    const double alpha = std::min(1.0, 0.002 * i / 0.02);
    EXPECT_NEAR(f.motor[15].q, float(t0.q(15) + alpha * 0.05), 1e-6) << i;
    EXPECT_NEAR(f.motor[3].q, float(t0.q(3)), 1e-7);
  }
  EXPECT_FALSE(w.latched());
}

TEST_F(CommandWriter, FrameLayoutSlotsGainsAndCrc) {
  w.set_state(s0, 0.002);
  const unitree::low_cmd& f = w.step(0.002);
  EXPECT_EQ(f.mode_machine, 5);
  EXPECT_EQ(f.mode_pr, 0);
  for (std::size_t k = 0; k < 29; ++k) {
    EXPECT_EQ(f.motor[k].mode, 1);
    EXPECT_EQ(f.motor[k].kp, float(unitree_g1_example_kp[k]));
  }
  for (std::size_t k = 29; k < 35; ++k) {
    EXPECT_EQ(f.motor[k].mode, 0);
    EXPECT_EQ(f.motor[k].kp, 0.0f);
  }
  EXPECT_EQ(f.crc, unitree::compute_crc(f));
}

TEST(UnitreeLowCmd, CrcOfAKnownFrame) {
  // Expected value computed independently with Python's struct (the unitree_sdk2_python packing)
  // and the SDK's bitwise algorithm:
  //   import struct
  //   Kp=[60,60,60,100,40,40]*2+[60,40,40]+[40]*14; Kd=[1,1,1,2,1,1]*2+[1]*17
  //   v=[0,5]
  //   for i in range(35):
  //     v += [1,i*0.01,-0.5+i*0.03,0.25*i,Kp[i],Kd[i],0] if i<29 else [0,0.,0.,0.,0.,0.,0]
  //   b=struct.pack('<BB2x'+'B3x5fI'*35+'4I'+'I',*(v+[0,0,0,0,0]))      # 1004 bytes
  //   w=[struct.unpack_from('<I',b,4*i)[0] for i in range(250)]
  //   c=0xFFFFFFFF
  //   for d in w:
  //     for k in range(31,-1,-1):
  //       c=((c<<1)&0xFFFFFFFF)^(0x04c11db7 if c&0x80000000 else 0)
  //       if (d>>k)&1: c^=0x04c11db7
  //   print(hex(c))                                                        # 0x8134b11d
  unitree::low_cmd f;
  f.mode_pr = 0;
  f.mode_machine = 5;
  for (std::size_t i = 0; i < 29; ++i)
    f.motor[i] = {1, float(i * 0.01), float(-0.5 + i * 0.03), float(0.25 * double(i)), float(unitree_g1_example_kp[i]),
                  float(unitree_g1_example_kd[i]), 0};
  EXPECT_EQ(unitree::compute_crc(f), 0x8134b11du);
  // The byte image: mode_pr, mode_machine, 2 padding bytes, then motor 0 = mode 1, 3 padding, q = 0.0f,
  // dq = -0.5f (0xbf000000), tau = 0, kp = 60.0f (0x42700000), kd = 1.0f (0x3f800000), reserve 0.
  std::array<std::uint8_t, unitree::low_cmd_bytes> bytes;
  unitree::pack(f, bytes);
  const std::array<std::uint8_t, 32> head{0x00, 0x05, 0, 0, 0x01, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xbf,
                                          0,    0,    0, 0, 0,    0, 0x70, 0x42, 0, 0, 0x80, 0x3f, 0, 0, 0, 0};
  for (std::size_t i = 0; i < head.size(); ++i) EXPECT_EQ(bytes[i], head[i]) << i;
  // Known vectors of the same algorithm (same Python loop): 250 zero words, one word 1, two words.
  const std::array<std::uint32_t, 250> zeros{};
  EXPECT_EQ(unitree::crc32_unitree(zeros.data(), zeros.size()), 0xfe172f9fu);
  const std::uint32_t one = 1, two[2] = {0x12345678u, 0x9abcdef0u};
  EXPECT_EQ(unitree::crc32_unitree(&one, 1), 0xc3c5c0ccu);
  EXPECT_EQ(unitree::crc32_unitree(two, 2), 0x7d24a31bu);
  // The crc field itself is not covered.
  f.crc = 0xdeadbeef;
  EXPECT_EQ(unitree::compute_crc(f), 0x8134b11du);
  f.motor[34].reserve = 1;
  EXPECT_NE(unitree::compute_crc(f), 0x8134b11du);
}

TEST_F(CommandWriter, NonFiniteTargetLatchesAndSafeStopLowersGains) {
  double t = run(0.0, 0.1);
  Targets bad = t0;
  bad.q(7) = NAN;
  w.set_target(bad, t);
  EXPECT_TRUE(w.latched());
  EXPECT_EQ(w.faults() & fault_non_finite_target, fault_non_finite_target);
  w.set_state(s0, t);
  const unitree::low_cmd& f = w.step(t);
  for (std::size_t k = 0; k < 29; ++k) {
    EXPECT_FLOAT_EQ(f.motor[k].kp, float(unitree_g1_example_kp[k] * 0.5));
    EXPECT_FLOAT_EQ(f.motor[k].kd, float(unitree_g1_example_kd[k] * std::sqrt(0.5)));
    EXPECT_EQ(f.motor[k].dq, 0.0f);
    EXPECT_TRUE(std::isfinite(f.motor[k].q));
  }
  EXPECT_EQ(f.crc, unitree::compute_crc(f));
  // Still latched long after, with fresh good targets: only rearm releases it.
  for (int i = 0; i < 20; ++i, t += 0.002) {
    w.set_state(s0, t);
    w.set_target(t0, t);
    w.step(t);
  }
  EXPECT_TRUE(w.latched());
  EXPECT_TRUE(w.rearm(t));
  EXPECT_FALSE(w.latched());
  EXPECT_EQ(w.events().rearms, 1u);
  w.set_state(s0, t);
  EXPECT_FLOAT_EQ(w.step(t).motor[3].kp, 100.0f);
}

TEST_F(CommandWriter, NegativeGainAndNonFiniteStateLatch) {
  Targets bad = t0;
  bad.kd(2) = -1;
  w.set_target(bad, 0.01);
  EXPECT_EQ(w.faults(), std::uint32_t(fault_non_finite_target));
  command_writer<double> w2(cfg, t0, s0, 0.0);
  State s = s0;
  s.gravity(1) = INFINITY;
  w2.set_state(s, 0.01);
  EXPECT_EQ(w2.faults(), std::uint32_t(fault_non_finite_state));
}

TEST_F(CommandWriter, CommandTimeoutAt200ms) {
  // A stall of 0.19 s is tolerated; 0.21 s latches (ecosystem-reliability.md B2).
  w.set_target(t0, 0.0);
  run(0.0, 0.19);
  EXPECT_FALSE(w.latched());
  run(0.19, 0.21);
  EXPECT_TRUE(w.latched());
  EXPECT_EQ(w.faults(), std::uint32_t(fault_command_timeout));
  EXPECT_EQ(w.events().command_timeouts, 1u);
  // rearm needs a target newer than the latch.
  EXPECT_FALSE(w.rearm(0.212));
  EXPECT_EQ(w.events().rejected_rearms, 1u);
  w.set_target(t0, 0.214);
  w.set_state(s0, 0.214);
  EXPECT_TRUE(w.rearm(0.214));
}

TEST_F(CommandWriter, LateStateHoldsAbsentStateLatches) {
  Targets t1 = t0;
  t1.q(18) += 0.2;  // left elbow
  w.set_state(s0, 0.0);
  w.set_target(t1, 0.0);
  double t = 0.002;
  for (; t < 0.0505; t += 0.002) {  // state stops at t = 0: late after 50 ms
    w.set_target(t1, t);
  }
  // No step ran yet; now step at 0.052 s with the state 52 ms old: held at the initial pose.
  const float held = w.step(0.052).motor[18].q;
  EXPECT_FLOAT_EQ(held, float(t0.q(18)));
  EXPECT_EQ(w.events().state_late_steps, 1u);
  EXPECT_FALSE(w.latched());
  // Fresh state: it moves again.
  w.set_state(s0, 0.054);
  w.set_target(t1, 0.054);
  EXPECT_GT(w.step(0.056).motor[18].q, held);
  // Then the state goes absent: 500 ms later it latches (the target keeps coming).
  for (t = 0.058; t < 0.560; t += 0.002) {
    w.set_target(t1, t);
    w.step(t);
  }
  EXPECT_TRUE(w.latched());
  EXPECT_EQ(w.faults(), std::uint32_t(fault_state_absent));
  EXPECT_FALSE(w.rearm(t));  // the state is still stale
  w.set_state(s0, t);
  w.set_target(t1, t);
  EXPECT_TRUE(w.rearm(t));
}

TEST_F(CommandWriter, ClampsToJointLimitsAndLimitsTheStep) {
  Targets t1 = t0;
  t1.q(3) = 10.0;  // left knee, upper 2.8798
  w.set_state(s0, 0.0);
  w.set_target(t1, 0.0);
  double t = 0.002;
  double previous = t0.q(3);
  for (int i = 0; i < 200; ++i, t += 0.002) {
    w.set_state(s0, t);
    if (i % 10 == 9) w.set_target(t1, t);
    const double q = w.step(t).motor[3].q;
    EXPECT_LE(q - previous, cfg.max_step[3] + 1e-6) << i;  // 20 rad/s · 2 ms = 0.04 rad
    EXPECT_LE(q, cfg.upper[3] + 1e-6);
    previous = q;
  }
  EXPECT_NEAR(previous, cfg.upper[3], 1e-6);
  EXPECT_GT(w.events().step_limits, 0u);
  EXPECT_GT(w.events().position_clamps, 0u);
  EXPECT_FALSE(w.latched());
}

TEST_F(CommandWriter, ExternalFaultLatches) {
  w.raise_fault(fault_external, 0.01);
  EXPECT_TRUE(w.latched());
  EXPECT_EQ(w.events().latches, 1u);
}

TEST_F(CommandWriter, NoAllocationInTheStepPath) {
  Targets t1 = t0;
  t1.q(20) += 0.1;
  double t = 0.0;
  const long n = wbwam::test::allocations_during([&] {
    for (int i = 0; i < 1000; ++i, t += 0.002) {
      w.set_state(s0, t);
      if (i % 10 == 0) w.set_target(t1, t);
      w.step(t);
    }
    Targets bad = t1;
    bad.tau(0) = NAN;
    w.set_target(bad, t);
    w.step(t);
    w.set_target(t1, t + 0.002);
    w.set_state(s0, t + 0.002);
    w.rearm(t + 0.002);
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(w.events().rearms, 1u);
}

}  // namespace
