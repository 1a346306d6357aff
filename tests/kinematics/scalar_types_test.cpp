// SPDX-License-Identifier: BSD-3-Clause
// The same forward_kinematics / frame_jacobian templates on double, float, an autodiff scalar and a
// strict scalar (no implicit conversion to double), on the generated G1 and on a runtime model.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <unsupported/Eigen/AutoDiff>

#include "kinematics_test_support.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"

namespace {

using ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, 29, 1>>;

double as_double(double v) { return v; }
double as_double(float v) { return double(v); }
double as_double(const ad& v) { return v.value(); }
double as_double(const kin_test::strict& v) { return v.value(); }

template <class Scalar>
Scalar make(double v) {
  return Scalar(v);
}

// Runs FK + every frame's Jacobian in Scalar and compares with the double results.
template <class Scalar, class DoubleModel, class ScalarModel>
void compare_with_double(const DoubleModel& md, const ScalarModel& ms, double tol) {
  typename DoubleModel::data_type dd(md);
  typename ScalarModel::data_type ds(ms);
  wbwam::pcg32 g(11, 3);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = kin_test::random_configuration(md, g);
    Eigen::Matrix<Scalar, Eigen::Dynamic, 1> qs(q.size());
    for (Eigen::Index j = 0; j < q.size(); ++j) qs(j) = make<Scalar>(q(j));
    wbwam::forward_kinematics(md, dd, q);
    wbwam::forward_kinematics(ms, ds, qs);
    Eigen::Matrix<double, 6, Eigen::Dynamic> Jd(6, md.nq());
    Eigen::Matrix<Scalar, 6, Eigen::Dynamic> Js(6, ms.nq());
    for (int f = 0; f < md.n_frames(); ++f) {
      const auto& Xd = dd.X_root_frame[std::size_t(f)];
      const auto& Xs = ds.X_root_frame[std::size_t(f)];
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(as_double(Xs.p(r)), Xd.p(r), tol) << md.frame_name(f);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(as_double(Xs.R(r, c)), Xd.R(r, c), tol) << md.frame_name(f);
      }
      wbwam::frame_jacobian(md, dd, f, Jd);
      wbwam::frame_jacobian(ms, ds, f, Js);
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < md.nq(); ++c) EXPECT_NEAR(as_double(Js(r, c)), Jd(r, c), tol) << md.frame_name(f);
    }
  }
}

TEST(KinematicsScalars, G1Float) {
  compare_with_double<float>(wbwam::robots::g1<double>(), wbwam::robots::g1<float>(), 2e-5);
}
TEST(KinematicsScalars, G1AutoDiff) {
  compare_with_double<ad>(wbwam::robots::g1<double>(), wbwam::robots::g1<ad>(), 1e-15);
}
TEST(KinematicsScalars, G1Strict) {
  compare_with_double<kin_test::strict>(wbwam::robots::g1<double>(), wbwam::robots::g1<kin_test::strict>(), 1e-15);
}
TEST(KinematicsScalars, WujiStrictAndFloat) {
  compare_with_double<kin_test::strict>(wbwam::robots::wuji_hand_left<double>(), wbwam::robots::wuji_hand_left<kin_test::strict>(), 1e-15);
  compare_with_double<float>(wbwam::robots::wuji_hand_left<double>(), wbwam::robots::wuji_hand_left<float>(), 2e-6);
}

// A planar 2R arm with a fixed tip and a general-axis third joint, built at run time: its FK has a
// closed form.
wbwam::robot_description planar_arm() {
  using wbwam::joint_description;
  using wbwam::joint_kind;
  wbwam::robot_description d;
  d.name = "planar_arm";
  d.root_link = "base";
  joint_description j1;
  j1.name = "j1";
  j1.kind = joint_kind::revolute;
  j1.parent_link = "base";
  j1.child_link = "l1";
  j1.axis = {0, 0, 1};
  j1.lower = -3;
  j1.upper = 3;
  joint_description j2 = j1;
  j2.name = "j2";
  j2.parent_link = "l1";
  j2.child_link = "l2";
  j2.origin_xyz = {0.7, 0, 0};
  // Designated initializers: member-wise assignment after default construction trips a GCC 12
  // -Wmaybe-uninitialized false positive on the std::string copies below.
  const joint_description tip{.name = "tip_joint", .kind = joint_kind::fixed, .parent_link = "l2", .child_link = "tip",
                              .origin_xyz = {0.4, 0, 0}};
  joint_description wrist = j1;
  wrist.name = "j3";
  wrist.kind = joint_kind::continuous;
  wrist.parent_link = "tip";
  wrist.child_link = "hand";
  wrist.axis = {0.6, 0, 0.8};
  d.joints = {j1, j2, tip, wrist};
  return d;
}

template <class Scalar>
void planar_closed_form() {
  const wbwam::runtime_model<Scalar> model = wbwam::build_model<Scalar>(planar_arm());
  typename wbwam::runtime_model<Scalar>::data_type data(model);
  const double a = 0.3, b = -0.8, c = 1.1;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> q(3);
  q << make<Scalar>(a), make<Scalar>(b), make<Scalar>(c);
  wbwam::forward_kinematics(model, data, q);
  const auto& tip = data.X_root_frame[std::size_t(model.frame_id("tip"))];
  EXPECT_NEAR(as_double(tip.p(0)), 0.7 * std::cos(a) + 0.4 * std::cos(a + b), 1e-6);
  EXPECT_NEAR(as_double(tip.p(1)), 0.7 * std::sin(a) + 0.4 * std::sin(a + b), 1e-6);
  EXPECT_NEAR(as_double(tip.R(0, 0)), std::cos(a + b), 1e-6);
  EXPECT_NEAR(as_double(tip.R(1, 0)), std::sin(a + b), 1e-6);
  // The hand rotates by c about (0.6, 0, 0.8) in the tip frame: R_hand = Rz(a+b) · Rodrigues(axis, c).
  const auto& hand = data.X_root_frame[std::size_t(model.frame_id("hand"))];
  const Eigen::Matrix3d R_expected = Eigen::AngleAxisd(a + b, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                     Eigen::AngleAxisd(c, Eigen::Vector3d(0.6, 0, 0.8)).toRotationMatrix();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(as_double(hand.R(r, k)), R_expected(r, k), 1e-6);
}

TEST(KinematicsScalars, RuntimeClosedFormAllScalars) {
  planar_closed_form<double>();
  planar_closed_form<float>();
  planar_closed_form<ad>();
  planar_closed_form<kin_test::strict>();
}

TEST(KinematicsScalars, RuntimeCastKeepsTheModel) {
  const wbwam::runtime_model<double> md = wbwam::build_model(planar_arm());
  const wbwam::runtime_model<kin_test::strict> ms = md.cast<kin_test::strict>();
  EXPECT_EQ(ms.nq(), 3);
  EXPECT_EQ(ms.n_frames(), 5);
  EXPECT_EQ(ms.joint_axis_kind(2), wbwam::axis_kind::general);
  EXPECT_EQ(ms.frame_body(ms.frame_id("tip")), 1);
}

}  // namespace
