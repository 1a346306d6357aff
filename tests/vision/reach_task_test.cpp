// SPDX-License-Identifier: BSD-3-Clause
// vision/reach_task.hpp: a generated demonstration touches the ball (FK of its last row), its hand
// follows the minimum-jerk path (FK of every row against the closed form), stays within the joint
// limits, the ball is visible in the first frame (red pixels where it projects), the ball position
// changes the first frame, and the episode is valid with frames at one per 4 rows and camera poses.
#include <gtest/gtest.h>

#include <cmath>

#include "wbwam/layout/g1_action.hpp"
#include "wbwam/render/camera.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/vision/reach_task.hpp"

namespace {

using namespace wbwam;
using G1 = robots::g1<double>;

int red_pixels(const std::vector<std::uint8_t>& px, std::size_t frame, int size) {
  int n = 0;
  const std::size_t fb = std::size_t(size * size * 3);
  for (std::size_t i = 0; i < std::size_t(size * size); ++i) {
    const auto* p = px.data() + frame * fb + 3 * i;
    n += (p[0] > 120 && p[1] < 70 && p[2] < 70) ? 1 : 0;
  }
  return n;
}

TEST(ReachTask, DemonstrationTouchesTheBallAlongAMinimumJerkPath) {
  for (const auto hand : {vision::reach_hand::left, vision::reach_hand::right}) {
    const double side = hand == vision::reach_hand::left ? 1.0 : -1.0;
    const Eigen::Vector3d ball(0.34, side * 0.16, 0.12);
    const auto d = vision::generate_reach_demo(hand, ball, "demo");
    const auto& e = d.episode;
    EXPECT_EQ(e.text, hand == vision::reach_hand::left ? "touch the red ball with the left hand"
                                                       : "touch the red ball with the right hand");
    EXPECT_EQ(e.rows.rows(), 49);
    EXPECT_EQ(e.video.frames, 13);
    EXPECT_EQ(e.video.row_stride, 4);
    EXPECT_NO_THROW(data::validate(e, "test"));
    EXPECT_LT(d.final_distance, 1e-3);
    EXPECT_LT(d.max_ik_error, 2e-3);
    EXPECT_TRUE(d.ball_in_first_frame);
    // FK of every row: the hand on p0 + (ball − p0) s(k / 28), then held; joints within limits.
    const G1 model{};
    G1::data_type data(model);
    const int f = model.frame_id(vision::reach_frame(hand));
    Eigen::Matrix<double, 29, 1> q;
    Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
    for (index_t k = 0; k < e.rows.rows(); ++k) {
      g1::body_sdk_from_action(e.rows.row(k).cast<double>(), q);
      for (int j = 0; j < 29; ++j) {
        ASSERT_GE(q(j), model.lower(j) - 1e-6) << "row " << k << " joint " << j;  // float rows
        ASSERT_LE(q(j), model.upper(j) + 1e-6) << "row " << k << " joint " << j;
      }
      forward_kinematics(model, data, q);
      const Eigen::Vector3d p = frame_pose(model, data, f).p;
      if (k == 0) p0 = p;
      const double s = minimum_jerk(double(k) / 28.0).s;
      EXPECT_LT((p - (p0 + (ball - p0) * s)).norm(), 2e-3) << "row " << k;
      for (int j = 0; j < 12; ++j) EXPECT_NEAR(q(j), g1::default_pose_sdk[std::size_t(j)], 1e-6);  // legs still
    }
    // Row 0 is the default pose; the root holds still.
    EXPECT_LT(e.rows.row(0).head(29).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_EQ(e.rows.middleCols(29, 3).cwiseAbs().maxCoeff(), 0.0f);
    // The ball shows in frame 0: red pixels, and its centre pixel is red.
    EXPECT_GT(red_pixels(e.video.pixels, 0, 32), 3);
    const Eigen::Vector3d cpos(e.video.camera[0], e.video.camera[1], e.video.camera[2]);
    const Eigen::Quaterniond cq(e.video.camera[3], e.video.camera[4], e.video.camera[5], e.video.camera[6]);
    transform<double> X;
    X.R = cq.normalized().toRotationMatrix();
    X.p = cpos;
    const auto pr = render::project(render::d435_colour_camera(32, 32), X, d.ball_world);
    ASSERT_TRUE(pr.in_image);
    const std::size_t px = 3 * (std::size_t(pr.v) * 32 + std::size_t(pr.u));
    EXPECT_GT(e.video.pixels[px], 120);
    EXPECT_LT(e.video.pixels[px + 1], 70);
    // The ball appears on the hand's side of the image (left hand: left half).
    EXPECT_EQ(pr.u < 16, hand == vision::reach_hand::left);
  }
}

TEST(ReachTask, BallPositionChangesTheFirstFrameAndSourcesMaskTheBody) {
  const auto a = vision::generate_reach_demo(vision::reach_hand::left, {0.30, 0.10, 0.05}, "a");
  const auto b = vision::generate_reach_demo(vision::reach_hand::left, {0.38, 0.24, 0.20}, "b", "video_hand");
  const std::size_t fb = 32 * 32 * 3;
  int differ = 0;
  for (std::size_t i = 0; i < fb; ++i) differ += a.episode.video.pixels[i] != b.episode.video.pixels[i] ? 1 : 0;
  EXPECT_GT(differ, 20);
  // video_body_hand annotates body, root and hands; video_hand the hands only.
  EXPECT_EQ(a.episode.mask.leftCols(72).minCoeff(), 1);
  EXPECT_EQ(b.episode.mask.leftCols(32).maxCoeff(), 0);
  EXPECT_EQ(b.episode.mask.middleCols(32, 40).minCoeff(), 1);
  EXPECT_EQ(b.episode.source, "video_hand");
  // The fingers of the touching hand close along the same profile; the other hand's stay 0.
  EXPECT_NEAR(a.episode.rows(48, 32), 0.3f, 1e-6);
  EXPECT_EQ(a.episode.rows(48, 52), 0.0f);
  // Seeded batches alternate hands and are reproducible.
  const auto d1 = vision::generate_reach_demos(4, 7, "r/");
  const auto d2 = vision::generate_reach_demos(4, 7, "r/");
  ASSERT_EQ(d1.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(d1[i].episode.name, "r/" + std::to_string(i));
    EXPECT_EQ(d1[i].hand, i % 2 == 0 ? vision::reach_hand::left : vision::reach_hand::right);
    EXPECT_EQ(d1[i].episode.video.pixels, d2[i].episode.video.pixels);
    EXPECT_TRUE(d1[i].ball_root.isApprox(d2[i].ball_root));
    EXPECT_LT(d1[i].final_distance, 1e-3);
  }
}

TEST(ReachTask, BadOptionsAndABallOutOfViewAreRefused) {
  vision::reach_task_options o;
  o.rows = 40;
  EXPECT_THROW(vision::generate_reach_demo(vision::reach_hand::left, {0.3, 0.1, 0.1}, "x", "video_body_hand", o),
               wbwam::error);
  EXPECT_THROW(vision::generate_reach_demo(vision::reach_hand::left, {0.3, 0.1, 0.1}, "x", "text_body"), wbwam::error);
  try {
    vision::generate_reach_demo(vision::reach_hand::left, {-0.4, 0.1, 0.1}, "behind");
    ADD_FAILURE();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the first frame"), std::string::npos) << e.what();
  }
}

TEST(ReachTask, ReachDistanceScoresARowByForwardKinematics) {
  const auto d = vision::generate_reach_demo(vision::reach_hand::right, {0.34, -0.16, 0.12}, "r0");
  // The recorded last row touches the ball (the generator's own distance, from its joint vector).
  const index_t last = d.episode.rows.rows() - 1;
  EXPECT_NEAR(vision::reach_distance(d, d.episode.rows.row(last).cast<double>()), d.final_distance, 1e-4);
  EXPECT_LT(vision::reach_distance(d, d.episode.rows.row(last).cast<double>()), 1e-3);
  // Row 0 is the default pose: the distance is |p0 − ball| with p0 the hand frame's FK (closed path).
  G1 m;
  G1::data_type fk(m);
  Eigen::Matrix<double, 29, 1> q;
  for (std::size_t j = 0; j < g1::body_dof; ++j) q(Eigen::Index(j)) = g1::default_pose_sdk[j];
  forward_kinematics(m, fk, q);
  const Eigen::Vector3d p0 = frame_pose(m, fk, m.frame_id("right_rubber_hand")).p;
  EXPECT_NEAR(vision::reach_distance(d, d.episode.rows.row(0).cast<double>()), (p0 - d.ball_root).norm(), 1e-5);
  Eigen::RowVectorXd bad = d.episode.rows.row(0).cast<double>();
  bad(3) = std::nan("");
  EXPECT_THROW((void)vision::reach_distance(d, bad), wbwam::error);
}

TEST(ReachTask, BatchesRedrawABallOutsideTheFirstFrame) {
  // The visibility test against the rendered frame: a visible ball leaves red pixels in frame 0.
  EXPECT_TRUE(vision::reach_ball_in_first_frame({0.34, 0.16, 0.12}));
  EXPECT_FALSE(vision::reach_ball_in_first_frame({-0.4, 0.1, 0.1}));
  // A region reaching far out of the camera's field: the batch redraws, keeping the pcg32 order.
  vision::reach_task_options o;
  o.region.upper.y() = 0.9;
  pcg32 g(3);
  std::vector<Eigen::Vector3d> visible;
  int invisible = 0;
  for (std::size_t i = 0; visible.size() < 6; ++i) {
    const auto h = visible.size() % 2 == 0 ? vision::reach_hand::left : vision::reach_hand::right;
    const Eigen::Vector3d b = vision::draw_ball(g, h, o.region);
    if (vision::reach_ball_in_first_frame(b, o))
      visible.push_back(b);
    else
      ++invisible;
  }
  EXPECT_GT(invisible, 0);  // the seed exercises the redraw
  const auto demos = vision::generate_reach_demos(6, 3, "r", "video_body_hand", o);
  ASSERT_EQ(demos.size(), 6u);
  for (std::size_t i = 0; i < demos.size(); ++i) {
    EXPECT_EQ(demos[i].ball_root, visible[i]) << i;
    EXPECT_TRUE(demos[i].ball_in_first_frame);
    EXPECT_GT(red_pixels(demos[i].episode.video.pixels, 0, o.image_size), 0) << i;
  }
  // A region wholly behind the robot is refused after a bounded number of draws.
  o.region.lower = {-0.6, 0.06, 0.02};
  o.region.upper = {-0.5, 0.26, 0.22};
  try {
    vision::generate_reach_demos(1, 3, "r", "video_body_hand", o);
    ADD_FAILURE();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("no ball of the region inside frame 0"), std::string::npos) << e.what();
  }
}

}  // namespace
