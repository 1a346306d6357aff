// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <cmath>

#include "wbwam/data/episode.hpp"

namespace wbwam::data {

inline void validate(const episode& e, std::string_view where) {
  WBWAM_CHECK(!e.name.empty(), where, ": episode field 'name': expected a non-empty string");
  WBWAM_CHECK(!e.source.empty(), where, ": episode '", e.name, "' field 'source': expected a non-empty string");
  WBWAM_CHECK(!e.text.empty(), where, ": episode '", e.name, "' field 'text': expected a non-empty string");
  WBWAM_CHECK(std::isfinite(e.fps) && e.fps > 0, where, ": episode '", e.name,
              "' field 'fps': expected a finite rate > 0, got ", e.fps);
  WBWAM_CHECK(e.rows.cols() == row_dim && e.rows.rows() >= 2, where, ": episode '", e.name,
              "' field 'rows': expected shape [N >= 2, ", row_dim, "], got [", e.rows.rows(), ", ", e.rows.cols(), "]");
  WBWAM_CHECK(e.mask.rows() == e.rows.rows() && e.mask.cols() == row_dim, where, ": episode '", e.name,
              "' field 'mask': expected shape [", e.rows.rows(), ", ", row_dim, "] (as rows), got [", e.mask.rows(), ", ",
              e.mask.cols(), "]");
  for (index_t i = 0; i < e.rows.rows(); ++i)
    for (index_t d = 0; d < row_dim; ++d) {
      const float v = e.rows(i, d);
      WBWAM_CHECK(std::isfinite(v), where, ": episode '", e.name, "' field 'rows': element [", i, ", ", d, "] is ", v,
                  " (expected finite values)");
      const std::uint8_t m = e.mask(i, d);
      WBWAM_CHECK(m <= 1, where, ": episode '", e.name, "' field 'mask': element [", i, ", ", d, "] is ", int(m),
                  " (expected 0 or 1)");
      WBWAM_CHECK(m == 0 || d < index_t(g1_wuji_layout::semantic_dim), where, ": episode '", e.name,
                  "' field 'mask': element [", i, ", ", d, "] marks a layout padding dim (>= ",
                  g1_wuji_layout::semantic_dim, ") valid");
    }
  const auto& v = e.video;
  if (v.frames != 0 || v.height != 0 || v.width != 0 || !v.pixels.empty()) {
    WBWAM_CHECK(v.frames > 0 && v.height > 0 && v.width > 0, where, ": episode '", e.name,
                "' field 'video': expected positive [frames, height, width], got [", v.frames, ", ", v.height, ", ",
                v.width, "]");
    WBWAM_CHECK(v.pixels.size() == v.bytes(), where, ": episode '", e.name, "' field 'video': expected ", v.bytes(),
                " bytes for [", v.frames, ", ", v.height, ", ", v.width, ", 3], got ", v.pixels.size());
    WBWAM_CHECK(v.row_stride == 1 || v.row_stride == 2 || v.row_stride == 4, where, ": episode '", e.name,
                "' field 'video.row_stride': expected 1, 2 or 4 rows per frame (a divisor of the window's ratio 4), "
                "got ", v.row_stride);
    WBWAM_CHECK((v.frames - 1) * v.row_stride <= e.rows.rows() - 1, where, ": episode '", e.name,
                "' field 'video': ", v.frames, " frames at one per ", v.row_stride, " rows reach row ",
                (v.frames - 1) * v.row_stride, " but the episode has ", e.rows.rows(), " rows");
    WBWAM_CHECK(!v.camera.empty(), where, ": episode '", e.name,
                "' field 'video.camera': an episode with video frames needs the camera pose of every frame ([",
                v.frames, ", ", camera_pose_dim, "]), got none");
    WBWAM_CHECK(v.camera.size() == static_cast<std::size_t>(v.frames * camera_pose_dim), where, ": episode '",
                e.name, "' field 'video.camera': expected ", v.frames * camera_pose_dim, " floats ([", v.frames, ", ",
                camera_pose_dim, "]), got ", v.camera.size());
    for (index_t f = 0; f < v.frames; ++f) {
      const float* c = v.camera.data() + f * camera_pose_dim;
      for (index_t d = 0; d < camera_pose_dim; ++d)
        WBWAM_CHECK(std::isfinite(c[d]), where, ": episode '", e.name, "' field 'video.camera': element [", f, ", ",
                    d, "] is ", c[d], " (expected finite values)");
      const double n = std::sqrt(double(c[3]) * c[3] + double(c[4]) * c[4] + double(c[5]) * c[5] + double(c[6]) * c[6]);
      WBWAM_CHECK(std::abs(n - 1.0) <= 1e-3, where, ": episode '", e.name, "' field 'video.camera': frame ", f,
                  " quaternion norm ", n, " (expected a unit quaternion w, x, y, z)");
    }
  }
}

}  // namespace wbwam::data
