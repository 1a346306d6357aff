// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM FK loss: gradient vs central differences (masked and clipped joints included), zero
// at the target, exclusion of links behind masked joints, the geodesic against Eigen's
// AngleAxis, the w(τ) batch weighting and an independent re-computation of the value.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "fk_loss_batch_fixture.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

namespace {

using Model = wbwam::runtime_model<double>;
constexpr int D = 96;
constexpr int J = 29;

const Model& g1_model() {
  static const Model m =
      wbwam::build_model<double>(wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.urdf"));
  return m;
}

// q01/q99 stats over 72 dims; body dims get ranges of a few tenths of a radian.
wbwam::normalizer make_normalizer(wbwam::pcg32& g, wbwam::index_t horizon) {
  wbwam::normalization_stats s;
  s.mode = wbwam::norm_mode::q01_q99;
  s.horizon = horizon;
  s.dim = 72;
  s.q01.resize(s.rows(), 72);
  s.q99.resize(s.rows(), 72);
  for (wbwam::index_t r = 0; r < s.rows(); ++r)
    for (wbwam::index_t d = 0; d < 72; ++d) {
      s.q01(r, d) = wbwam::uniform(g, -0.6, -0.2);
      s.q99(r, d) = wbwam::uniform(g, 0.2, 0.7);
    }
  return wbwam::normalizer(s);
}

using fk_test::batch_storage;
using fk_test::random_batch;

int isaaclab_index(std::string_view name) {
  for (int i = 0; i < J; ++i)
    if (wbwam::g1::isaaclab_joint_names[std::size_t(i)] == name) return i;
  throw std::runtime_error("unknown joint");
}

struct fixture {
  wbwam::pcg32 g{12345u, 7u};
  wbwam::normalizer norm = make_normalizer(g, 0);
  wbwam::fk_loss_model<Model> loss{g1_model(), norm};
  wbwam::fk_loss_data<Model> data{loss, 4, 8};
  double value(const batch_storage& s) { return wbwam::fk_loss_value_and_gradient(loss, data, s.view(), nullptr).loss; }
};

// ---------------------------------------------------------------------------------------------

TEST(FkLossGeodesic, MatchesEigenAngleAxisAndIsFiniteAtIdentity) {
  wbwam::pcg32 g(1u, 2u);
  for (int k = 0; k < 200; ++k) {
    Eigen::Vector3d a(wbwam::standard_normal(g), wbwam::standard_normal(g), wbwam::standard_normal(g));
    Eigen::Vector3d b(wbwam::standard_normal(g), wbwam::standard_normal(g), wbwam::standard_normal(g));
    const double angle = wbwam::uniform(g, 0.0, 3.1);
    const Eigen::Matrix3d R_hat = Eigen::AngleAxisd(wbwam::uniform(g, 0.0, 3.0), b.normalized()).toRotationMatrix();
    const Eigen::Matrix3d R = R_hat * Eigen::AngleAxisd(angle, a.normalized()).toRotationMatrix();
    const double expect = Eigen::AngleAxisd(Eigen::Matrix3d(R_hat.transpose() * R)).angle();
    EXPECT_NEAR(expect, angle, 1e-9);
    EXPECT_NEAR(wbwam::rotation_angle_squared<double>(R_hat, R), angle * angle, 1e-10);
  }
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  EXPECT_EQ(wbwam::rotation_angle_squared<double>(I, I), 0.0);
  EXPECT_EQ(wbwam::rotation_angle_squared_gradient<double>(I, I), Eigen::Vector3d::Zero());
  // Near identity the atan2 form keeps full relative precision (acos of the trace would not).
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1e-7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(wbwam::rotation_angle_squared<double>(I, R), 1e-14, 1e-21);
}

TEST(FkLossGeodesic, LaneAtan2MatchesStdAtan2) {
  wbwam::pcg32 g(9u, 9u);
  auto check = [](double y, double x) {
    const double a = wbwam::detail::atan2_nonnegative(y, x), b = std::atan2(y, x);
    EXPECT_NEAR(a, b, 4 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::abs(b))) << y << ", " << x;
    if (b != 0) {
      EXPECT_NEAR(a / b, 1.0, 8 * std::numeric_limits<double>::epsilon()) << y << ", " << x;
    }
  };
  for (int k = 0; k < 100000; ++k) {
    const double y = std::abs(wbwam::standard_normal(g)) * std::pow(10.0, wbwam::uniform(g, -8, 2));
    const double x = wbwam::standard_normal(g) * std::pow(10.0, wbwam::uniform(g, -8, 2));
    check(y, x);
  }
  for (double y : {0.0, 1e-300, 1e-12, 0.5, 1.0, 1e10})
    for (double x : {-1e10, -1.0, -1e-12, 0.0, 1e-12, 0.41421356237309503, 1.0, 1e10}) check(y, x);
  check(1.0, 1.0);
  check(0.41421356237309503, 1.0);
}

TEST(FkLossGeodesic, GradientMatchesCentralDifferences) {
  wbwam::pcg32 g(3u, 4u);
  for (int k = 0; k < 50; ++k) {
    Eigen::Vector3d a(wbwam::standard_normal(g), wbwam::standard_normal(g), wbwam::standard_normal(g));
    Eigen::Vector3d b(wbwam::standard_normal(g), wbwam::standard_normal(g), wbwam::standard_normal(g));
    const Eigen::Matrix3d R_hat = Eigen::AngleAxisd(wbwam::uniform(g, 0.0, 3.0), b.normalized()).toRotationMatrix();
    const Eigen::Matrix3d R = Eigen::AngleAxisd(wbwam::uniform(g, 0.01, 2.8), a.normalized()).toRotationMatrix() * R_hat;
    const Eigen::Vector3d grad = wbwam::rotation_angle_squared_gradient<double>(R_hat, R);
    const double h = 1e-6;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Matrix3d Rp = Eigen::AngleAxisd(h, Eigen::Vector3d::Unit(c)).toRotationMatrix() * R_hat;
      const Eigen::Matrix3d Rm = Eigen::AngleAxisd(-h, Eigen::Vector3d::Unit(c)).toRotationMatrix() * R_hat;
      const double fd = (wbwam::rotation_angle_squared<double>(Rp, R) - wbwam::rotation_angle_squared<double>(Rm, R)) / (2 * h);
      EXPECT_NEAR(grad(c), fd, 1e-6 * (1 + std::abs(fd)));
    }
  }
}

