// SPDX-License-Identifier: BSD-3-Clause
// Implementation of render/rasterizer.hpp.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "wbwam/config.hpp"

namespace wbwam::render {

inline rasterizer::rasterizer(const pinhole_camera& camera, int supersample, lighting light)
    : camera_(camera), ss_(supersample), light_(light), W_(0), H_(0) {
  WBWAM_CHECK(camera.width > 0 && camera.height > 0, "render::rasterizer: expected a positive resolution, got ",
              camera.width, "x", camera.height);
  WBWAM_CHECK(std::isfinite(camera.fx) && std::isfinite(camera.fy) && camera.fx > 0 && camera.fy > 0,
              "render::rasterizer: expected positive finite focal lengths, got fx ", camera.fx, ", fy ", camera.fy);
  WBWAM_CHECK(std::isfinite(camera.cx) && std::isfinite(camera.cy) && std::isfinite(camera.near_plane) &&
                  camera.near_plane > 0,
              "render::rasterizer: expected a finite principal point and a positive near plane, got cx ", camera.cx,
              ", cy ", camera.cy, ", near ", camera.near_plane);
  WBWAM_CHECK(supersample >= 1 && supersample <= 8, "render::rasterizer: expected supersample in [1, 8], got ",
              supersample);
  WBWAM_CHECK(light.towards_light.allFinite() && std::abs(light.towards_light.norm() - 1.0) < 1e-9,
              "render::lighting: expected a unit light direction, got (", light.towards_light.transpose(), ")");
  W_ = camera.width * supersample;
  H_ = camera.height * supersample;
  depth_.assign(std::size_t(W_) * std::size_t(H_), 0.0);
  colour_.assign(3 * std::size_t(W_) * std::size_t(H_), 0.0);
}

namespace detail {
inline Eigen::Vector3d lambert(const colour& albedo, const Eigen::Vector3d& n, const lighting& light) {
  const double k = light.k_ambient + light.k_diffuse * std::max(0.0, n.dot(light.towards_light));
  return Eigen::Vector3d(albedo.r * k, albedo.g * k, albedo.b * k);
}
inline const colour& floor_albedo(const floor_texture& f, double x, double y) {
  const auto i = static_cast<long long>(std::floor(x / f.tile));
  const auto j = static_cast<long long>(std::floor(y / f.tile));
  if (((i + j) & 1LL) != 0) return f.dark;
  if (f.marker_every > 0 && ((i % f.marker_every) + f.marker_every) % f.marker_every == 0) return f.marker;
  return f.light;
}
}  // namespace detail

inline void rasterizer::render(const transform<double>& X_world_link, const scene& s, const triangle_mesh& robot,
                               std::span<std::uint8_t> rgb) {
  WBWAM_CHECK(rgb.size() == frame_bytes(), "render: expected an RGB8 buffer of ", camera_.height, "x", camera_.width,
              "x3 = ", frame_bytes(), " bytes, got ", rgb.size());
  WBWAM_CHECK(X_world_link.R.allFinite() && X_world_link.p.allFinite(),
              "render: expected a finite camera pose, got p = (", X_world_link.p.transpose(), ")");
  WBWAM_CHECK(!s.floor.enabled || (std::isfinite(s.floor.tile) && s.floor.tile > 0 &&
                                    std::isfinite(s.floor.max_distance) && s.floor.max_distance > 0),
              "render: expected a positive floor tile size and max_distance, got ", s.floor.tile, ", ",
              s.floor.max_distance);
  const Eigen::Matrix3d R = X_world_link.R * link_from_optical();  // world from optical
  const Eigen::Vector3d& o = X_world_link.p;
  const double inv_ss = 1.0 / double(ss_);
  const Eigen::Vector3d sky(s.sky.r, s.sky.g, s.sky.b);
  const Eigen::Vector3d floor_shade = detail::lambert(colour{1, 1, 1}, Eigen::Vector3d::UnitZ(), light_);
  // 1. background: the floor z = 0 by one ray per sub-pixel, else the sky.
  for (int y = 0; y < H_; ++y)
    for (int x = 0; x < W_; ++x) {
      const std::size_t idx = std::size_t(y) * std::size_t(W_) + std::size_t(x);
      const double u = (x + 0.5) * inv_ss, v = (y + 0.5) * inv_ss;
      const Eigen::Vector3d d = R * Eigen::Vector3d((u - camera_.cx) / camera_.fx, (v - camera_.cy) / camera_.fy, 1.0);
      Eigen::Vector3d c = sky;
      double z = std::numeric_limits<double>::infinity();
      const double t = (s.floor.enabled && o.z() > 0 && d.z() < 0) ? -o.z() / d.z() : 0.0;  // optical depth
      const Eigen::Vector3d p = o + t * d;
      if (t > 0 && (p - o).norm() <= s.floor.max_distance) {
        const colour& a = detail::floor_albedo(s.floor, p.x(), p.y());
        c = Eigen::Vector3d(a.r, a.g, a.b).cwiseProduct(floor_shade);
        z = t;
      }
      depth_[idx] = z;
      colour_[3 * idx] = c.x();
      colour_[3 * idx + 1] = c.y();
      colour_[3 * idx + 2] = c.z();
    }
  // 2. objects and robot, in a fixed order, with the depth test.
  objects_.clear();
  for (const auto& sp : s.spheres) append_sphere(objects_, sp);
  for (const auto& b : s.boxes) append_box(objects_, b);
  for (const auto& t : objects_) draw_triangle(t, X_world_link);
  if (s.draw_robot)
    for (const auto& t : robot) draw_triangle(t, X_world_link);
  // 3. box filter to the output resolution, rounded to 8 bits.
  const double norm = 1.0 / double(ss_ * ss_);
  for (int i = 0; i < camera_.height; ++i)
    for (int j = 0; j < camera_.width; ++j)
      for (int ch = 0; ch < 3; ++ch) {
        double acc = 0;
        for (int a = 0; a < ss_; ++a)
          for (int b = 0; b < ss_; ++b)
            acc += colour_[3 * (std::size_t(i * ss_ + a) * std::size_t(W_) + std::size_t(j * ss_ + b)) + std::size_t(ch)];
        const double val = std::clamp(acc * norm, 0.0, 1.0);
        rgb[3 * (std::size_t(i) * std::size_t(camera_.width) + std::size_t(j)) + std::size_t(ch)] =
            static_cast<std::uint8_t>(std::lround(val * 255.0));
      }
}

inline void rasterizer::draw_triangle(const triangle& t, const transform<double>& X_world_link) {
  const Eigen::Matrix3d Rt = (X_world_link.R * link_from_optical()).transpose();  // optical from world
  const std::array<Eigen::Vector3d, 3> p{Rt * (t.a - X_world_link.p), Rt * (t.b - X_world_link.p),
                                         Rt * (t.c - X_world_link.p)};
  const Eigen::Vector3d shade = detail::lambert(t.albedo, t.normal, light_);
  // Sutherland–Hodgman against z >= near: a triangle becomes at most a quad.
  const double zn = camera_.near_plane;
  std::array<Eigen::Vector3d, 4> poly;
  int n = 0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& a = p[std::size_t(k)];
    const Eigen::Vector3d& b = p[std::size_t((k + 1) % 3)];
    const bool ina = a.z() >= zn, inb = b.z() >= zn;
    if (ina) poly[std::size_t(n++)] = a;
    if (ina != inb) poly[std::size_t(n++)] = a + (b - a) * ((zn - a.z()) / (b.z() - a.z()));
  }
  for (int k = 1; k + 1 < n; ++k) fill(poly[0], poly[std::size_t(k)], poly[std::size_t(k + 1)], shade);
}

