// SPDX-License-Identifier: BSD-3-Clause
// The rasteriser: a known point and a known link land on the closed-form pixel, frames are
// byte-identical across runs, the floor moves the right way when the root turns (and is fixed in
// the world when it steps), the z-buffer resolves occlusion, nothing behind the camera is drawn,
// and bad input is a clear error. With WBWAM_RENDER_PNG_DIR set, a few frames are written as PNG.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <string>

#include "error_of.hpp"
#include "wbwam/io/png.hpp"
#include "wbwam/render.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;
using G1 = robots::g1<double>;
using Q = Eigen::Matrix<double, 29, 1>;

struct image_view {
  const std::vector<std::uint8_t>& px;
  int w;
  const std::uint8_t* at(int i, int j) const { return &px[3 * (std::size_t(i) * std::size_t(w) + std::size_t(j))]; }
};

render::scene empty_scene() {
  render::scene s;
  s.floor.enabled = false;
  s.draw_robot = false;
  s.sky = {0, 0, 0};
  return s;
}

// Right arm raised forward into view (SDK indices: 22 right shoulder pitch, 25 right elbow).
Q right_arm_raised() {
  Q q = g1::default_pose_sdk_vector<double>();
  q(22) = -0.6;
  q(25) = 0.8;
  return q;
}

void maybe_write(const std::string& name, const std::vector<std::uint8_t>& px, int w, int h) {
  if (const char* dir = std::getenv("WBWAM_RENDER_PNG_DIR")) io::write_png(std::string(dir) + "/" + name, px, w, h, 3);
}

TEST(RenderRasterizer, SmallSphereLandsOnTheClosedFormPixel) {
  G1 model;
  const auto cam = render::d435_colour_camera(32, 32);
  render::head_camera_renderer<G1> r(model, cam, 1);
  auto s = empty_scene();
  (void)r.render(g1::default_pose_sdk_vector<double>(), render::root_pose{}, s);
  const auto X = r.camera_pose();
  // the point whose pinhole image is the centre of pixel (row 9, column 21), at depth 1.5 m
  const double d = 1.5, u = 21.5, v = 9.5;
  const Eigen::Vector3d p_opt((u - cam.cx) / cam.fx * d, (v - cam.cy) / cam.fy * d, d);
  const Eigen::Vector3d p_link(p_opt.z(), -p_opt.x(), -p_opt.y());
  s.spheres.push_back({X.p + X.R * p_link, 0.015, {1, 0, 0}});
  const auto img = r.render(g1::default_pose_sdk_vector<double>(), render::root_pose{}, s);
  image_view iv{img, 32};
  int lit = 0;
  for (int i = 0; i < 32; ++i)
    for (int j = 0; j < 32; ++j)
      if (iv.at(i, j)[0] > 0) {
        ++lit;
        EXPECT_EQ(i, 9);
        EXPECT_EQ(j, 21);
      }
  EXPECT_EQ(lit, 1);  // 3 cm at 1.5 m is under a pixel: exactly the expected one is hit
  EXPECT_EQ(iv.at(9, 21)[1], 0);
}

TEST(RenderRasterizer, RaisedRightHandIsSeenWhereItsFrameProjects) {
  G1 model;
  const auto cam = render::d435_colour_camera(32, 32);
  render::head_camera_renderer<G1> r(model, cam);
  render::scene s;
  const auto img = r.render(right_arm_raised(), render::root_pose{}, s);
  maybe_write("right_hand_raised_32.png", img, 32, 32);
  // the hand block's centre: right_rubber_hand origin + (0.05, 0, 0) in that frame
  const auto& Xh = r.data().X_root_frame[std::size_t(model.frame_id("right_rubber_hand"))];
  const auto Xr = render::world_from_root(render::root_pose{});
  const Eigen::Vector3d c = Xr.R * (Xh.p + Xh.R * Eigen::Vector3d(0.05, 0, 0)) + Xr.p;
  const auto pr = render::project(cam, r.camera_pose(), c);
  ASSERT_TRUE(pr.in_image) << "u " << pr.u << " v " << pr.v;
  EXPECT_GT(pr.u, 16.0);  // the right hand is right of the image centre
  const auto* px = image_view{img, 32}.at(int(pr.v), int(pr.u));
  // the hand's albedo (0.95, 0.66, 0.32): orange, unlike the floor, the limbs or the sky
  EXPECT_GT(px[0], 2 * px[2]) << int(px[0]) << " " << int(px[1]) << " " << int(px[2]);
  EXPECT_GT(px[0], px[1]);
  // the mirror pixel (left half) shows no hand: the left arm hangs down, out of view
  const auto* mirror = image_view{img, 32}.at(int(pr.v), 31 - int(pr.u));
  EXPECT_LT(mirror[0], 2 * mirror[2]);
}