TEST(FkLoss, GradientMatchesCentralDifferencesWithMaskedAndClippedJoints) {
  fixture f;
  batch_storage s = random_batch(f.g, 2, 3);
  const int off = 0;
  // Sample 0, step 1: left elbow dim padded. Sample 1, step 2: the whole step padded.
  s.dim_pad[std::size_t((0 * 3 + 1) * D + off + isaaclab_index("left_elbow_joint"))] = 1;
  s.step_pad[std::size_t(1 * 3 + 2)] = 1;
  // Sample 1, step 0: right knee target far outside the q01/q99 range -> clipped (|normalized| > 5).
  s.target[std::size_t((1 * 3 + 0) * J + isaaclab_index("right_knee_joint"))] = 4.0;
  // Layout padding dims are padded as in the reference data.
  for (int bt = 0; bt < 6; ++bt)
    for (int d = 72; d < D; ++d) s.dim_pad[std::size_t(bt * D + d)] = 1;

  std::vector<double> grad(s.v_hat.size(), -1.0);
  const auto r = wbwam::fk_loss_value_and_gradient(f.loss, f.data, s.view(), grad.data());
  EXPECT_GT(r.loss, 0.0);
  EXPECT_GT(r.metrics.clipped_joint_ratio, 0.0);
  double max_abs = 0;
  for (std::size_t k = 0; k < grad.size(); ++k) {
    const int d = int(k % D);
    if (d >= J) {
      EXPECT_EQ(grad[k], 0.0) << "non-body dim " << d;
      continue;
    }
    const double h = 1e-6, keep = s.v_hat[k];
    s.v_hat[k] = keep + h;
    const double lp = f.value(s);
    s.v_hat[k] = keep - h;
    const double lm = f.value(s);
    s.v_hat[k] = keep;
    const double fd = (lp - lm) / (2 * h);
    max_abs = std::max(max_abs, std::abs(fd));
    EXPECT_NEAR(grad[k], fd, 1e-7 + 1e-5 * std::abs(fd)) << "entry " << k << " (dim " << d << ")";
  }
  EXPECT_GT(max_abs, 1e-3);  // the check is not vacuous
  // Masked and clipped joints get exactly zero gradient.
  EXPECT_EQ(grad[std::size_t((0 * 3 + 1) * D + isaaclab_index("left_elbow_joint"))], 0.0);
  EXPECT_EQ(grad[std::size_t((1 * 3 + 0) * D + isaaclab_index("right_knee_joint"))], 0.0);
  for (int d = 0; d < J; ++d) EXPECT_EQ(grad[std::size_t((1 * 3 + 2) * D + d)], 0.0);
}

