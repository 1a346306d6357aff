// SPDX-License-Identifier: BSD-3-Clause
// A deterministic software rasteriser with a z-buffer (docs/render.md §2): no OpenGL, no threads,
// fixed iteration order, every buffer initialised each frame, so equal inputs give byte-equal
// frames. The floor is ray-cast per (sub)pixel; triangles are clipped at the near plane, projected
// with the pinhole model (render/camera.hpp) and filled with a per-pixel depth test, depth
// interpolated perspective-correctly (1/z is affine in the image). Flat Lambert shading:
//   colour = albedo · (k_ambient + k_diffuse · max(0, n · l)),   l = light direction (world).
// Each pixel is the mean of supersample² sub-pixels; output RGB8, [H, W, 3] row-major.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "wbwam/render/camera.hpp"
#include "wbwam/render/scene.hpp"

namespace wbwam::render {

/// Lambert lighting of every surface.
struct lighting {
  Eigen::Vector3d towards_light = Eigen::Vector3d(0.3, 0.4, 1.0).normalized();  ///< world, unit
  double k_ambient = 0.45;
  double k_diffuse = 0.55;
};

/// The preallocated workspace of one camera: z-buffer and colour accumulators at supersample×
/// resolution, and the scratch triangles of the scene's objects. Allocates only in its constructor
/// and when a scene has more object triangles than any before.
class rasterizer {
 public:
  /// Throws wbwam::error for a camera with a non-positive size, non-finite or non-positive focal
  /// lengths, or supersample outside [1, 8].
  explicit rasterizer(const pinhole_camera& camera, int supersample = 2, lighting light = {});

  const pinhole_camera& camera() const { return camera_; }
  int supersample() const { return ss_; }
  /// Bytes of one frame: height · width · 3.
  std::size_t frame_bytes() const { return std::size_t(camera_.height) * std::size_t(camera_.width) * 3; }

  /// Renders the scene (floor, s.spheres, s.boxes) and the extra triangles `robot` (drawn when
  /// s.draw_robot) seen by the camera at link pose X_world_link into `rgb` ([H, W, 3], frame_bytes()
  /// bytes; throws wbwam::error for another size or a non-finite pose).
  void render(const transform<double>& X_world_link, const scene& s, const triangle_mesh& robot,
              std::span<std::uint8_t> rgb);

  /// The z-buffer of the last render at supersampled resolution (optical depth [m], +inf = sky).
  std::span<const double> depth() const { return depth_; }

 private:
  void draw_triangle(const triangle& t, const transform<double>& X_world_link);
  void fill(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& shade);

  pinhole_camera camera_;
  int ss_;
  lighting light_;
  int W_, H_;  // supersampled size
  std::vector<double> depth_;
  std::vector<double> colour_;  // 3 per sub-pixel
  triangle_mesh objects_;
};

/// Renders what the head camera of a robot model sees: forward kinematics of the 29 body joints `q`
/// with the root pose, camera at d435_link (render/camera.hpp), the robot's links (g1 tables of
/// render/scene.hpp) and the scene. Owns its model copy, FK data and rasterizer.
template <KinematicModel Model>
class head_camera_renderer {
 public:
  explicit head_camera_renderer(const Model& model, const pinhole_camera& camera = d435_colour_camera(),
                                int supersample = 2);

  /// Renders one frame into `rgb` ([H, W, 3]). Throws wbwam::error for non-finite joints, a wrong
  /// joint count, a non-finite root pose or a wrong buffer size.
  template <class Q>
  void render(const Eigen::MatrixBase<Q>& q, const root_pose& root, const scene& s, std::span<std::uint8_t> rgb);
  /// The same, into a new buffer.
  template <class Q>
  std::vector<std::uint8_t> render(const Eigen::MatrixBase<Q>& q, const root_pose& root, const scene& s);

  /// X_world_d435 of the last frame.
  const transform<double>& camera_pose() const { return X_world_camera_; }
  const pinhole_camera& camera() const { return raster_.camera(); }
  const Model& model() const { return model_; }
  /// The FK data of the last frame (poses in the pelvis frame).
  const typename Model::data_type& data() const { return data_; }
  rasterizer& raster() { return raster_; }

 private:
  Model model_;
  typename Model::data_type data_;
  rasterizer raster_;
  triangle_mesh robot_;
  transform<double> X_world_camera_ = transform<double>::identity();
};

}  // namespace wbwam::render

#include "wbwam/render/detail/rasterizer.hpp"