TEST(RenderRasterizer, FramesAreByteIdenticalAcrossRuns) {
  G1 model;
  render::scene s;
  s.spheres.push_back({Eigen::Vector3d(0.5, -0.1, 0.35), 0.05, {0.9, 0.1, 0.1}});
  s.boxes.push_back({Eigen::Vector3d(0.9, 0.3, 0.1), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0.1, 0.1), {0.1, 0.3, 0.9}});
  render::root_pose root;
  root.yaw = 0.2;
  render::head_camera_renderer<G1> a(model, render::d435_colour_camera(64, 64));
  render::head_camera_renderer<G1> b(model, render::d435_colour_camera(64, 64));
  const auto f1 = a.render(right_arm_raised(), root, s);
  (void)a.render(g1::default_pose_sdk_vector<double>(), render::root_pose{}, render::scene{});  // dirty the buffers
  const auto f2 = a.render(right_arm_raised(), root, s);
  const auto f3 = b.render(right_arm_raised(), root, s);
  EXPECT_EQ(f1, f2);
  EXPECT_EQ(f1, f3);
  maybe_write("determinism_64.png", f1, 64, 64);
}

// Horizontal shift s (pixels) minimising the squared difference img1(i, j) − img0(i, j − s) over the
// rows [r0, r1).
int best_shift(const std::vector<std::uint8_t>& img0, const std::vector<std::uint8_t>& img1, int w, int r0, int r1) {
  int best = 0;
  double best_e = std::numeric_limits<double>::infinity();
  const int smax = 12;
  for (int sft = -smax; sft <= smax; ++sft) {
    double e = 0;
    for (int i = r0; i < r1; ++i)
      for (int j = smax; j < w - smax; ++j)
        for (int c = 0; c < 3; ++c) {
          const double dlt = double(img1[3 * std::size_t(i * w + j) + std::size_t(c)]) -
                             double(img0[3 * std::size_t(i * w + j - sft) + std::size_t(c)]);
          e += dlt * dlt;
        }
    if (e < best_e) best_e = e, best = sft;
  }
  return best;
}

// A yaw δ of the root turns the camera about the world vertical, which in the optical frame of a
// camera pitched down by θ is (0, −cos θ, −sin θ); a ray through the principal point then moves by
// u' − u = fx · δ · cos θ (first order; the 5 cm lever arm of the camera about the pelvis axis adds
// under 0.1 px at 128 px). Yaw left (δ > 0) → the floor shifts right.
TEST(RenderRasterizer, FloorShiftsRightWhenTheRootYawsLeft) {
  G1 model;
  const int W = 128;
  const auto cam = render::d435_colour_camera(W, W);
  render::head_camera_renderer<G1> r(model, cam);
  render::scene s;
  s.draw_robot = false;
  const Q q = Q::Zero();  // camera pitch θ = d435_joint's 0.8308 rad (pelvis and torso level)
  const double theta = 0.8307767239493009, delta = 0.06;
  render::root_pose root;
  const auto f0 = r.render(q, root, s);
  root.yaw = delta;
  const auto fl = r.render(q, root, s);
  root.yaw = -delta;
  const auto fr = r.render(q, root, s);
  const double expected = cam.fx * delta * std::cos(theta);  // ≈ 3.8 px
  const int left = best_shift(f0, fl, W, 48, 80), right = best_shift(f0, fr, W, 48, 80);
  EXPECT_GT(left, 0);
  EXPECT_LT(right, 0);
  EXPECT_NEAR(left, expected, 1.0);
  EXPECT_NEAR(right, -expected, 1.0);
  maybe_write("floor_yaw0_128.png", f0, W, W);
  maybe_write("floor_yaw_left_128.png", fl, W, W);
}