TEST(FkLoss, ZeroWhenVHatReproducesTheTarget) {
  fixture f;
  batch_storage s = random_batch(f.g, 3, 4);
  // v̂ = (y_σ − normalize(target)) / σ  =>  x̂0 = normalize(target)  =>  q̂ = q.
  for (int b = 0; b < 3; ++b)
    for (int t = 0; t < 4; ++t)
      for (int i = 0; i < J; ++i) {
        const std::size_t k = std::size_t((b * 4 + t) * D + i);
        const double y0 = f.norm.scale()(0, i) * s.target[std::size_t((b * 4 + t) * J + i)] + f.norm.offset()(0, i);
        s.v_hat[k] = (s.y_sigma[k] - y0) / s.sigma[std::size_t(b)];
      }
  std::vector<double> grad(s.v_hat.size());
  const auto r = wbwam::fk_loss_value_and_gradient(f.loss, f.data, s.view(), grad.data());
  EXPECT_NEAR(r.loss, 0.0, 1e-24);
  for (double x : grad) EXPECT_NEAR(x, 0.0, 1e-9);
  for (std::size_t gi = 0; gi < 3; ++gi) {
    EXPECT_NEAR(r.metrics.rmse_m[gi], 0.0, 1e-12);
    EXPECT_NEAR(r.metrics.orientation_rmse_deg[gi], 0.0, 1e-5);
    EXPECT_DOUBLE_EQ(r.metrics.valid_ratio[gi], 1.0);
  }
  // And a small deviation gives a positive loss.
  s.v_hat[5] += 0.1;
  EXPECT_GT(f.value(s), 1e-8);
}

