// SPDX-License-Identifier: BSD-3-Clause
// No heap allocation in the hot calls: Eigen's EIGEN_RUNTIME_NO_MALLOC guard (assertions kept on in
// this file) plus a counting global operator new that also sees std:: containers.
#undef NDEBUG
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "alloc_counter.hpp"
#include "kinematics_test_support.hpp"
#include "wbwam/kinematics/batch.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace {

// Runs `f` with Eigen's malloc guard on and returns how many operator-new calls it made.
template <class F>
long allocations_during(F&& f) {
  const long before = wbwam::test::allocation_count();
  Eigen::internal::set_is_malloc_allowed(false);
  f();
  Eigen::internal::set_is_malloc_allowed(true);
  return wbwam::test::allocation_count() - before;
}

TEST(KinematicsNoMalloc, CountingWorks) {
  // The counter itself must see an allocation, or the zero checks below prove nothing.
  // (An explicit operator-new call, which unlike a new-expression may not be elided.)
  EXPECT_GT(allocations_during([] {
              void* p = ::operator new(64);
              static_cast<volatile char*>(p)[0] = 1;
              ::operator delete(p);
            }),
            0);
}

TEST(KinematicsNoMalloc, CompileTimeModel) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  const std::string_view names[] = {"left_knee_link", "torso_link"};
  const wbwam::frame_selection sel(model, names);
  const Eigen::Matrix<double, 29, 1> q = Eigen::Matrix<double, 29, 1>::Constant(0.2);
  Eigen::Matrix<double, 6, 29> J = Eigen::Matrix<double, 6, 29>::Constant(std::nan(""));  // every entry must be written
  const int knee = model.frame_id("left_knee_link");
  EXPECT_EQ(allocations_during([&] {
              wbwam::forward_kinematics(model, data, q);
              wbwam::forward_kinematics(model, data, q, wbwam::robots::g1_fk_loss_frames{});
              wbwam::forward_kinematics(model, data, q, sel);
              wbwam::frame_jacobian(model, data, knee, J);
              wbwam::frame_jacobian<"right_wrist_yaw_link">(model, data, J);
            }),
            0);
  EXPECT_NE(J.norm(), 0.0);
}

TEST(KinematicsNoMalloc, RuntimeModelAfterSetup) {
  wbwam::robot_description d;
  d.name = "two_link";
  d.root_link = "base";
  for (int i = 0; i < 2; ++i) {
    wbwam::joint_description j;
    j.name = "j" + std::to_string(i);
    j.kind = wbwam::joint_kind::revolute;
    j.parent_link = i == 0 ? "base" : "l0";
    j.child_link = "l" + std::to_string(i);
    j.axis = {0, 0, 1};
    j.origin_xyz = {0.5, 0, 0};
    j.lower = -1;
    j.upper = 1;
    d.joints.push_back(j);
  }
  const auto model = wbwam::build_model(d);
  decltype(model)::data_type data(model);
  const int ids[] = {2};
  const wbwam::frame_selection sel(model, ids);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(2, 0.3);
  Eigen::MatrixXd J(6, 2);
  EXPECT_EQ(allocations_during([&] {
              wbwam::forward_kinematics(model, data, q);
              wbwam::forward_kinematics(model, data, q, sel);
              wbwam::frame_jacobian(model, data, 2, J);
            }),
            0);
}

TEST(KinematicsNoMalloc, FixedSizeAutoDiffAndBatch) {
  using ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, 20, 1>>;
  const wbwam::robots::wuji_hand_right<ad> model;
  decltype(model)::data_type data(model);
  Eigen::Matrix<ad, 20, 1> q;
  for (int j = 0; j < 20; ++j) q(j) = ad(0.1, Eigen::Matrix<double, 20, 1>::Unit(j));
  wbwam::batch_kinematics<wbwam::robots::g1_spec, 4> batch;
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Constant(29, 64, 0.1);
  Eigen::MatrixXd out(12 * 13, 64);
  EXPECT_EQ(allocations_during([&] {
              wbwam::forward_kinematics(model, data, q);
              batch.forward_kinematics(Q, wbwam::robots::g1_fk_loss_frames{}, out);
            }),
            0);
}

}  // namespace
