// SPDX-License-Identifier: BSD-3-Clause
// Implementation of vision/reach_task.hpp.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <span>

#include "wbwam/core/random.hpp"
#include "wbwam/layout/g1_action.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/render/camera.hpp"
#include "wbwam/render/rasterizer.hpp"
#include "wbwam/render/window.hpp"
#include "wbwam/robots/g1.hpp"

namespace wbwam::vision {

inline std::string reach_instruction(reach_hand h) {
  return h == reach_hand::left ? "touch the red ball with the left hand" : "touch the red ball with the right hand";
}

inline std::string_view reach_frame(reach_hand h) {
  return h == reach_hand::left ? std::string_view("left_rubber_hand") : std::string_view("right_rubber_hand");
}

template <class G>
Eigen::Vector3d draw_ball(G& g, reach_hand hand, const ball_region& r) {
  Eigen::Vector3d b;
  for (int i = 0; i < 3; ++i) b(i) = uniform(g, r.lower(i), r.upper(i));
  if (hand == reach_hand::right) b.y() = -b.y();
  return b;
}

namespace detail {

/// SDK indices: waist 12..14, left arm 15..21, right arm 22..28 (layout/joint_order.hpp).
inline std::array<std::uint8_t, g1::body_dof> reach_active_joints(reach_hand h) {
  std::array<std::uint8_t, g1::body_dof> a{};
  for (int j = 12; j <= 14; ++j) a[std::size_t(j)] = 1;
  const int first = h == reach_hand::left ? 15 : 22;
  for (int j = first; j < first + 7; ++j) a[std::size_t(j)] = 1;
  return a;
}

inline void check_reach_options(const reach_task_options& o) {
  WBWAM_CHECK(o.image_size > 0, "reach task: image_size: expected > 0, got ", o.image_size);
  WBWAM_CHECK(o.rows >= 34 && (o.rows - 1) % 4 == 0, "reach task: rows: expected >= 34 and 1 + 4k (frames at one per 4 rows), got ",
              o.rows);
  WBWAM_CHECK(o.reach_rows >= 1 && o.reach_rows < o.rows, "reach task: reach_rows: expected in [1, ", o.rows - 1, "], got ",
              o.reach_rows);
  WBWAM_CHECK(std::isfinite(o.ball_radius) && o.ball_radius > 0, "reach task: ball_radius: expected > 0, got ", o.ball_radius);
  WBWAM_CHECK(std::isfinite(o.fps) && o.fps > 0, "reach task: fps: expected > 0, got ", o.fps);
  WBWAM_CHECK(std::isfinite(o.finger_close), "reach task: finger_close: expected a finite angle, got ", o.finger_close);
  WBWAM_CHECK((o.region.lower.array() <= o.region.upper.array()).all() && o.region.lower.allFinite() &&
                  o.region.upper.allFinite(),
              "reach task: region: expected finite lower <= upper");
}

}  // namespace detail

inline double reach_distance(const reach_demo& demo, const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  using G1 = robots::g1<double>;
  const G1 model{};
  typename G1::data_type data(model);
  Eigen::Matrix<double, 29, 1> q;
  g1::body_sdk_from_action(row, q);
  WBWAM_CHECK(q.allFinite(), "reach_distance: episode '", demo.episode.name, "': expected finite body joints in the row");
  forward_kinematics(model, data, q);
  return (frame_pose(model, data, model.frame_id(reach_frame(demo.hand))).p - demo.ball_root).norm();
}

inline bool reach_ball_in_first_frame(const Eigen::Vector3d& ball_root, const reach_task_options& o) {
  detail::check_reach_options(o);
  WBWAM_CHECK(ball_root.allFinite(), "reach_ball_in_first_frame: expected a finite ball position");
  using G1 = robots::g1<double>;
  const G1 model{};
  typename G1::data_type data(model);
  Eigen::Matrix<double, 29, 1> q;
  for (std::size_t j = 0; j < g1::body_dof; ++j) q(Eigen::Index(j)) = g1::default_pose_sdk[j];
  const Eigen::Matrix<double, 20, 1> hand = Eigen::Matrix<double, 20, 1>::Zero();
  data::episode::table row = data::episode::table::Zero(1, data::row_dim);
  g1::assemble_action(q, Eigen::Vector3d::Zero(), hand, hand, row.row(0));
  render::head_camera_renderer<G1> cam(model, render::d435_colour_camera(o.image_size, o.image_size));
  const render::root_pose pose0 = render::window_root_pose(cam, row, 0);
  const transform<double> X0 = render::world_from_root(pose0);
  const Eigen::Vector3d ball_world = X0.R * ball_root + X0.p;
  return render::project(cam.camera(), render::head_camera_pose(model, data, q, pose0), ball_world).in_image;
}

inline reach_demo generate_reach_demo(reach_hand hand, const Eigen::Vector3d& ball_root, const std::string& name,
                                      const std::string& source, const reach_task_options& o) {
  detail::check_reach_options(o);
  WBWAM_CHECK(ball_root.allFinite(), "reach task '", name, "': expected a finite ball position");
  WBWAM_CHECK(source == "video_body_hand" || source == "video_hand", "reach task '", name,
              "': source: expected video_body_hand or video_hand, got '", source, "'");
  using G1 = robots::g1<double>;
  using L = g1_wuji_layout;
  const G1 model{};
  typename G1::data_type data(model);
  const int frame = model.frame_id(reach_frame(hand));
  const auto active = detail::reach_active_joints(hand);

  Eigen::Matrix<double, 29, 1> q;
  for (std::size_t j = 0; j < g1::body_dof; ++j) q(Eigen::Index(j)) = g1::default_pose_sdk[j];
  forward_kinematics(model, data, q);
  const Eigen::Vector3d p0 = frame_pose(model, data, frame).p;

  reach_demo d;
  d.hand = hand;
  d.ball_root = ball_root;
  data::episode& e = d.episode;
  e.name = name;
  e.source = source;
  e.text = reach_instruction(hand);
  e.fps = o.fps;
  e.rows = data::episode::table::Zero(o.rows, data::row_dim);
  e.mask = data::episode::mask_table::Zero(o.rows, data::row_dim);
  const Eigen::Vector3d root = Eigen::Vector3d::Zero();  // roll, pitch, yaw rate: the pelvis holds still
  Eigen::Matrix<double, 20, 1> left = Eigen::Matrix<double, 20, 1>::Zero(), right = left;
  std::vector<Eigen::Matrix<double, 29, 1>> qs(static_cast<std::size_t>(o.rows));
  for (index_t k = 0; k < o.rows; ++k) {
    const double tau = static_cast<double>(k) / static_cast<double>(o.reach_rows);
    const Eigen::Vector3d target = minimum_jerk_point(p0, ball_root, tau);
    const dls_ik_result r = dls_position_ik(model, data, frame, target, q, o.ik, active);
    d.max_ik_error = std::max(d.max_ik_error, r.error);
    qs[std::size_t(k)] = q;
    const double c = o.finger_close * minimum_jerk(tau).s;
    (hand == reach_hand::left ? left : right).setConstant(c);
    g1::assemble_action(q, root, left, right, e.rows.row(k));
    const index_t first = source == "video_hand" ? index_t(L::offset<"left_hand">) : 0;
    for (index_t dm = first; dm < index_t(L::semantic_dim); ++dm) e.mask(k, dm) = 1;
  }
  forward_kinematics(model, data, q);
  d.final_distance = (frame_pose(model, data, frame).p - ball_root).norm();

  // Frames at rows 0, 4, 8, … from the head camera, the ball in the world.
  render::head_camera_renderer<G1> cam(model, render::d435_colour_camera(o.image_size, o.image_size));
  const render::root_pose pose0 = render::window_root_pose(cam, e.rows, 0);
  const transform<double> X0 = render::world_from_root(pose0);
  d.ball_world = X0.R * ball_root + X0.p;
  render::scene s;
  s.spheres.push_back({d.ball_world, o.ball_radius, {0.90, 0.10, 0.10}});
  auto& v = e.video;
  v.frames = (o.rows - 1) / 4 + 1;
  v.height = v.width = o.image_size;
  v.row_stride = 4;
  v.pixels.resize(v.bytes());
  v.camera.clear();
  const std::size_t fb = static_cast<std::size_t>(o.image_size * o.image_size * 3);
  for (index_t f = 0; f < v.frames; ++f) {
    const index_t k = 4 * f;
    const render::root_pose pose = render::window_root_pose(cam, e.rows, int(k));
    cam.render(qs[std::size_t(k)], pose, s, std::span<std::uint8_t>(v.pixels.data() + std::size_t(f) * fb, fb));
    const transform<double>& X = cam.camera_pose();
    const Eigen::Quaterniond qc(X.R);
    for (double c : {X.p.x(), X.p.y(), X.p.z(), qc.w(), qc.x(), qc.y(), qc.z()}) v.camera.push_back(float(c));
    if (f == 0) d.ball_in_first_frame = render::project(cam.camera(), X, d.ball_world).in_image;
  }
  WBWAM_CHECK(d.ball_in_first_frame, "reach task '", name, "': the ball at (", ball_root.x(), ", ", ball_root.y(), ", ",
              ball_root.z(), ") in the pelvis frame is outside the first frame");
  data::validate(e, "reach task");
  return d;
}

inline std::vector<reach_demo> generate_reach_demos(std::size_t n, std::uint64_t seed, const std::string& prefix,
                                                    const std::string& source, const reach_task_options& o) {
  pcg32 g(seed);
  std::vector<reach_demo> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const reach_hand h = i % 2 == 0 ? reach_hand::left : reach_hand::right;
    Eigen::Vector3d b = draw_ball(g, h, o.region);
    for (int tries = 1; !reach_ball_in_first_frame(b, o); ++tries) {
      WBWAM_CHECK(tries < 1000, "generate_reach_demos: demonstration ", i, ": no ball of the region inside frame 0 in ",
                  tries, " draws (check reach_task_options::region)");
      b = draw_ball(g, h, o.region);
    }
    out.push_back(generate_reach_demo(h, b, prefix + std::to_string(i), source, o));
  }
  return out;
}

}  // namespace wbwam::vision
