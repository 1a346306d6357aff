// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include "wbwam/config.hpp"

namespace wbwam::eval {

inline void check_window(const demo_window& w, index_t min_future, std::string_view what) {
  WBWAM_CHECK(w.state.size() == row_dim, what, ": expected a state row of ", row_dim, " dims, got ", w.state.size());
  WBWAM_CHECK(w.previous.size() == row_dim, what, ": expected a previous row of ", row_dim, " dims, got ",
              w.previous.size());
  WBWAM_CHECK(w.future.cols() == row_dim, what, ": expected future rows of ", row_dim, " dims, got ", w.future.cols());
  WBWAM_CHECK(w.future.rows() >= min_future, what, ": expected at least ", min_future, " future rows, got ",
              w.future.rows());
  WBWAM_CHECK(w.state.allFinite() && w.previous.allFinite() && w.future.allFinite(), what,
              ": expected finite rows, found NaN or inf");
}

}  // namespace wbwam::eval
