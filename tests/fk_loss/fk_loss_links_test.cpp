// SPDX-License-Identifier: BSD-3-Clause
// The FK loss with non-default parameter sets (FkLossLinkSet): the Wuji left hand's five fingertips
// in two groups (thumb, fingers) read from the left_hand block of g1_wuji_layout, and a subset of G1
// links in three groups of other weights. Each is checked against an independent evaluation of the
// loss formula (plain forward_kinematics of every frame, Eigen's AngleAxis for θ, the normalizer's
// q01/q99 written out), on the compile-time model (lane path) and on the runtime model built from
// the URDF (scalar path), with masked, clipped and padded joints; the gradient against central
// differences of that independent loss.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "fk_loss_batch_fixture.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"

namespace {

using RT = wbwam::runtime_model<double>;
constexpr int D = 96;

/// The Wuji left hand: its 20 joints in URDF order = the left_hand block (dims 32..51), the five
/// fingertips in the palm frame, finger 1 (the thumb) its own group. Absolute joint angles.
struct wuji_left_fingertips {
  static constexpr std::string_view root_link = "left_palm_link";
  static constexpr std::size_t action_offset = wbwam::g1_wuji_layout::offset<"left_hand">;
  static constexpr std::array<std::string_view, 20> joints = [] {
    std::array<std::string_view, 20> a{};
    for (std::size_t i = 0; i < 20; ++i) a[i] = wbwam::robots::wuji_hand_left_spec::joints[i].name;
    return a;
  }();
  static constexpr std::array<std::string_view, 5> links{"left_finger1_tip_link", "left_finger2_tip_link",
                                                         "left_finger3_tip_link", "left_finger4_tip_link",
                                                         "left_finger5_tip_link"};
  static constexpr std::array<std::size_t, 5> link_groups{0, 1, 1, 1, 1};
  static constexpr std::array<std::string_view, 2> group_names{"thumb", "fingers"};
  static constexpr std::array<double, 20> default_joint_zero{};
};
static_assert(wbwam::FkLossLinkSet<wuji_left_fingertips>);

/// Five G1 links in another grouping (arms, legs, torso), the body block and joint zero of the default.
struct g1_subset_links {
  static constexpr std::string_view root_link = "pelvis";
  static constexpr std::size_t action_offset = 0;
  static constexpr std::array<std::string_view, 29> joints = wbwam::g1::isaaclab_joint_names;
  static constexpr std::array<std::string_view, 5> links{"right_elbow_link", "left_wrist_yaw_link", "torso_link",
                                                         "right_ankle_roll_link", "left_knee_link"};
  static constexpr std::array<std::size_t, 5> link_groups{0, 0, 2, 1, 1};
  static constexpr std::array<std::string_view, 3> group_names{"arms", "legs", "torso"};
  static constexpr std::array<double, 29> default_joint_zero = wbwam::g1_fk_loss_links::default_joint_zero;
};
static_assert(wbwam::FkLossLinkSet<g1_subset_links>);

// Not link sets: a link in a group that does not exist, a group without a link, a joint twice.
struct bad_group_index : wuji_left_fingertips {
  static constexpr std::array<std::size_t, 5> link_groups{0, 1, 1, 1, 2};
};
struct unused_group : wuji_left_fingertips {
  static constexpr std::array<std::string_view, 3> group_names{"thumb", "fingers", "palm"};
};
struct duplicate_joint : wuji_left_fingertips {
  static constexpr std::array<std::string_view, 2> joints{"left_finger1_joint1", "left_finger1_joint1"};
  static constexpr std::array<double, 2> default_joint_zero{};
};
/// A link set whose root is not the hand's root link (a run-time error).
struct wrong_root : wuji_left_fingertips {
  static constexpr std::string_view root_link = "left_finger1_link1";
};
static_assert(!wbwam::FkLossLinkSet<bad_group_index>);
static_assert(!wbwam::FkLossLinkSet<unused_group>);
static_assert(!wbwam::FkLossLinkSet<duplicate_joint>);
static_assert(!wbwam::FkLossLinkSet<int>);
static_assert(wbwam::FkLossLinkSet<wbwam::g1_fk_loss_links>);

const RT& runtime_hand() {
  static const RT m =
      wbwam::build_model<double>(wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/wuji_hand/left.urdf"));
  return m;
}
const RT& runtime_g1() {
  static const RT m =
      wbwam::build_model<double>(wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.urdf"));
  return m;
}

struct stats {
  Eigen::MatrixXd q01, q99;  // [1, 72]
  wbwam::normalizer norm() const {
    wbwam::normalization_stats s;
    s.mode = wbwam::norm_mode::q01_q99;
    s.horizon = 0;
    s.dim = 72;
    s.q01 = q01;
    s.q99 = q99;
    return wbwam::normalizer(s);
  }
};
stats random_stats(wbwam::pcg32& g) {
  stats s{Eigen::MatrixXd(1, 72), Eigen::MatrixXd(1, 72)};
  for (int d = 0; d < 72; ++d) {
    s.q01(0, d) = wbwam::uniform(g, -0.6, -0.2);
    s.q99(0, d) = wbwam::uniform(g, 0.2, 0.7);
  }
  return s;
}

using fk_test::batch_storage;
using fk_test::random_batch;

struct reference_value {
  double loss = 0;
  std::vector<double> rmse_m, valid_ratio;
};

/// The loss formula of docs/fk_loss.md, written out independently of the library's implementation:
/// x = (y + 1)/2·(q99 − q01) + q01 un-normalizes, a joint is invalid when padded or when its
/// normalized target exceeds the clip threshold, a link is excluded when a joint on its chain (found
/// by walking the model's parents) is invalid, θ is Eigen's AngleAxis angle of R̂ᵀR, and the FK is the
/// plain forward_kinematics of every frame.
template <class Links>
reference_value reference_loss(const RT& model, const stats& st, const wbwam::basic_fk_loss_parameters<Links>& p,
                               const batch_storage& s, int off) {
  constexpr std::size_t J = Links::joints.size(), L = Links::links.size(), G = Links::group_names.size();
  RT::data_type pred(model), tgt(model);
  reference_value out;
  out.rmse_m.assign(G, 0.0);
  out.valid_ratio.assign(G, 0.0);
  double loss_pos = 0, loss_ori = 0;
  for (int b = 0; b < s.B; ++b) {
    std::vector<double> sum_p(G, 0), sum_o(G, 0), count(G, 0);
    for (int t = 0; t < s.T; ++t) {
      const int bt = b * s.T + t;
      Eigen::VectorXd q_hat = Eigen::VectorXd::Zero(model.nq()), q = Eigen::VectorXd::Zero(model.nq());
      std::vector<bool> invalid_joint(std::size_t(model.nq()), false);
      for (std::size_t i = 0; i < J; ++i) {
        const int d = off + int(i), j = model.joint_index(Links::joints[i]);
        const double lo = st.q01(0, d), hi = st.q99(0, d), x = s.target[std::size_t(bt * int(J)) + i];
        const bool pad = s.step_pad[std::size_t(bt)] != 0 || s.dim_pad[std::size_t(bt * D + d)] != 0;
        const bool clipped = std::abs(2 * (x - lo) / (hi - lo) - 1) > p.clip_threshold;
        if (pad || clipped) {
          invalid_joint[std::size_t(j)] = true;
          continue;
        }
        const double x0_hat = s.y_sigma[std::size_t(bt * D + d)] - s.sigma[std::size_t(b)] * s.v_hat[std::size_t(bt * D + d)];
        q_hat(j) = (x0_hat + 1) / 2 * (hi - lo) + lo + p.joint_zero[i];
        q(j) = x + p.joint_zero[i];
      }
      wbwam::forward_kinematics(model, pred, q_hat);
      wbwam::forward_kinematics(model, tgt, q);
      for (std::size_t l = 0; l < L; ++l) {
        const int f = model.frame_id(Links::links[l]);
        bool excluded = false;
        for (int body = model.frame_body(f); body >= 0; body = model.parent(body)) excluded = excluded || invalid_joint[std::size_t(body)];
        if (excluded) continue;
        const auto& Xh = wbwam::frame_pose(model, pred, f);
        const auto& X = wbwam::frame_pose(model, tgt, f);
        const std::size_t g = Links::link_groups[l];
        const double theta = Eigen::AngleAxisd(Eigen::Matrix3d(Xh.R.transpose() * X.R)).angle();
        sum_p[g] += (Xh.p - X.p).squaredNorm();
        sum_o[g] += theta * theta;
        count[g] += 1;
      }
    }
    double P = 0, O = 0;
    for (std::size_t g = 0; g < G; ++g) {
      const double n = std::max(count[g], 1.0);
      P += p.group_weights[g] * sum_p[g] / n / (p.position_scale * p.position_scale);
      O += p.group_weights[g] * sum_o[g] / n / (p.orientation_scale * p.orientation_scale);
      out.rmse_m[g] += std::sqrt(sum_p[g] / n) / s.B;
      double links_in_g = 0;
      for (std::size_t l = 0; l < L; ++l) links_in_g += Links::link_groups[l] == g;
      out.valid_ratio[g] += count[g] / (double(s.B) * s.T * links_in_g);
    }
    loss_pos += s.w_tau[std::size_t(b)] * P / s.B;
    loss_ori += s.w_tau[std::size_t(b)] * O / s.B;
  }
  out.loss = p.weight * (loss_pos + p.orientation_weight * loss_ori);
  return out;
}

template <class Links, class Model>
void check_against_reference(const Model& model, const RT& reference_model, const stats& st,
                             const wbwam::basic_fk_loss_parameters<Links>& p, batch_storage& s) {
  constexpr int J = int(Links::joints.size());
  const int off = int(Links::action_offset);
  const wbwam::fk_loss_model<Model, Links> loss(model, st.norm(), p);
  wbwam::fk_loss_data<Model, Links> data(loss, s.B, s.T);
  std::vector<double> grad(s.v_hat.size(), -1.0);
  const auto r = wbwam::fk_loss_value_and_gradient(loss, data, s.view(), grad.data());
  static_assert(std::is_same_v<decltype(r.metrics.rmse_m), std::array<double, Links::group_names.size()>>);
  const reference_value ref = reference_loss(reference_model, st, p, s, off);
  ASSERT_GT(ref.loss, 0.0);
  EXPECT_NEAR(r.loss, ref.loss, 1e-12 * ref.loss);
  EXPECT_NEAR(r.metrics.loss_fk_weighted, ref.loss, 1e-12 * ref.loss);
  for (std::size_t g = 0; g < Links::group_names.size(); ++g) {
    EXPECT_NEAR(r.metrics.rmse_m[g], ref.rmse_m[g], 1e-12 * (1 + ref.rmse_m[g])) << Links::group_names[g];
    EXPECT_NEAR(r.metrics.valid_ratio[g], ref.valid_ratio[g], 1e-14) << Links::group_names[g];
    EXPECT_LT(ref.valid_ratio[g], 1.0) << "the masks exclude some links of " << Links::group_names[g];
    EXPECT_GT(ref.valid_ratio[g], 0.0) << Links::group_names[g];
  }
  // The gradient against central differences of the independent loss.
  double max_abs = 0;
  for (std::size_t k = 0; k < grad.size(); ++k) {
    const int d = int(k % D);
    if (d < off || d >= off + J) {
      EXPECT_EQ(grad[k], 0.0) << "dim " << d << " is not one of the loss's joints";
      continue;
    }
    const double h = 1e-6, keep = s.v_hat[k];
    s.v_hat[k] = keep + h;
    const double lp = reference_loss(reference_model, st, p, s, off).loss;
    s.v_hat[k] = keep - h;
    const double lm = reference_loss(reference_model, st, p, s, off).loss;
    s.v_hat[k] = keep;
    const double fd = (lp - lm) / (2 * h);
    max_abs = std::max(max_abs, std::abs(fd));
    EXPECT_NEAR(grad[k], fd, 1e-7 + 1e-5 * std::abs(fd)) << "entry " << k << " (dim " << d << ")";
  }
  EXPECT_GT(max_abs, 1e-3);  // not vacuous
}

int joint_index(const auto& names, std::string_view n) {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == n) return int(i);
  throw std::runtime_error("unknown joint");
}

// Hand: the thumb's second joint padded at one step, a fingertip's target clipped, one step padded.
batch_storage hand_batch(wbwam::pcg32& g) {
  constexpr int J = 20, off = 32;
  batch_storage s = random_batch(g, 2, 5, J);
  const auto& names = wuji_left_fingertips::joints;
  s.dim_pad[std::size_t((0 * 5 + 1) * D + off + joint_index(names, "left_finger1_joint2"))] = 1;
  s.target[std::size_t((1 * 5 + 3) * J + joint_index(names, "left_finger3_joint1"))] = 4.0;  // |normalized| > 5
  s.step_pad[std::size_t(1 * 5 + 4)] = 1;
  return s;
}

wbwam::basic_fk_loss_parameters<wuji_left_fingertips> hand_parameters() {
  wbwam::basic_fk_loss_parameters<wuji_left_fingertips> p;
  p.weight = 0.3;
  p.position_scale = 0.02;  // fingertips move centimetres
  p.orientation_weight = 0.7;
  p.orientation_scale = 0.5;
  p.group_weights = {2.0, 0.5};
  for (std::size_t i = 0; i < 20; ++i) p.joint_zero[i] = 0.05 * double(i % 4);
  return p;
}

}  // namespace

TEST(FkLossLinkSets, WujiFingertipsOnTheCompileTimeHandMatchTheIndependentLossAndItsGradient) {
  wbwam::pcg32 g(2026u, 1u);
  const stats st = random_stats(g);
  batch_storage s = hand_batch(g);
  check_against_reference<wuji_left_fingertips>(wbwam::robots::wuji_hand_left<double>{}, runtime_hand(), st,
                                                hand_parameters(), s);
}

TEST(FkLossLinkSets, WujiFingertipsOnTheRuntimeHandMatchTheIndependentLossAndItsGradient) {
  wbwam::pcg32 g(2026u, 1u);
  const stats st = random_stats(g);
  batch_storage s = hand_batch(g);
  check_against_reference<wuji_left_fingertips>(runtime_hand(), runtime_hand(), st, hand_parameters(), s);
}

TEST(FkLossLinkSets, G1LinkSubsetWithOtherGroupWeightsMatchesTheIndependentLossAndItsGradient) {
  wbwam::pcg32 g(77u, 5u);
  const stats st = random_stats(g);
  constexpr int J = 29;
  batch_storage s = random_batch(g, 2, 3, J);
  const auto& names = wbwam::g1::isaaclab_joint_names;
  s.dim_pad[std::size_t((0 * 3 + 1) * D + joint_index(names, "right_elbow_joint"))] = 1;
  s.target[std::size_t((1 * 3 + 0) * J + joint_index(names, "left_knee_joint"))] = 4.0;
  s.step_pad[std::size_t(1 * 3 + 2)] = 1;
  for (int bt = 0; bt < 6; ++bt)
    for (int d = 72; d < D; ++d) s.dim_pad[std::size_t(bt * D + d)] = 1;
  wbwam::basic_fk_loss_parameters<g1_subset_links> p;
  p.group_weights = {2.0, 0.5, 1.5};
  p.orientation_weight = 0.6;
  check_against_reference<g1_subset_links>(wbwam::robots::g1_29dof_rev_1_0<double>{}, runtime_g1(), st, p, s);
}

TEST(FkLossLinkSets, TheDefaultIsTheG1LinkSet) {
  using Model = wbwam::robots::g1_29dof_rev_1_0<double>;
  static_assert(std::is_same_v<wbwam::fk_loss_model<Model>, wbwam::fk_loss_model<Model, wbwam::g1_fk_loss_links>>);
  static_assert(std::is_same_v<wbwam::fk_loss_parameters, wbwam::basic_fk_loss_parameters<wbwam::g1_fk_loss_links>>);
  static_assert(wbwam::fk_loss_model<Model>::link_count == 13 && wbwam::fk_loss_model<Model>::group_count == 3);
  // The G1 set is the documented one: links and groups as fk_loss_links / fk_loss_link_groups.
  for (std::size_t l = 0; l < wbwam::fk_link_count; ++l) {
    EXPECT_EQ(wbwam::g1_fk_loss_links::links[l], wbwam::fk_loss_links[l]);
    EXPECT_EQ(wbwam::g1_fk_loss_links::link_groups[l], std::size_t(wbwam::fk_loss_link_groups[l]));
  }
  const wbwam::fk_loss_parameters p;
  for (std::size_t i = 0; i < 29; ++i)
    EXPECT_EQ(p.joint_zero[i], wbwam::g1::default_pose_sdk[std::size_t(wbwam::g1::isaaclab_from_sdk[i])]);
}

TEST(FkLossLinkSets, AModelWithoutTheLinkSetsJointsOrRootIsAnError) {
  wbwam::pcg32 g(3u, 3u);
  const stats st = random_stats(g);
  auto message = [&](auto f) -> std::string {
    try {
      f();
    } catch (const wbwam::error& e) {
      return e.what();
    }
    return "(no error)";
  };
  // The G1 model for the hand's link set: 29 joints, not the hand's 20.
  const std::string m1 = message([&] { wbwam::fk_loss_model<RT, wuji_left_fingertips>(runtime_g1(), st.norm()); });
  EXPECT_NE(m1.find("fk_loss: model moving-joint count"), std::string::npos) << m1;
  // A hand link set whose root is not the hand's root link.
  const std::string m2 = message([&] { wbwam::fk_loss_model<RT, wrong_root>(runtime_hand(), st.norm()); });
  EXPECT_NE(m2.find("expected 'left_finger1_link1' to be the model's root link"), std::string::npos) << m2;
  // Stats too narrow for the block the link set reads (dims 32..51).
  stats narrow{st.q01.leftCols(40), st.q99.leftCols(40)};
  auto norm40 = [&] {
    wbwam::normalization_stats s;
    s.mode = wbwam::norm_mode::q01_q99;
    s.dim = 40;
    s.q01 = narrow.q01;
    s.q99 = narrow.q99;
    return wbwam::normalizer(s);
  };
  const std::string m3 = message([&] { wbwam::fk_loss_model<RT, wuji_left_fingertips>(runtime_hand(), norm40()); });
  EXPECT_NE(m3.find("covering dims [32, 52), got 40 dims"), std::string::npos) << m3;
}
