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
  }
}

}  // namespace wbwam::data