// The texture is fixed in the world: a step forward by the texture's period along x (marker every 4
// tiles of 0.5 m → 2 m) gives the same floor image, a quarter period does not; a squat (the root
// lower) makes the tiles larger (fewer horizontal tile edges in the image).
TEST(RenderRasterizer, FloorIsFixedInTheWorldWhenTheRootStepsOrSquats) {
  G1 model;
  const int W = 64;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(W, W));
  render::scene s;
  s.draw_robot = false;
  render::root_pose root;
  const auto f0 = r.render(Q::Zero(), root, s);
  const double period = s.floor.tile * s.floor.marker_every;
  root.position.x() += period;
  const auto f1 = r.render(Q::Zero(), root, s);
  root.position.x() -= 0.75 * period;
  const auto fh = r.render(Q::Zero(), root, s);
  std::size_t same1 = 0, sameh = 0;
  for (std::size_t k = 0; k < f0.size(); ++k) same1 += f0[k] == f1[k], sameh += f0[k] == fh[k];
  EXPECT_GE(double(same1), 0.99 * double(f0.size()));  // up to rounding at tile edges
  EXPECT_LT(double(sameh), 0.8 * double(f0.size()));
  const auto edges = [&](const std::vector<std::uint8_t>& f) {
    int n = 0;
    for (int i = 0; i < W; ++i)
      for (int j = 1; j < W; ++j) {
        int diff = 0;  // summed over the channels: light/dark and marker/dark tiles both differ by > 60
        for (std::size_t c = 0; c < 3; ++c)
          diff += std::abs(int(f[3 * std::size_t(i * W + j) + c]) - int(f[3 * std::size_t(i * W + j - 1) + c]));
        n += diff > 60;
      }
    return n;
  };
  root = render::root_pose{};
  const double h0 = r.camera_pose().p.z();
  root.position.z() = 0.35;
  const auto fs = r.render(Q::Zero(), root, s);
  const double hs = r.camera_pose().p.z();
  // the floor seen through a fixed field of view scales with the camera height: edges ∝ h
  EXPECT_NEAR(double(edges(fs)) / double(edges(f0)), hs / h0, 0.1) << edges(fs) << " vs " << edges(f0);
}

TEST(RenderRasterizer, SphereInFrontOccludesTheBox) {
  G1 model;
  const int W = 32;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(W, W), 1);
  auto s = empty_scene();
  (void)r.render(Q::Zero(), render::root_pose{}, s);
  const auto X = r.camera_pose();
  const auto ahead = [&](double d) { return Eigen::Vector3d(X.p + X.R * Eigen::Vector3d(d, 0, 0)); };
  // drawn in the scene's order (spheres before boxes), so only the depth test can hide the box
  s.spheres.push_back({ahead(1.0), 0.08, {1, 0, 0}});
  s.boxes.push_back({ahead(1.6), X.R, Eigen::Vector3d(0.05, 0.5, 0.5), {0, 0, 1}});
  const auto img = r.render(Q::Zero(), render::root_pose{}, s);
  image_view iv{img, W};
  EXPECT_GT(iv.at(16, 16)[0], 0);  // sphere at the principal point
  EXPECT_EQ(iv.at(16, 16)[2], 0);
  EXPECT_GT(iv.at(16, 9)[2], 0);  // box around it
  EXPECT_EQ(iv.at(16, 9)[0], 0);
  // the sphere moved behind the box is hidden by it
  s.spheres[0].centre = ahead(2.2);
  const auto hidden = r.render(Q::Zero(), render::root_pose{}, s);
  const image_view hv{hidden, W};
  EXPECT_EQ(hv.at(16, 16)[0], 0);
  EXPECT_GT(hv.at(16, 16)[2], 0);
  // the z-buffer holds the box's face depth at the centre: 1.6 − 0.05 m
  EXPECT_NEAR(r.raster().depth()[std::size_t(16 * W + 16)], 1.55, 1e-9);
}

TEST(RenderRasterizer, ObjectBehindTheCameraIsNotDrawn) {
  G1 model;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(32, 32));
  render::scene s;
  const auto base = r.render(Q::Zero(), render::root_pose{}, s);
  const auto X = r.camera_pose();
  s.spheres.push_back({X.p + X.R * Eigen::Vector3d(-0.5, 0, 0), 0.3, {1, 0, 0}});  // 0.2 m behind its surface
  EXPECT_EQ(r.render(Q::Zero(), render::root_pose{}, s), base);
  // straddling the near plane: clipped, drawn only in front, no non-finite pixel
  s.spheres[0] = {X.p + X.R * Eigen::Vector3d(0.05, 0, 0), 0.1, {1, 0, 0}};
  const auto clipped = r.render(Q::Zero(), render::root_pose{}, s);
  EXPECT_NE(clipped, base);
  const image_view cv{clipped, 32};
  EXPECT_GT(cv.at(16, 16)[0], 2 * cv.at(16, 16)[1]);
}

// Looking up (root pitched back 1 rad: the camera axis 0.17 rad above the horizon) the top row's
// right half is sky, unshaded, the bottom row floor; a huge box far to the side (vertices projecting far outside
// the image) is clipped to the image without trouble.
TEST(RenderRasterizer, SkyAboveTheHorizonAndHugeOffscreenGeometry) {
  G1 model;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(32, 32));
  render::scene s;
  s.draw_robot = false;
  render::root_pose root;
  root.pitch = -1.0;
  s.boxes.push_back({Eigen::Vector3d(2.0, 500.0, 1.5), Eigen::Matrix3d::Identity(), Eigen::Vector3d(1.5, 499.0, 1.5), {0, 1, 0}});
  const auto img = r.render(Q::Zero(), root, s);
  const image_view iv{img, 32};
  for (int j = 16; j < 32; ++j) {  // the right half (the box is on the left)
    EXPECT_EQ(iv.at(0, j)[0], std::lround(0.62 * 255));
    EXPECT_EQ(iv.at(0, j)[1], std::lround(0.74 * 255));
    EXPECT_EQ(iv.at(0, j)[2], std::lround(0.86 * 255));
  }
  EXPECT_NE(iv.at(31, 16)[2], std::lround(0.86 * 255));  // floor at the bottom
  // the box (x in [0.5, 3.5], y in [1, 999], z in [0, 3] m) is met by the ray 34.5° to the left at
  // x ≈ 1/tan 34.5° ≈ 1.46 m, about 1.5 m high: the left edge of the middle row is green
  EXPECT_GT(iv.at(16, 0)[1], 2 * iv.at(16, 0)[0]);
}

