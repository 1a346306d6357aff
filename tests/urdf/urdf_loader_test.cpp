// SPDX-License-Identifier: BSD-3-Clause
// The real robot files parse, with joints in URDF document order and the values of
// robot-models.md §3/§6 (copied into this file as the independent reference).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "wbwam/io/urdf.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace {

const std::string data_dir = WBWAM_DATA_DIR;

std::vector<std::string> moving_joints(const wbwam::robot_description& d) {
  std::vector<std::string> out;
  for (const auto& j : d.joints)
    if (j.kind != wbwam::joint_kind::fixed) out.push_back(j.name);
  return out;
}

const wbwam::joint_description& joint(const wbwam::robot_description& d, const std::string& name) {
  for (const auto& j : d.joints)
    if (j.name == name) return j;
  throw std::runtime_error("no joint " + name);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// R = Rz(y) Ry(p) Rx(r), written out independently of the loader.
std::array<double, 9> rpy_matrix(const std::array<double, 3>& rpy) {
  const double cr = std::cos(rpy[0]), sr = std::sin(rpy[0]), cp = std::cos(rpy[1]), sp = std::sin(rpy[1]),
               cy = std::cos(rpy[2]), sy = std::sin(rpy[2]);
  return {cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
          sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
          -sp,     cp * sr,                cp * cr};
}

void expect_same_rotation(const std::array<double, 3>& got, const std::array<double, 3>& want) {
  const auto a = rpy_matrix(got), b = rpy_matrix(want);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(a[std::size_t(k)], b[std::size_t(k)], 1e-14) << "entry " << k;
}

TEST(UrdfLoader, G1Rev10JointOrderIsTheSdkOrder) {
  const std::string path = data_dir + "/robots/g1/g1_29dof_rev_1_0.urdf";
  ASSERT_NE(slurp(path).find("\r\n"), std::string::npos) << "the Unitree URDF is expected to have CRLF endings";
  const wbwam::robot_description d = wbwam::load_urdf_file(path);
  EXPECT_EQ(d.name, "g1_29dof_rev_1_0");
  EXPECT_EQ(d.root_link, "pelvis");
  EXPECT_EQ(d.links.size(), 39u);
  EXPECT_EQ(d.joints.size(), 38u);
  const auto moving = moving_joints(d);
  ASSERT_EQ(moving.size(), wbwam::g1::body_dof);
  for (std::size_t k = 0; k < wbwam::g1::body_dof; ++k)
    EXPECT_EQ(moving[k], wbwam::g1::sdk_joint_names[k]) << "SDK index " << k;
  // Document order, including the fixed joints: the file starts with the pelvis contour and ends
  // with the right palm; urdfdom's alphabetical order would start with d435_joint.
  EXPECT_EQ(d.joints.front().name, "pelvis_contour_joint");
  EXPECT_EQ(d.joints.back().name, "right_hand_palm_joint");
  EXPECT_EQ(d.links.front().name, "pelvis");
  EXPECT_TRUE(d.links.front().has_inertial);
  EXPECT_DOUBLE_EQ(d.links.front().mass, 3.813);
}

TEST(UrdfLoader, G1Rev10Values) {
  const auto d = wbwam::load_urdf_file(data_dir + "/robots/g1/g1_29dof_rev_1_0.urdf");
  const auto& hip = joint(d, "left_hip_roll_joint");
  EXPECT_EQ(hip.kind, wbwam::joint_kind::revolute);
  EXPECT_EQ(hip.parent_link, "left_hip_pitch_link");
  EXPECT_EQ(hip.child_link, "left_hip_roll_link");
  EXPECT_DOUBLE_EQ(hip.origin_xyz[0], 0.0);
  EXPECT_DOUBLE_EQ(hip.origin_xyz[1], 0.052);
  EXPECT_DOUBLE_EQ(hip.origin_xyz[2], -0.030465);
  EXPECT_NEAR(hip.origin_rpy[0], 0.0, 1e-15);
  EXPECT_NEAR(hip.origin_rpy[1], -0.1749, 1e-15);
  EXPECT_NEAR(hip.origin_rpy[2], 0.0, 1e-15);
  EXPECT_EQ(hip.axis, (std::array<double, 3>{1, 0, 0}));
  EXPECT_DOUBLE_EQ(hip.lower, -0.5236);
  EXPECT_DOUBLE_EQ(hip.upper, 2.9671);
  EXPECT_DOUBLE_EQ(hip.effort, 139);
  EXPECT_DOUBLE_EQ(hip.velocity, 20);

  const auto& sh = joint(d, "left_shoulder_pitch_joint");
  EXPECT_DOUBLE_EQ(sh.origin_xyz[2], 0.24778);
  expect_same_rotation(sh.origin_rpy, {0.27931, 5.4949E-05, -0.00019159});
  EXPECT_DOUBLE_EQ(joint(d, "waist_roll_joint").origin_xyz[2], 0.044);  // rev_1_0, not mode 2's 0.035

  const auto& d435 = joint(d, "d435_joint");
  EXPECT_EQ(d435.kind, wbwam::joint_kind::fixed);
  EXPECT_EQ(d435.parent_link, "torso_link");
  expect_same_rotation(d435.origin_rpy, {0, 0.8307767239493009, 0});
  expect_same_rotation(joint(d, "mid360_joint").origin_rpy, {3.141592653589793, 0.05112069379091391, 0});
  const auto& wrist = joint(d, "right_wrist_yaw_joint");
  EXPECT_EQ(wrist.axis, (std::array<double, 3>{0, 0, 1}));
  EXPECT_DOUBLE_EQ(wrist.lower, -1.614429558);
  EXPECT_DOUBLE_EQ(wrist.origin_xyz[0], 0.046);
}

TEST(UrdfLoader, G1VariantsKeepTheSdkOrder) {
  for (const char* file : {"g1_29dof.urdf", "g1_29dof_mode_15.urdf"}) {
    const auto d = wbwam::load_urdf_file(data_dir + "/robots/g1/" + file);
    const auto moving = moving_joints(d);
    ASSERT_EQ(moving.size(), wbwam::g1::body_dof) << file;
    for (std::size_t k = 0; k < wbwam::g1::body_dof; ++k) EXPECT_EQ(moving[k], wbwam::g1::sdk_joint_names[k]) << file;
  }
  EXPECT_DOUBLE_EQ(joint(wbwam::load_urdf_file(data_dir + "/robots/g1/g1_29dof.urdf"), "waist_roll_joint").origin_xyz[2],
                   0.035);
  EXPECT_DOUBLE_EQ(
      joint(wbwam::load_urdf_file(data_dir + "/robots/g1/g1_29dof_mode_15.urdf"), "left_wrist_yaw_joint").origin_xyz[0],
      0.051);
  // Waist-locked: the same order with waist roll and pitch dropped (they become fixed).
  const auto locked = wbwam::load_urdf_file(data_dir + "/robots/g1/g1_29dof_lock_waist_rev_1_0.urdf");
  std::vector<std::string> expected;
  for (auto n : wbwam::g1::sdk_joint_names)
    if (n != "waist_roll_joint" && n != "waist_pitch_joint") expected.emplace_back(n);
  EXPECT_EQ(moving_joints(locked), expected);
  EXPECT_EQ(joint(locked, "waist_roll_joint").kind, wbwam::joint_kind::fixed);
}

TEST(UrdfLoader, WujiHandsInFingerJointOrder) {
  for (const std::string side : {"left", "right"}) {
    const auto d = wbwam::load_urdf_file(data_dir + "/robots/wuji_hand/" + side + ".urdf");
    EXPECT_EQ(d.name, "wujihand-" + side);
    EXPECT_EQ(d.root_link, side + "_palm_link");
    const auto moving = moving_joints(d);
    ASSERT_EQ(moving.size(), 20u) << side;
    for (int f = 1; f <= 5; ++f)
      for (int j = 1; j <= 4; ++j)
        EXPECT_EQ(moving[std::size_t(4 * (f - 1) + (j - 1))],
                  side + "_finger" + std::to_string(f) + "_joint" + std::to_string(j));
    int tips = 0;
    for (const auto& jd : d.joints) tips += jd.kind == wbwam::joint_kind::fixed;
    EXPECT_EQ(tips, 5);
    const auto& thumb = joint(d, side + "_finger1_joint1");
    EXPECT_DOUBLE_EQ(thumb.lower, 0.0475);
    EXPECT_DOUBLE_EQ(thumb.upper, 1.6033);
    EXPECT_DOUBLE_EQ(thumb.origin_xyz[0], 0.0084399);
  }
  const auto left = wbwam::load_urdf_file(data_dir + "/robots/wuji_hand/left.urdf");
  EXPECT_EQ(joint(left, "left_finger1_joint2").axis, (std::array<double, 3>{0, -1, 0}));
  EXPECT_EQ(joint(left, "left_finger2_joint2").axis, (std::array<double, 3>{0, 1, 0}));
}

TEST(UrdfLoader, StringAndFileAgree) {
  const std::string path = data_dir + "/robots/wuji_hand/right.urdf";
  const auto a = wbwam::load_urdf_file(path);
  const auto b = wbwam::parse_urdf(slurp(path));
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t k = 0; k < a.joints.size(); ++k) {
    EXPECT_EQ(a.joints[k].name, b.joints[k].name);
    EXPECT_EQ(a.joints[k].origin_xyz, b.joints[k].origin_xyz);
  }
}

}  // namespace

