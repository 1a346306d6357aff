// SPDX-License-Identifier: BSD-3-Clause
// Forward kinematics against the reference values of robot-models.md §9 (two independent
// implementations there: a pure-Python FK and urdfdom + KDL), written into this file to the
// printed 6 digits. Poses are in the pelvis (G1) or palm (Wuji) frame; quaternions are (w, x, y, z), w >= 0.
#include <gtest/gtest.h>

#include <string>

#include <Eigen/LU>

#include "kinematics_test_support.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace {
using kin_test::expect_poses;
using kin_test::ref_pose;

// robot-models.md §9: G1 g1_29dof_rev_1_0.urdf, q = 0
const ref_pose g1_rev_1_0_q0[] = {
    {"left_hip_roll_link", 0.000000, 0.116452, -0.133165, 0.996179, 0.000000, -0.087339, 0.000000},
    {"left_knee_link", -0.000002, 0.118601, -0.439296, 1.000000, 0.000000, 0.000000, 0.000000},
    {"left_ankle_roll_link", -0.000002, 0.118506, -0.756864, 1.000000, 0.000000, 0.000000, 0.000000},
    {"right_hip_roll_link", 0.000000, -0.116452, -0.133165, 0.996179, 0.000000, -0.087339, 0.000000},
    {"right_knee_link", -0.000002, -0.118601, -0.439296, 1.000000, 0.000000, 0.000000, 0.000000},
    {"right_ankle_roll_link", -0.000002, -0.118506, -0.756864, 1.000000, 0.000000, 0.000000, 0.000000},
    {"torso_link", -0.003964, 0.000000, 0.044000, 1.000000, 0.000000, 0.000000, 0.000000},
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

// robot-models.md §9: G1 g1_29dof_rev_1_0.urdf, q = 0.1 for all 29 joints
const ref_pose g1_rev_1_0_q01[] = {
    {"left_hip_roll_link", -0.003041, 0.116452, -0.133013, 0.998050, 0.049944, -0.037394, 0.001871},
    {"left_knee_link", -0.033500, 0.140900, -0.436664, 0.992768, 0.040469, 0.097099, 0.057841},
    {"left_ankle_roll_link", -0.097892, 0.162536, -0.746797, 0.983566, 0.086794, 0.149400, 0.052390},
    {"right_hip_roll_link", -0.003041, -0.116452, -0.133013, 0.998050, 0.049944, -0.037394, 0.001871},
    {"right_knee_link", -0.033040, -0.096259, -0.437058, 0.992768, 0.040469, 0.097099, 0.057841},
    {"right_ankle_roll_link", -0.097453, -0.074436, -0.747173, 0.983566, 0.086794, 0.149400, 0.052390},
    {"torso_link", -0.003944, -0.000396, 0.044000, 0.996131, 0.047360, 0.052349, 0.052349},
    {"left_shoulder_roll_link", 0.011420, 0.117251, 0.300360, 0.988136, 0.095040, 0.102805, 0.063128},
    {"left_elbow_link", -0.013686, 0.159252, 0.122411, 0.977623, 0.094315, 0.146971, 0.117296},
    {"left_wrist_yaw_link", 0.152106, 0.210917, 0.060501, 0.955802, 0.147266, 0.193905, 0.164792},
    {"right_shoulder_roll_link", 0.039340, -0.161021, 0.272299, 0.989645, 0.093612, 0.102734, 0.035844},
    {"right_elbow_link", 0.016324, -0.131488, 0.091693, 0.980490, 0.094245, 0.147115, 0.090083},
    {"right_wrist_yaw_link", 0.184919, -0.093003, 0.027815, 0.960079, 0.148643, 0.192763, 0.137825},
    {"left_rubber_hand", 0.187458, 0.229068, 0.048169, 0.955802, 0.147266, 0.193905, 0.164792},
    {"right_rubber_hand", 0.222381, -0.082396, 0.013140, 0.960079, 0.148643, 0.192763, 0.137825},
    {"imu_in_torso", -0.026717, -0.020085, 0.194155, 0.996131, 0.047360, 0.052349, 0.052349},
};

// robot-models.md §9: Wuji right hand, palm frame, q = 0
const ref_pose wuji_right_q0[] = {
    {"right_finger1_tip_link", 0.010557, 0.125408, 0.065890, 0.765961, -0.534905, -0.210025, -0.288218},
    {"right_finger2_tip_link", -0.014053, 0.042998, 0.194582, 0.991674, -0.058826, -0.029283, -0.110747},
    {"right_finger3_tip_link", -0.023094, 0.007461, 0.192653, 0.999048, -0.000007, -0.043619, 0.000156},
    {"right_finger4_tip_link", -0.019423, -0.023656, 0.187162, 0.997792, 0.046107, -0.040582, 0.025266},
    {"right_finger5_tip_link", -0.011984, -0.055644, 0.175416, 0.990880, 0.099322, -0.038312, 0.082603},
};

// robot-models.md §9: Wuji right hand, q = 0.2 for all 20 joints
const ref_pose wuji_right_q02[] = {
    {"right_finger1_tip_link", 0.031986, 0.102167, 0.098943, 0.823517, -0.349287, 0.002060, -0.447006},
    {"right_finger2_tip_link", 0.025591, 0.052938, 0.186326, 0.944315, -0.121598, 0.274151, -0.135367},
    {"right_finger3_tip_link", 0.013393, 0.026854, 0.187064, 0.962490, -0.098884, 0.252259, -0.014150},
    {"right_finger4_tip_link", 0.015919, -0.001884, 0.183220, 0.965235, -0.062337, 0.252742, 0.023591},
    {"right_finger5_tip_link", 0.020487, -0.029533, 0.173867, 0.963857, -0.027947, 0.247701, 0.094035},
};

// robot-models.md §9: Wuji left hand, q = 0
const ref_pose wuji_left_q0[] = {
    {"left_finger1_tip_link", 0.010557, -0.125409, 0.065891, 0.765969, 0.534909, -0.210010, 0.288201},
    {"left_finger2_tip_link", -0.014057, -0.042988, 0.194583, 0.991674, 0.058826, -0.029283, 0.110747},
    {"left_finger3_tip_link", -0.023095, -0.007457, 0.192653, 0.999048, 0.000007, -0.043619, -0.000157},
    {"left_finger4_tip_link", -0.019414, 0.023649, 0.187163, 0.997792, -0.046107, -0.040582, -0.025267},
    {"left_finger5_tip_link", -0.011988, 0.055657, 0.175413, 0.990880, -0.099322, -0.038312, -0.082603},
};

// robot-models.md §9: Wuji left hand, q = 0.2
const ref_pose wuji_left_q02[] = {
    {"left_finger1_tip_link", 0.031987, -0.102167, 0.098943, 0.823523, 0.349292, 0.002074, 0.446990},
    {"left_finger2_tip_link", 0.016951, -0.015391, 0.190595, 0.958201, -0.074840, 0.253374, 0.109784},
    {"left_finger3_tip_link", 0.013414, 0.011903, 0.187065, 0.962480, -0.098727, 0.252343, -0.014431},
    {"left_finger4_tip_link", 0.018036, 0.040415, 0.179727, 0.955563, -0.135083, 0.256895, -0.051546},
    {"left_finger5_tip_link", 0.027133, 0.067004, 0.166486, 0.942470, -0.168142, 0.262184, -0.121402},
};


TEST(KinematicsReference, G1Rev10AtZero) { expect_poses(wbwam::robots::g1<double>(), 0.0, g1_rev_1_0_q0, "g1 q=0"); }
TEST(KinematicsReference, G1Rev10AtPointOne) { expect_poses(wbwam::robots::g1<double>(), 0.1, g1_rev_1_0_q01, "g1 q=0.1"); }
TEST(KinematicsReference, WujiRightAtZero) { expect_poses(wbwam::robots::wuji_hand_right<double>(), 0.0, wuji_right_q0, "right q=0"); }
TEST(KinematicsReference, WujiRightAtPointTwo) { expect_poses(wbwam::robots::wuji_hand_right<double>(), 0.2, wuji_right_q02, "right q=0.2"); }
TEST(KinematicsReference, WujiLeftAtZero) { expect_poses(wbwam::robots::wuji_hand_left<double>(), 0.0, wuji_left_q0, "left q=0"); }
TEST(KinematicsReference, WujiLeftAtPointTwo) { expect_poses(wbwam::robots::wuji_hand_left<double>(), 0.2, wuji_left_q02, "left q=0.2"); }

// The 13-link restricted evaluation gives the same poses as the full one, and the full one the
// §9 values, so both are pinned to the reference.
TEST(KinematicsReference, G1FkLossFramesOnly) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type full(model), part(model);
  const Eigen::Matrix<double, 29, 1> q = Eigen::Matrix<double, 29, 1>::Constant(0.1);
  wbwam::forward_kinematics(model, full, q);
  wbwam::forward_kinematics(model, part, q, wbwam::robots::g1_fk_loss_frames{});
  for (int f : wbwam::robots::g1_fk_loss_frames::ids) {
    EXPECT_EQ(part.X_root_frame[std::size_t(f)].p, full.X_root_frame[std::size_t(f)].p) << model.frame_name(f);
    EXPECT_EQ(part.X_root_frame[std::size_t(f)].R, full.X_root_frame[std::size_t(f)].R) << model.frame_name(f);
  }
  // Every body is needed by the 13 links (the arms end at wrist yaw, the legs at ankle roll).
  int needed = 0;
  for (bool b : wbwam::robots::g1_fk_loss_frames::bodies) needed += b;
  EXPECT_EQ(needed, 29);
}

TEST(KinematicsReference, RotationsAreOrthonormal) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  wbwam::pcg32 g(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = kin_test::random_configuration(model, g);
    wbwam::forward_kinematics(model, data, q);
    for (int f = 0; f < model.n_frames(); ++f) {
      const Eigen::Matrix3d& R = data.X_root_frame[std::size_t(f)].R;
      EXPECT_LT(kin_test::max_abs_diff(Eigen::Matrix3d(R.transpose() * R), Eigen::Matrix3d::Identity()), 1e-14) << model.frame_name(f);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-14) << model.frame_name(f);
    }
  }
}

}  // namespace
