// SPDX-License-Identifier: BSD-3-Clause
// G1 variants are one generator run away: the build generates g1_29dof_mode_15, g1_29dof (mode 2)
// and g1_29dof_lock_waist_rev_1_0 headers from the shipped URDFs (tests/kinematics/CMakeLists.txt)
// and this test uses them against robot-models.md §9 and against the default model.
#include <gtest/gtest.h>

#include <string>

#include "kinematics_test_support.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/g1_29dof.hpp"
#include "wbwam/robots/g1_29dof_lock_waist_rev_1_0.hpp"
#include "wbwam/robots/g1_29dof_mode_15.hpp"

namespace {
using kin_test::expect_poses;
using kin_test::ref_pose;

// robot-models.md §9: G1 g1_29dof.urdf (deprecated mode 2), q = 0
const ref_pose g1_mode2_q0[] = {
    {"left_hip_roll_link", 0.000000, 0.116452, -0.133165, 0.996179, 0.000000, -0.087339, 0.000000},
    {"left_knee_link", -0.000002, 0.118601, -0.439296, 1.000000, 0.000000, 0.000000, 0.000000},
    {"left_ankle_roll_link", -0.000002, 0.118506, -0.756864, 1.000000, 0.000000, 0.000000, 0.000000},
    {"right_hip_roll_link", 0.000000, -0.116452, -0.133165, 0.996179, 0.000000, -0.087339, 0.000000},
    {"right_knee_link", -0.000002, -0.118601, -0.439296, 1.000000, 0.000000, 0.000000, 0.000000},
    {"right_ankle_roll_link", -0.000002, -0.118506, -0.756864, 1.000000, 0.000000, 0.000000, 0.000000},
    {"torso_link", -0.003964, 0.000000, 0.054000, 1.000000, 0.000000, 0.000000, 0.000000},
    {"left_shoulder_roll_link", 0.000000, 0.140560, 0.288961, 1.000000, 0.000030, 0.000027, -0.000096},
    {"left_elbow_link", 0.015774, 0.146808, 0.105243, 1.000000, 0.000030, 0.000027, -0.000096},
    {"left_wrist_yaw_link", 0.199774, 0.148662, 0.095233, 1.000000, 0.000030, 0.000027, -0.000096},
    {"right_shoulder_roll_link", 0.000000, -0.140550, 0.288961, 1.000000, -0.000030, 0.000027, 0.000096},
    {"right_elbow_link", 0.015774, -0.146798, 0.105243, 1.000000, -0.000030, 0.000027, 0.000096},
    {"right_wrist_yaw_link", 0.199774, -0.148652, 0.095233, 1.000000, -0.000030, 0.000027, 0.000096},
    {"left_rubber_hand", 0.241275, 0.151654, 0.095231, 1.000000, 0.000030, 0.000027, -0.000096},
    {"right_rubber_hand", 0.241275, -0.151644, 0.095231, 1.000000, -0.000030, 0.000027, 0.000096},
    {"imu_in_torso", -0.043554, -0.002240, 0.191920, 1.000000, 0.000000, 0.000000, 0.000000},
};

// robot-models.md §9: G1 g1_29dof.urdf, q = 0.1
const ref_pose g1_mode2_q01[] = {
    {"left_hip_roll_link", -0.003041, 0.116452, -0.133013, 0.998050, 0.049944, -0.037394, 0.001871},
    {"left_knee_link", -0.033500, 0.140900, -0.436664, 0.992768, 0.040469, 0.097099, 0.057841},
    {"left_ankle_roll_link", -0.097892, 0.162536, -0.746797, 0.983566, 0.086794, 0.149400, 0.052390},
    {"right_hip_roll_link", -0.003041, -0.116452, -0.133013, 0.998050, 0.049944, -0.037394, 0.001871},
    {"right_knee_link", -0.033040, -0.096259, -0.437058, 0.992768, 0.040469, 0.097099, 0.057841},
    {"right_ankle_roll_link", -0.097453, -0.074436, -0.747173, 0.983566, 0.086794, 0.149400, 0.052390},
    {"torso_link", -0.003754, -0.002283, 0.053905, 0.996131, 0.047360, 0.052349, 0.052349},
    {"left_shoulder_roll_link", 0.010517, 0.116253, 0.300365, 0.988136, 0.095040, 0.102805, 0.063128},
    {"left_elbow_link", -0.014589, 0.158253, 0.122416, 0.977623, 0.094315, 0.146971, 0.117296},
    {"left_wrist_yaw_link", 0.151203, 0.209919, 0.060506, 0.955802, 0.147266, 0.193905, 0.164792},
    {"right_shoulder_roll_link", 0.038437, -0.162019, 0.272304, 0.989645, 0.093612, 0.102734, 0.035844},
    {"right_elbow_link", 0.015421, -0.132487, 0.091698, 0.980490, 0.094245, 0.147115, 0.090083},
    {"right_wrist_yaw_link", 0.184016, -0.094002, 0.027820, 0.960079, 0.148643, 0.192763, 0.137825},
    {"left_rubber_hand", 0.186555, 0.228069, 0.048174, 0.955802, 0.147266, 0.193905, 0.164792},
    {"right_rubber_hand", 0.221477, -0.083394, 0.013144, 0.960079, 0.148643, 0.192763, 0.137825},
    {"imu_in_torso", -0.027620, -0.021083, 0.194160, 0.996131, 0.047360, 0.052349, 0.052349},
};

// robot-models.md §9: G1 g1_29dof_mode_15.urdf, q = 0 (differs from rev_1_0 only beyond the wrist pitch: +5 mm along x)
const ref_pose g1_mode_15_q0[] = {
    {"left_hip_roll_link", 0.000000, 0.116452, -0.133165, 0.996179, 0.000000, -0.087339, 0.000000},
    {"left_knee_link", -0.000002, 0.118601, -0.439296, 1.000000, 0.000000, 0.000000, 0.000000},
    {"left_ankle_roll_link", -0.000002, 0.118506, -0.756864, 1.000000, 0.000000, 0.000000, 0.000000},
    {"right_hip_roll_link", 0.000000, -0.116452, -0.133165, 0.996179, 0.000000, -0.087339, 0.000000},
    {"right_knee_link", -0.000002, -0.118601, -0.439296, 1.000000, 0.000000, 0.000000, 0.000000},
    {"right_ankle_roll_link", -0.000002, -0.118506, -0.756864, 1.000000, 0.000000, 0.000000, 0.000000},
    {"torso_link", -0.003964, 0.000000, 0.044000, 1.000000, 0.000000, 0.000000, 0.000000},
    {"left_shoulder_roll_link", 0.000000, 0.140560, 0.288961, 1.000000, 0.000030, 0.000027, -0.000096},
    {"left_elbow_link", 0.015774, 0.146808, 0.105243, 1.000000, 0.000030, 0.000027, -0.000096},
    {"left_wrist_yaw_link", 0.204774, 0.148661, 0.095233, 1.000000, 0.000030, 0.000027, -0.000096},
    {"right_shoulder_roll_link", 0.000000, -0.140550, 0.288961, 1.000000, -0.000030, 0.000027, 0.000096},
    {"right_elbow_link", 0.015774, -0.146798, 0.105243, 1.000000, -0.000030, 0.000027, 0.000096},
    {"right_wrist_yaw_link", 0.204774, -0.148651, 0.095233, 1.000000, -0.000030, 0.000027, 0.000096},
    {"left_rubber_hand", 0.246275, 0.151653, 0.095230, 1.000000, 0.000030, 0.000027, -0.000096},
    {"right_rubber_hand", 0.246275, -0.151643, 0.095230, 1.000000, -0.000030, 0.000027, 0.000096},
    {"imu_in_torso", -0.043554, -0.002240, 0.191920, 1.000000, 0.000000, 0.000000, 0.000000},
};


TEST(KinematicsVariants, Mode15AtZero) { expect_poses(wbwam::robots::g1_29dof_mode_15<double>(), 0.0, g1_mode_15_q0, "g1_29dof_mode_15"); }
TEST(KinematicsVariants, Mode2AtZero) { expect_poses(wbwam::robots::g1_29dof<double>(), 0.0, g1_mode2_q0, "g1_29dof"); }
TEST(KinematicsVariants, Mode2AtPointOne) { expect_poses(wbwam::robots::g1_29dof<double>(), 0.1, g1_mode2_q01, "g1_29dof"); }

// The waist-locked file has the same origins as rev_1_0 with waist roll/pitch fixed: its FK at any
// 27-joint q equals the default model's with those two joints at 0. The two waist links and the
// torso become frames on the waist-yaw body.
TEST(KinematicsVariants, LockWaistEqualsDefaultWithWaistAtZero) {
  const wbwam::robots::g1_29dof_lock_waist_rev_1_0<double> locked;
  const wbwam::robots::g1<double> full;
  static_assert(decltype(locked)::nq() == 27 && decltype(locked)::n_frames() == 39);
  EXPECT_EQ(locked.frame_body(locked.frame_id("torso_link")), locked.joint_index("waist_yaw_joint"));
  decltype(locked)::data_type dl(locked);
  decltype(full)::data_type df(full);
  wbwam::pcg32 g(31);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::VectorXd ql = kin_test::random_configuration(locked, g);
    Eigen::Matrix<double, 29, 1> qf = Eigen::Matrix<double, 29, 1>::Zero();
    for (int j = 0; j < locked.nq(); ++j) qf(full.joint_index(locked.joint_name(j))) = ql(j);
    wbwam::forward_kinematics(locked, dl, ql);
    wbwam::forward_kinematics(full, df, qf);
    for (int f = 0; f < locked.n_frames(); ++f) {
      const auto& a = dl.X_root_frame[std::size_t(f)];
      const auto& b = df.X_root_frame[std::size_t(full.frame_id(locked.frame_name(f)))];
      EXPECT_LT(kin_test::max_abs_diff(a.p, b.p), 1e-14) << locked.frame_name(f);
      EXPECT_LT(kin_test::max_abs_diff(a.R, b.R), 1e-14) << locked.frame_name(f);
    }
  }
}

}  // namespace