TEST(FkLoss, LinksBehindAMaskedJointAreExcluded) {
  fixture f;
  batch_storage s = random_batch(f.g, 1, 2);
  const int knee = isaaclab_index("left_knee_joint");
  for (int t = 0; t < 2; ++t) s.dim_pad[std::size_t(t * D + knee)] = 1;
  const auto r = wbwam::fk_loss_value_and_gradient(f.loss, f.data, s.view(), nullptr);
  // lower group: left knee and left ankle-roll links depend on the knee -> 4 of 6 links valid.
  EXPECT_DOUBLE_EQ(r.metrics.valid_ratio[std::size_t(wbwam::fk_group::lower)], 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(r.metrics.valid_ratio[std::size_t(wbwam::fk_group::upper)], 1.0);
  const double base = r.loss;
  // Perturbing the masked joint (prediction, noisy input or target) changes nothing at all.
  for (std::vector<double>* field : {&s.v_hat, &s.y_sigma}) {
    (*field)[std::size_t(knee)] += 0.7;
    EXPECT_EQ(f.value(s), base);
  }
  s.target[std::size_t(knee)] += 0.2;
  EXPECT_EQ(f.value(s), base);
  // The left ankle pitch only feeds excluded links (ankle roll): no effect either.
  s.v_hat[std::size_t(isaaclab_index("left_ankle_pitch_joint"))] += 0.5;
  EXPECT_EQ(f.value(s), base);
  // The left hip yaw still feeds... nothing valid below the knee, but the hip-roll link is above it:
  // hip pitch moves the (valid) hip-roll link, so it must change the loss.
  s.v_hat[std::size_t(isaaclab_index("left_hip_pitch_joint"))] += 0.5;
  EXPECT_NE(f.value(s), base);
}

TEST(FkLoss, BatchIsTheWTauWeightedMeanOfSamples) {
  fixture f;
  batch_storage s = random_batch(f.g, 3, 2);
  s.w_tau = {0.3, 1.7, 0.0};
  const double total = f.value(s);
  double expect = 0;
  for (int b = 0; b < 3; ++b) {
    batch_storage one = random_batch(f.g, 1, 2);
    std::copy_n(s.v_hat.begin() + b * 2 * D, 2 * D, one.v_hat.begin());
    std::copy_n(s.y_sigma.begin() + b * 2 * D, 2 * D, one.y_sigma.begin());
    std::copy_n(s.target.begin() + b * 2 * J, 2 * J, one.target.begin());
    one.sigma = {s.sigma[std::size_t(b)]};
    one.w_tau = {1.0};
    expect += s.w_tau[std::size_t(b)] * f.value(one) / 3.0;
  }
  EXPECT_NEAR(total, expect, 1e-14 * (1 + std::abs(expect)));
  EXPECT_GT(total, 0.0);
}

// An independent re-computation of the value from the definition: its own un-normalization,
// its own joint-order map by name, FK poses of the 13 links, Eigen's AngleAxis for the angle.
TEST(FkLoss, ValueMatchesAnIndependentComputation) {
  fixture f;
  wbwam::fk_loss_parameters prm;
  prm.group_weights = {0.5, 2.0, 1.5};
  prm.orientation_weight = 0.7;
  wbwam::normalizer stepwise = make_normalizer(f.g, 5);  // step-wise, horizon 5 >= T = 3
  wbwam::fk_loss_model<Model> loss(g1_model(), stepwise, prm);
  wbwam::fk_loss_data<Model> data(loss, 2, 3);
  batch_storage s = random_batch(f.g, 2, 3);
  s.dim_pad[std::size_t((1 * 3 + 1) * D + isaaclab_index("waist_yaw_joint"))] = 1;  // kills torso + upper at that step
  const auto r = wbwam::fk_loss_value_and_gradient(loss, data, s.view(), nullptr);

  const Model& m = g1_model();
  Model::data_type fk_hat(m), fk(m);
  const char* groups[3][6] = {{"left_shoulder_roll_link", "left_elbow_link", "left_wrist_yaw_link",
                               "right_shoulder_roll_link", "right_elbow_link", "right_wrist_yaw_link"},
                              {"left_hip_roll_link", "left_knee_link", "left_ankle_roll_link", "right_hip_roll_link",
                               "right_knee_link", "right_ankle_roll_link"},
                              {"torso_link", nullptr, nullptr, nullptr, nullptr, nullptr}};
  auto chain_has = [&](const char* link, int model_joint) {
    for (int b = m.frame_body(m.frame_id(link)); b >= 0; b = m.parent(b))
      if (b == model_joint) return true;
    return false;
  };
  double pos = 0, ori = 0;
  for (int b = 0; b < 2; ++b) {
    double P = 0, O = 0;
    for (int gi = 0; gi < 3; ++gi) {
      double sp = 0, so = 0;
      int n = 0;
      for (int t = 0; t < 3; ++t) {
        Eigen::VectorXd q_hat(29), q(29);
        std::vector<bool> bad(29, false);
        for (int j = 0; j < 29; ++j) {
          const int i = isaaclab_index(m.joint_name(j));
          const int bt = b * 3 + t;
          bad[std::size_t(j)] = s.dim_pad[std::size_t(bt * D + i)] != 0;
          const double sc = stepwise.scale()(t, i), of = stepwise.offset()(t, i);
          const double x0 = s.y_sigma[std::size_t(bt * D + i)] - s.sigma[std::size_t(b)] * s.v_hat[std::size_t(bt * D + i)];
          const double zero = wbwam::g1::default_pose_sdk[std::size_t(j)];  // model order = SDK order
          q_hat(j) = bad[std::size_t(j)] ? 0.0 : (x0 - of) / sc + zero;
          q(j) = bad[std::size_t(j)] ? 0.0 : s.target[std::size_t(bt * J + i)] + zero;
        }
        wbwam::forward_kinematics(m, fk_hat, q_hat);
        wbwam::forward_kinematics(m, fk, q);
        for (const char* link : groups[gi]) {
          if (!link) continue;
          bool ok = true;
          for (int j = 0; j < 29; ++j) ok = ok && !(bad[std::size_t(j)] && chain_has(link, j));
          if (!ok) continue;
          const int fr = m.frame_id(link);
          ++n;
          sp += (fk_hat.X_root_frame[std::size_t(fr)].p - fk.X_root_frame[std::size_t(fr)].p).squaredNorm();
          const double th = Eigen::AngleAxisd(Eigen::Matrix3d(fk_hat.X_root_frame[std::size_t(fr)].R.transpose() *
                                                              fk.X_root_frame[std::size_t(fr)].R))
                                .angle();
          so += th * th;
        }
      }
      const double cnt = n > 0 ? n : 1;
      P += prm.group_weights[std::size_t(gi)] * sp / cnt / (0.3 * 0.3);
      O += prm.group_weights[std::size_t(gi)] * so / cnt / (0.4 * 0.4);
    }
    pos += s.w_tau[std::size_t(b)] * P / 2;
    ori += s.w_tau[std::size_t(b)] * O / 2;
  }
  const double expect = 0.05 * (pos + 0.7 * ori);
  EXPECT_NEAR(r.loss, expect, 1e-12 * expect);
  EXPECT_NEAR(r.metrics.loss_fk_position, pos, 1e-12 * pos);
  EXPECT_NEAR(r.metrics.loss_fk_orientation, ori, 1e-12 * ori);
  EXPECT_NEAR(r.metrics.loss_fk_weighted, r.loss, 1e-15);
  EXPECT_DOUBLE_EQ(r.metrics.valid_ratio[std::size_t(wbwam::fk_group::torso)], 5.0 / 6.0);
}

// The compiled-in G1 runs the simd<4> lane path (4 steps per FK); it must agree with the scalar
// path on the URDF-built model, also for a horizon that is not a multiple of 4, with masks.
TEST(FkLoss, LanePathOnTheCompiledG1MatchesTheScalarPath) {
  fixture f;
  using Static = wbwam::robots::g1_29dof_rev_1_0<double>;
  static_assert(wbwam::detail::fk_loss_use_lanes<Static>);
  static_assert(!wbwam::detail::fk_loss_use_lanes<Model>);
  const wbwam::fk_loss_model<Static> loss(Static{}, f.norm);
  wbwam::fk_loss_data<Static> data(loss, 3, 7);
  for (int T : {1, 4, 5, 7}) {
    batch_storage s = random_batch(f.g, 3, T);
    s.dim_pad[std::size_t(isaaclab_index("right_elbow_joint"))] = 1;
    s.step_pad[std::size_t(2 * T - 1)] = 1;
    s.target[std::size_t(((2 * T) + T / 2) * J + isaaclab_index("left_hip_roll_joint"))] = 5.0;  // clipped
    std::vector<double> g_lane(s.v_hat.size()), g_scalar(s.v_hat.size());
    const auto a = wbwam::fk_loss_value_and_gradient(loss, data, s.view(), g_lane.data());
    const auto b = wbwam::fk_loss_value_and_gradient(f.loss, f.data, s.view(), g_scalar.data());
    EXPECT_NEAR(a.loss, b.loss, 1e-13 * b.loss) << "T = " << T;
    EXPECT_GT(b.loss, 0.0);
    for (std::size_t k = 0; k < g_lane.size(); ++k) ASSERT_NEAR(g_lane[k], g_scalar[k], 1e-12) << "T = " << T << ", entry " << k;
    for (std::size_t g = 0; g < 3; ++g) {
      EXPECT_NEAR(a.metrics.rmse_m[g], b.metrics.rmse_m[g], 1e-13);
      EXPECT_NEAR(a.metrics.orientation_rmse_deg[g], b.metrics.orientation_rmse_deg[g], 1e-10);
      EXPECT_EQ(a.metrics.valid_ratio[g], b.metrics.valid_ratio[g]);
    }
    EXPECT_EQ(a.metrics.clipped_joint_ratio, b.metrics.clipped_joint_ratio);
  }
}

TEST(FkLoss, RejectsBadInput) {
  fixture f;
  batch_storage s = random_batch(f.g, 2, 3);
  std::vector<double> grad(s.v_hat.size());
  // Workspace too small.
  wbwam::fk_loss_data<Model> tiny(f.loss, 1, 3);
  EXPECT_THROW((void)wbwam::fk_loss_value_and_gradient(f.loss, tiny, s.view(), grad.data()), wbwam::error);
  // Non-finite target at a valid joint, and NaN v̂.
  s.target[3] = std::nan("");
  EXPECT_THROW((void)f.value(s), wbwam::error);
  s.target[3] = 0.1;
  s.v_hat[2] = INFINITY;
  EXPECT_THROW((void)f.value(s), wbwam::error);
  s.v_hat[2] = 0.0;
  // ... but NaN behind a mask is fine (it is never used).
  s.dim_pad[2] = 1;
  s.v_hat[2] = std::nan("");
  EXPECT_NO_THROW((void)f.value(s));
  // Step-wise stats shorter than the horizon.
  wbwam::normalizer short_stats = make_normalizer(f.g, 2);
  wbwam::fk_loss_model<Model> loss2(g1_model(), short_stats);
  wbwam::fk_loss_data<Model> data2(loss2, 2, 3);
  EXPECT_THROW((void)wbwam::fk_loss_value_and_gradient(loss2, data2, s.view(), nullptr), wbwam::error);
  // Not a q01/q99 normalizer; bad parameters; a model without the G1 joints.
  EXPECT_THROW(wbwam::fk_loss_model<Model>(g1_model(), wbwam::normalizer()), wbwam::error);
  wbwam::fk_loss_parameters bad;
  bad.position_scale = 0;
  EXPECT_THROW(wbwam::fk_loss_model<Model>(g1_model(), f.norm, bad), wbwam::error);
  const Model hand = wbwam::build_model<double>(
      wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/wuji_hand/left.urdf"));
  EXPECT_THROW(wbwam::fk_loss_model<Model>(hand, f.norm), wbwam::error);
}

}  // namespace
