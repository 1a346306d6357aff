// SPDX-License-Identifier: BSD-3-Clause
// KDL (orocos_kdl + kdl_parser, an independent URDF reader and FK) as the oracle: every G1 link and
// every Wuji fingertip at 300 random configurations within limits, for the generated (compile-time)
// models, the runtime models built through the urdfdom loader, and generated variants; positions and
// rotations agree to 1e-12. The 13 FK-loss Jacobians are checked against ChainJntToJacSolver.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "kinematics_test_support.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/g1_29dof_lock_waist_rev_1_0.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace {

constexpr int configurations = 300;
constexpr double tol = 1e-12;

struct kdl_chain {
  KDL::Chain chain;
  std::vector<int> q_index;  // model joint index of each KDL chain joint
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac;
};

// The KDL solvers keep a reference to the chain: heap-allocate it so it never moves.
template <class Model>
std::unique_ptr<kdl_chain> make_chain(const KDL::Tree& tree, const std::string& root, const std::string& tip, const Model& model) {
  auto owned = std::make_unique<kdl_chain>();
  kdl_chain& c = *owned;
  EXPECT_TRUE(tree.getChain(root, tip, c.chain)) << tip;
  for (const KDL::Segment& s : c.chain.segments) {
    if (s.getJoint().getType() == KDL::Joint::None) continue;
    int index = -1;
    for (int j = 0; j < model.nq(); ++j)
      if (model.joint_name(j) == s.getJoint().getName()) index = j;
    EXPECT_GE(index, 0) << s.getJoint().getName();
    c.q_index.push_back(index);
  }
  c.fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(c.chain);
  c.jac = std::make_unique<KDL::ChainJntToJacSolver>(c.chain);
  return owned;
}

KDL::Tree load_tree(const std::string& path) {
  KDL::Tree tree;
  EXPECT_TRUE(kdl_parser::treeFromFile(path, tree)) << path;
  return tree;
}

// Compares every frame in `tips` (or every frame of the model when empty) with KDL.
template <class Model>
void compare_fk(const Model& model, const std::string& urdf, std::vector<std::string> tips, std::uint64_t seed) {
  const KDL::Tree tree = load_tree(urdf);
  const std::string root = tree.getRootSegment()->first;
  if (tips.empty())
    for (int f = 0; f < model.n_frames(); ++f) tips.emplace_back(model.frame_name(f));
  std::vector<std::unique_ptr<kdl_chain>> chains;
  for (const auto& t : tips) chains.push_back(make_chain(tree, root, t, model));
  typename Model::data_type data(model);
  wbwam::pcg32 g(seed);
  double worst_p = 0, worst_R = 0;
  for (int trial = 0; trial < configurations; ++trial) {
    const Eigen::VectorXd q = kin_test::random_configuration(model, g);
    wbwam::forward_kinematics(model, data, q);
    for (std::size_t k = 0; k < tips.size(); ++k) {
      kdl_chain& c = *chains[k];
      KDL::JntArray qk(c.chain.getNrOfJoints());
      for (std::size_t i = 0; i < c.q_index.size(); ++i) qk(i) = q(c.q_index[i]);
      KDL::Frame F;
      ASSERT_GE(c.fk->JntToCart(qk, F), 0);
      const auto& X = data.X_root_frame[std::size_t(model.frame_id(tips[k]))];
      for (int r = 0; r < 3; ++r) {
        worst_p = std::max(worst_p, std::abs(X.p(r) - F.p(r)));
        for (int col = 0; col < 3; ++col) worst_R = std::max(worst_R, std::abs(X.R(r, col) - F.M(r, col)));
      }
    }
  }
  EXPECT_LT(worst_p, tol) << urdf;
  EXPECT_LT(worst_R, tol) << urdf;
  EXPECT_EQ(chains.size(), tips.size());
}

std::string data_path(const std::string& rel) { return std::string(WBWAM_DATA_DIR) + "/robots/" + rel; }

const std::vector<std::string> right_tips{"right_finger1_tip_link", "right_finger2_tip_link", "right_finger3_tip_link",
                                          "right_finger4_tip_link", "right_finger5_tip_link"};
const std::vector<std::string> left_tips{"left_finger1_tip_link", "left_finger2_tip_link", "left_finger3_tip_link",
                                         "left_finger4_tip_link", "left_finger5_tip_link"};

TEST(KinematicsKdl, G1EveryLinkCompileTime) {
  compare_fk(wbwam::robots::g1<double>(), data_path("g1/g1_29dof_rev_1_0.urdf"), {}, 101);
}
TEST(KinematicsKdl, G1EveryLinkRuntime) {
  const auto model = wbwam::build_model(wbwam::load_urdf_file(data_path("g1/g1_29dof_rev_1_0.urdf")));
  EXPECT_EQ(model.n_frames(), 39);
  compare_fk(model, data_path("g1/g1_29dof_rev_1_0.urdf"), {}, 102);
}
TEST(KinematicsKdl, G1LockWaistVariant) {
  compare_fk(wbwam::robots::g1_29dof_lock_waist_rev_1_0<double>(), data_path("g1/g1_29dof_lock_waist_rev_1_0.urdf"), {}, 103);
}
TEST(KinematicsKdl, WujiFingertipsCompileTime) {
  compare_fk(wbwam::robots::wuji_hand_right<double>(), data_path("wuji_hand/right.urdf"), right_tips, 104);
  compare_fk(wbwam::robots::wuji_hand_left<double>(), data_path("wuji_hand/left.urdf"), left_tips, 105);
}
TEST(KinematicsKdl, WujiFingertipsRuntime) {
  compare_fk(wbwam::build_model(wbwam::load_urdf_file(data_path("wuji_hand/right.urdf"))), data_path("wuji_hand/right.urdf"),
             right_tips, 106);
  compare_fk(wbwam::build_model(wbwam::load_urdf_file(data_path("wuji_hand/left.urdf"))), data_path("wuji_hand/left.urdf"),
             left_tips, 107);
}

TEST(KinematicsKdl, FkLossJacobians) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  const KDL::Tree tree = load_tree(data_path("g1/g1_29dof_rev_1_0.urdf"));
  wbwam::pcg32 g(108);
  Eigen::Matrix<double, 6, 29> J = Eigen::Matrix<double, 6, 29>::Constant(std::nan(""));  // every entry must be written
  double worst = 0;
  for (int f : wbwam::robots::g1_fk_loss_frames::ids) {
    const std::unique_ptr<kdl_chain> owned = make_chain(tree, "pelvis", std::string(model.frame_name(f)), model);
    kdl_chain& c = *owned;
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::VectorXd q = kin_test::random_configuration(model, g);
      wbwam::forward_kinematics(model, data, q, wbwam::robots::g1_fk_loss_frames{});
      wbwam::frame_jacobian(model, data, f, J);
      KDL::JntArray qk(c.chain.getNrOfJoints());
      for (std::size_t i = 0; i < c.q_index.size(); ++i) qk(i) = q(c.q_index[i]);
      KDL::Jacobian Jk(c.chain.getNrOfJoints());
      ASSERT_GE(c.jac->JntToJac(qk, Jk), 0);
      Eigen::Matrix<double, 6, 29> expected = Eigen::Matrix<double, 6, 29>::Zero();
      for (std::size_t i = 0; i < c.q_index.size(); ++i) expected.col(c.q_index[i]) = Jk.data.col(Eigen::Index(i));
      worst = std::max(worst, (J - expected).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, tol);
}

}  // namespace