TEST(RenderRasterizer, BadInputIsAClearError) {
  G1 model;
  render::head_camera_renderer<G1> r(model);
  render::scene s;
  Q q = Q::Zero();
  q(22) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of([&] { (void)r.render(q, render::root_pose{}, s); }).find("right_shoulder_pitch_joint"),
            std::string::npos);
  std::vector<std::uint8_t> small(10);
  EXPECT_NE(error_of([&] { r.render(Q::Zero(), render::root_pose{}, s, small); }).find("3072 bytes, got 10"),
            std::string::npos);
  render::root_pose bad_root;
  bad_root.position.z() = std::numeric_limits<double>::infinity();
  EXPECT_NE(error_of([&] { (void)r.render(Q::Zero(), bad_root, s); }).find("root_pose: expected finite"),
            std::string::npos);
  render::pinhole_camera zero = render::d435_colour_camera();
  zero.width = 0;
  EXPECT_NE(error_of([&] { render::rasterizer z(zero); }).find("positive resolution, got 0x32"), std::string::npos);
  EXPECT_NE(error_of([&] { render::rasterizer z(render::d435_colour_camera(), 0); }).find("supersample"),
            std::string::npos);
  auto sb = s;
  sb.spheres.push_back({Eigen::Vector3d(1, 0, std::nan("")), 0.1, {1, 0, 0}});
  EXPECT_NE(error_of([&] { (void)r.render(Q::Zero(), render::root_pose{}, sb); }).find("finite centre"),
            std::string::npos);
  sb.spheres[0] = {Eigen::Vector3d(1, 0, 0.2), 0.0, {1, 0, 0}};
  EXPECT_NE(error_of([&] { (void)r.render(Q::Zero(), render::root_pose{}, sb); }).find("positive finite radius, got 0"),
            std::string::npos);
  auto bb = s;
  bb.boxes.push_back({Eigen::Vector3d(1, 0, 0.2), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, -0.1, 0.1), {}});
  EXPECT_NE(error_of([&] { (void)r.render(Q::Zero(), render::root_pose{}, bb); }).find("positive finite half extents"),
            std::string::npos);
  const Eigen::VectorXd short_q = Eigen::VectorXd::Zero(28);
  EXPECT_NE(error_of([&] { (void)r.render(short_q, render::root_pose{}, s); }).find("got 28"), std::string::npos);
}

// A strip of looks for a person (written only with WBWAM_RENDER_PNG_DIR): default stance with a red
// ball, both arms raised forward, the right arm only, a squat turned left — at 64 × 64.
TEST(RenderRasterizer, WritesAStripToLookAt) {
  const char* dir = std::getenv("WBWAM_RENDER_PNG_DIR");
  if (!dir) GTEST_SKIP() << "set WBWAM_RENDER_PNG_DIR to write PNG frames";
  G1 model;
  const int S = 64;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(S, S));
  render::scene s;
  s.spheres.push_back({Eigen::Vector3d(0.55, -0.15, 0.35), 0.06, {0.9, 0.1, 0.1}});
  std::vector<std::uint8_t> strip(std::size_t(S) * 4 * S * 3);
  for (int k = 0; k < 4; ++k) {
    Q q = g1::default_pose_sdk_vector<double>();
    render::root_pose root;
    if (k == 1) q(15) = q(22) = -0.6, q(18) = q(25) = 0.8;
    if (k == 2) q = right_arm_raised();
    if (k == 3) {
      root.yaw = 0.3;
      root.position.z() = 0.55;
      q(0) = q(6) = -1.0, q(3) = q(9) = 1.8, q(4) = q(10) = -0.8;
    }
    const auto img = r.render(q, root, s);
    for (int i = 0; i < S; ++i)
      std::copy(img.begin() + i * S * 3, img.begin() + (i + 1) * S * 3, strip.begin() + (i * 4 * S + k * S) * 3);
  }
  io::write_png(std::string(dir) + "/strip_64.png", strip, 4 * S, S, 3);
}

}  // namespace
