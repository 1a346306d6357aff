// SPDX-License-Identifier: BSD-3-Clause
// `wbwam fk` end to end: run the binary, parse its JSON, compare with robot-models.md §9 (written
// here), with the IsaacLab reordering, with --urdf on another model, and check bad input fails.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "wbwam/layout/joint_order.hpp"

namespace {

struct result {
  int status;
  std::string output;
};

result run(const std::string& args) {
  const std::string cmd = std::string(WBWAM_CLI_PATH) + " fk " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (pipe && std::fgets(buf.data(), int(buf.size()), pipe)) out += buf.data();
  const int status = pipe ? pclose(pipe) : -1;
  return {status, out};
}

std::string constant_q(int n, const char* value) {
  std::string q;
  for (int i = 0; i < n; ++i) {
    if (i) q += ',';
    q += value;
  }
  return q;
}

struct ref_pose {
  const char* frame;
  double x, y, z, qw, qx, qy, qz;
};
constexpr double tol = 1.5e-6;  // 6 printed digits + rounding

void expect_frames(const nlohmann::json& j, std::initializer_list<ref_pose> refs) {
  ASSERT_EQ(j.at("frames").size(), refs.size());
  std::size_t k = 0;
  for (const ref_pose& r : refs) {
    const auto& f = j.at("frames")[k++];
    SCOPED_TRACE(r.frame);
    EXPECT_EQ(f.at("name").get<std::string>(), r.frame);
    const auto p = f.at("position").get<std::array<double, 3>>();
    const auto q = f.at("quaternion_wxyz").get<std::array<double, 4>>();
    EXPECT_NEAR(p[0], r.x, tol);
    EXPECT_NEAR(p[1], r.y, tol);
    EXPECT_NEAR(p[2], r.z, tol);
    EXPECT_NEAR(q[0], r.qw, tol);
    EXPECT_NEAR(q[1], r.qx, tol);
    EXPECT_NEAR(q[2], r.qy, tol);
    EXPECT_NEAR(q[3], r.qz, tol);
  }
}

TEST(KinematicsCli, CompiledInG1AgainstReference) {
  const result r = run("--q " + constant_q(29, "0.1") + " --frames torso_link,left_wrist_yaw_link,right_rubber_hand,imu_in_torso");
  ASSERT_EQ(r.status, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j.at("root_frame"), "pelvis");
  // robot-models.md §9, G1 g1_29dof_rev_1_0.urdf, q = 0.1 for all 29 joints.
  expect_frames(j, {{"torso_link", -0.003944, -0.000396, 0.044000, 0.996131, 0.047360, 0.052349, 0.052349},
                    {"left_wrist_yaw_link", 0.152106, 0.210917, 0.060501, 0.955802, 0.147266, 0.193905, 0.164792},
                    {"right_rubber_hand", 0.222381, -0.082396, 0.013140, 0.960079, 0.148643, 0.192763, 0.137825},
                    {"imu_in_torso", -0.026717, -0.020085, 0.194155, 0.996131, 0.047360, 0.052349, 0.052349}});
}

TEST(KinematicsCli, UrdfVariantAgainstReference) {
  const result r = run("--urdf " + std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_mode_15.urdf --q " + constant_q(29, "0") +
                       " --frames left_wrist_yaw_link,right_rubber_hand");
  ASSERT_EQ(r.status, 0) << r.output;
  // robot-models.md §9, G1 g1_29dof_mode_15.urdf, q = 0.
  expect_frames(nlohmann::json::parse(r.output),
                {{"left_wrist_yaw_link", 0.204774, 0.148661, 0.095233, 1.000000, 0.000030, 0.000027, -0.000096},
                 {"right_rubber_hand", 0.246275, -0.151643, 0.095230, 1.000000, -0.000030, 0.000027, 0.000096}});
}

TEST(KinematicsCli, IsaacLabOrderIsReordered) {
  std::string sdk, isaaclab;
  for (std::size_t i = 0; i < 29; ++i) {
    if (i) {
      sdk += ',';
      isaaclab += ',';
    }
    sdk += std::to_string(0.02 * double(i) - 0.2);
    isaaclab += std::to_string(0.02 * double(wbwam::g1::isaaclab_from_sdk[i]) - 0.2);
  }
  const result a = run("--q " + sdk);
  const result b = run("--q " + isaaclab + " --order isaaclab");
  ASSERT_EQ(a.status, 0) << a.output;
  ASSERT_EQ(b.status, 0) << b.output;
  nlohmann::json ja = nlohmann::json::parse(a.output), jb = nlohmann::json::parse(b.output);
  EXPECT_EQ(ja.at("frames").size(), 39u);
  EXPECT_EQ(ja.at("frames"), jb.at("frames"));
  const result c = run("--q " + sdk + " --order isaaclab");  // the same numbers read as IsaacLab order differ
  EXPECT_NE(nlohmann::json::parse(c.output).at("frames"), ja.at("frames"));
}

TEST(KinematicsCli, BadInputFails) {
  result r = run("--q 0.1,0.2");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("expected 29, got 2"), std::string::npos) << r.output;
  r = run("--q " + constant_q(29, "0") + " --frames nose_link");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("unknown frame 'nose_link'"), std::string::npos) << r.output;
  r = run("--q " + constant_q(29, "0") + " --order mujoco");
  EXPECT_NE(r.output.find("expected 'sdk' or 'isaaclab'"), std::string::npos) << r.output;
  r = run("--urdf /nonexistent.urdf --q 0");
  EXPECT_NE(r.status, 0);
  r = run("--q " + constant_q(29, "nan"));
  EXPECT_NE(r.status, 0);
}

}  // namespace
