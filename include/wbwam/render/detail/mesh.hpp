// SPDX-License-Identifier: BSD-3-Clause
// Implementation of render/scene.hpp: triangulation of boxes, spheres and the robot's links.
#pragma once

#include <cmath>
#include <numbers>

#include "wbwam/config.hpp"

namespace wbwam::render {

namespace detail {
inline triangle make_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                              const Eigen::Vector3d& inside, const colour& albedo) {
  triangle t{a, b, c, (b - a).cross(c - a), albedo};
  const double n = t.normal.norm();
  t.normal = n > 0 ? Eigen::Vector3d(t.normal / n) : Eigen::Vector3d::UnitZ();
  if (t.normal.dot((a + b + c) / 3.0 - inside) < 0) t.normal = -t.normal;  // outward
  return t;
}
}  // namespace detail

inline void append_box(triangle_mesh& mesh, const box& b) {
  WBWAM_CHECK(b.centre.allFinite() && b.R.allFinite(), "render::box: expected a finite centre and rotation, got centre (",
              b.centre.transpose(), ")");
  WBWAM_CHECK(b.half_extents.allFinite() && (b.half_extents.array() > 0).all(),
              "render::box: expected positive finite half extents, got (", b.half_extents.transpose(), ")");
  std::array<Eigen::Vector3d, 8> v;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d s((k & 1) ? 1.0 : -1.0, (k & 2) ? 1.0 : -1.0, (k & 4) ? 1.0 : -1.0);
    v[std::size_t(k)] = b.centre + b.R * s.cwiseProduct(b.half_extents);
  }
  // faces as corner quads (a, b, c, d) in cyclic order
  static constexpr std::array<std::array<int, 4>, 6> faces{{
      {0, 2, 6, 4}, {1, 5, 7, 3},  // -x, +x
      {0, 4, 5, 1}, {2, 3, 7, 6},  // -y, +y
      {0, 1, 3, 2}, {4, 6, 7, 5},  // -z, +z
  }};
  for (const auto& f : faces) {
    const auto& p0 = v[std::size_t(f[0])];
    const auto& p1 = v[std::size_t(f[1])];
    const auto& p2 = v[std::size_t(f[2])];
    const auto& p3 = v[std::size_t(f[3])];
    mesh.push_back(detail::make_triangle(p0, p1, p2, b.centre, b.albedo));
    mesh.push_back(detail::make_triangle(p0, p2, p3, b.centre, b.albedo));
  }
}

inline void append_sphere(triangle_mesh& mesh, const sphere& s, int n_lat, int n_lon) {
  WBWAM_CHECK(s.centre.allFinite(), "render::sphere: expected a finite centre, got (", s.centre.transpose(), ")");
  WBWAM_CHECK(std::isfinite(s.radius) && s.radius > 0, "render::sphere: expected a positive finite radius, got ",
              s.radius);
  WBWAM_CHECK(n_lat >= 2 && n_lon >= 3, "append_sphere: expected n_lat >= 2 and n_lon >= 3, got ", n_lat, ", ", n_lon);
  const double pi = std::numbers::pi;
  const auto point = [&](int i, int j) {
    const double th = pi * double(i) / double(n_lat), ph = 2.0 * pi * double(j) / double(n_lon);
    return Eigen::Vector3d(s.centre + s.radius * Eigen::Vector3d(std::sin(th) * std::cos(ph),
                                                                 std::sin(th) * std::sin(ph), std::cos(th)));
  };
  for (int i = 0; i < n_lat; ++i)
    for (int j = 0; j < n_lon; ++j) {
      const Eigen::Vector3d a = point(i, j), b = point(i + 1, j), c = point(i + 1, j + 1), d = point(i, j + 1);
      if (i != n_lat - 1) mesh.push_back(detail::make_triangle(a, b, c, s.centre, s.albedo));
      if (i != 0) mesh.push_back(detail::make_triangle(a, c, d, s.centre, s.albedo));
    }
}

template <KinematicModel Model>
void append_robot(triangle_mesh& mesh, const Model& model, const typename Model::data_type& data,
                  const transform<double>& X_world_root) {
  const auto world = [&](int f) {
    const auto& X = data.X_root_frame[std::size_t(f)];
    transform<double> W;
    W.R = X_world_root.R * X.R.template cast<double>();
    W.p = X_world_root.R * X.p.template cast<double>() + X_world_root.p;
    return W;
  };
  for (const auto& seg : g1_link_segments) {
    const transform<double> A = world(model.frame_id(seg.from)), B = world(model.frame_id(seg.to));
    const Eigen::Vector3d d = B.p - A.p;
    const double len = d.norm();
    if (!(len > 1e-6)) continue;  // coincident frames: nothing to draw
    const Eigen::Vector3d e = d / len;
    // cross axis: the column of B.R least parallel to e, orthogonalised (fixed order: x, y, z)
    int best = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(B.R.col(k).dot(e)) < std::abs(B.R.col(best).dot(e))) best = k;
    const Eigen::Vector3d u = (B.R.col(best) - B.R.col(best).dot(e) * e).normalized();
    box b;
    b.centre = 0.5 * (A.p + B.p);
    b.R.col(0) = e;
    b.R.col(1) = u;
    b.R.col(2) = e.cross(u);
    b.half_extents = Eigen::Vector3d(0.5 * len + 0.5 * seg.half_width, seg.half_width, seg.half_width);
    b.albedo = seg.albedo;
    append_box(mesh, b);
  }
  for (const auto& blk : g1_link_blocks) {
    const transform<double> F = world(model.frame_id(blk.frame));
    box b;
    b.centre = F.p + F.R * Eigen::Vector3d(blk.offset[0], blk.offset[1], blk.offset[2]);
    b.R = F.R;
    b.half_extents = Eigen::Vector3d(blk.half_extents[0], blk.half_extents[1], blk.half_extents[2]);
    b.albedo = blk.albedo;
    append_box(mesh, b);
  }
}

}  // namespace wbwam::render