inline void rasterizer::fill(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                             const Eigen::Vector3d& shade) {
  const double s = double(ss_);
  const auto sx = [&](const Eigen::Vector3d& q) { return s * (camera_.cx + camera_.fx * q.x() / q.z()); };
  const auto sy = [&](const Eigen::Vector3d& q) { return s * (camera_.cy + camera_.fy * q.y() / q.z()); };
  const double x0 = sx(a), y0 = sy(a), x1 = sx(b), y1 = sy(b), x2 = sx(c), y2 = sy(c);
  const double area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
  if (!(std::abs(area) > 1e-12)) return;  // degenerate (or non-finite)
  const double inv_area = 1.0 / area;
  const double iz0 = 1.0 / a.z(), iz1 = 1.0 / b.z(), iz2 = 1.0 / c.z();
  const double fminx = std::min({x0, x1, x2}), fmaxx = std::max({x0, x1, x2});
  const double fminy = std::min({y0, y1, y2}), fmaxy = std::max({y0, y1, y2});
  if (fmaxx < 0 || fmaxy < 0 || fminx > W_ || fminy > H_) return;
  // sub-pixel x has its centre at x + 0.5
  // (clamped in double first, so a far-off-screen vertex cannot overflow the int conversion)
  const auto lo = [](double v, int n) { return int(std::ceil(std::clamp(v - 0.5, -1.0, double(n)))); };
  const auto hi = [](double v, int n) { return int(std::floor(std::clamp(v - 0.5, -1.0, double(n)))); };
  const int jx0 = std::max(0, lo(fminx, W_)), jx1 = std::min(W_ - 1, hi(fmaxx, W_));
  const int jy0 = std::max(0, lo(fminy, H_)), jy1 = std::min(H_ - 1, hi(fmaxy, H_));
  for (int y = jy0; y <= jy1; ++y)
    for (int x = jx0; x <= jx1; ++x) {
      const double px = x + 0.5, py = y + 0.5;
      const double w0 = ((x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)) * inv_area;
      const double w1 = ((x0 - x2) * (py - y2) - (y0 - y2) * (px - x2)) * inv_area;
      const double w2 = ((x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)) * inv_area;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const double z = 1.0 / (w0 * iz0 + w1 * iz1 + w2 * iz2);
      const std::size_t idx = std::size_t(y) * std::size_t(W_) + std::size_t(x);
      if (!(z < depth_[idx])) continue;
      depth_[idx] = z;
      colour_[3 * idx] = shade.x();
      colour_[3 * idx + 1] = shade.y();
      colour_[3 * idx + 2] = shade.z();
    }
}

template <KinematicModel Model>
head_camera_renderer<Model>::head_camera_renderer(const Model& model, const pinhole_camera& camera, int supersample)
    : model_(model), data_(model_), raster_(camera, supersample) {
  (void)model_.frame_id(head_camera_link);  // throws for a model without the camera link
}

template <KinematicModel Model>
template <class Q>
void head_camera_renderer<Model>::render(const Eigen::MatrixBase<Q>& q, const root_pose& root, const scene& s,
                                         std::span<std::uint8_t> rgb) {
  X_world_camera_ = head_camera_pose(model_, data_, q, root);
  robot_.clear();
  if (s.draw_robot) append_robot(robot_, model_, data_, world_from_root(root));
  raster_.render(X_world_camera_, s, robot_, rgb);
}

template <KinematicModel Model>
template <class Q>
std::vector<std::uint8_t> head_camera_renderer<Model>::render(const Eigen::MatrixBase<Q>& q, const root_pose& root,
                                                              const scene& s) {
  std::vector<std::uint8_t> rgb(raster_.frame_bytes());
  render(q, root, s, rgb);
  return rgb;
}

}  // namespace wbwam::render
