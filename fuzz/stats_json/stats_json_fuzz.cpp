// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target for the stats loader: any input either loads into valid stats (which must then
// build a normalizer, serialize and re-load to identical stats) or fails with wbwam::error. Any other
// exception, crash, sanitizer report or leak is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "wbwam/io/stats_json.hpp"
#include "wbwam/normalize/normalizer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  wbwam::normalization_stats s;
  try {
    s = wbwam::stats_from_json(text);
  } catch (const wbwam::error&) {
    return 0;  // rejected with the one error type: fine
  }
  // Accepted: everything downstream must work without throwing.
  const wbwam::normalizer n(s);
  if (n.dim() > 0 && n.dim() < 4096) {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> chunk =
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>::Constant(1, n.dim(), 0.25);
    n.normalize(chunk);
    n.unnormalize(chunk);
  }
  const wbwam::normalization_stats back = wbwam::stats_from_json(wbwam::stats_to_json(s));
  bool same = back.mode == s.mode && back.dim == s.dim && back.horizon == s.horizon && back.layout == s.layout;
  wbwam::for_each_table(s, [&](const char* name, const wbwam::normalization_stats::table& t, bool) {
    wbwam::for_each_table(back, [&](const char* other, const wbwam::normalization_stats::table& u, bool) {
      if (std::string_view(name) == other)
        same = same && t.rows() == u.rows() && t.cols() == u.cols() && (t.size() == 0 || t == u);
    });
  });
  if (!same) std::abort();  // the writer and the reader disagree
  return 0;
}