// Loader + runtime model against the FK reference values of robot-models.md §9 (computed there by
// an independent pure-Python FK and by KDL; six decimals, so the tolerance is 1e-6).
#include "wbwam/kinematics.hpp"

namespace {

struct pose_row {
  const char* frame;
  double x, y, z, qw, qx, qy, qz;
};

void expect_poses(const std::string& file, double q_all, const std::vector<pose_row>& rows) {
  const auto model = wbwam::build_model<double>(wbwam::load_urdf_file(data_dir + file));
  typename wbwam::runtime_model<double>::data_type data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(model.nq(), q_all);
  wbwam::forward_kinematics(model, data, q);
  for (const auto& r : rows) {
    const auto& X = wbwam::frame_pose(model, data, model.frame_id(r.frame));
    EXPECT_NEAR(X.p(0), r.x, 1e-6) << file << " " << r.frame;
    EXPECT_NEAR(X.p(1), r.y, 1e-6) << file << " " << r.frame;
    EXPECT_NEAR(X.p(2), r.z, 1e-6) << file << " " << r.frame;
    const Eigen::Vector4d quat = wbwam::rotation_to_quaternion_wxyz(X.R);
    EXPECT_NEAR(quat(0), r.qw, 1e-6) << file << " " << r.frame;
    EXPECT_NEAR(quat(1), r.qx, 1e-6) << file << " " << r.frame;
    EXPECT_NEAR(quat(2), r.qy, 1e-6) << file << " " << r.frame;
    EXPECT_NEAR(quat(3), r.qz, 1e-6) << file << " " << r.frame;
  }
}

TEST(UrdfLoader, ReferenceFkValuesThroughTheRuntimeModel) {
  expect_poses("/robots/g1/g1_29dof_rev_1_0.urdf", 0.1,
               {{"left_knee_link", -0.033500, 0.140900, -0.436664, 0.992768, 0.040469, 0.097099, 0.057841},
                {"torso_link", -0.003944, -0.000396, 0.044000, 0.996131, 0.047360, 0.052349, 0.052349},
                {"left_wrist_yaw_link", 0.152106, 0.210917, 0.060501, 0.955802, 0.147266, 0.193905, 0.164792},
                {"right_rubber_hand", 0.222381, -0.082396, 0.013140, 0.960079, 0.148643, 0.192763, 0.137825},
                {"imu_in_torso", -0.026717, -0.020085, 0.194155, 0.996131, 0.047360, 0.052349, 0.052349}});
  expect_poses("/robots/g1/g1_29dof.urdf", 0.1,
               {{"torso_link", -0.003754, -0.002283, 0.053905, 0.996131, 0.047360, 0.052349, 0.052349},
                {"left_wrist_yaw_link", 0.151203, 0.209919, 0.060506, 0.955802, 0.147266, 0.193905, 0.164792}});
  expect_poses("/robots/wuji_hand/right.urdf", 0.2,
               {{"right_finger1_tip_link", 0.031986, 0.102167, 0.098943, 0.823517, -0.349287, 0.002060, -0.447006},
                {"right_finger3_tip_link", 0.013393, 0.026854, 0.187064, 0.962490, -0.098884, 0.252259, -0.014150}});
  expect_poses("/robots/wuji_hand/left.urdf", 0.2,
               {{"left_finger2_tip_link", 0.016951, -0.015391, 0.190595, 0.958201, -0.074840, 0.253374, 0.109784},
                {"left_finger5_tip_link", 0.027133, 0.067004, 0.166486, 0.942470, -0.168142, 0.262184, -0.121402}});
}

}  // namespace
