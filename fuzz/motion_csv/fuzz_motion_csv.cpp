// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target for the motion-clip CSV reader and the clips.csv index reader: any input either
// parses (a clip with finite, bounded values and a uniform time step, which must then resample to
// 20 Hz with finite values; an index whose file names stay inside the folder) or fails with
// wbwam::error. The first input byte picks the reader. Any other exception, crash, sanitizer report or
// leak is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "wbwam/io/motion_csv.hpp"

namespace {
// Independent of the reader's own check: a ".." component or an absolute path leaves the folder.
bool escapes(std::string_view f) {
  if (f.empty() || f.front() == '/') return true;
  const std::string s = "/" + std::string(f) + "/";
  return s.find("/../") != std::string::npos;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool index = (data[0] & 1) != 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (index) {
    try {
      const auto entries = wbwam::io::parse_motion_index(text, "fuzz");
      for (const auto& e : entries)
        if (escapes(e.file) || !(e.fps > 0) || e.frames < 2)
          std::abort();  // the reader let a bad entry through
    } catch (const wbwam::error&) {
    }
    return 0;
  }
  wbwam::io::motion_clip clip;
  try {
    clip = wbwam::io::parse_motion_csv(text, "fuzz");
  } catch (const wbwam::error&) {
    return 0;
  }
  if (clip.frames() < 2 || !std::isfinite(clip.fps) || !(clip.fps > 0) || !clip.joints.allFinite() ||
      clip.joints.cwiseAbs().maxCoeff() > wbwam::io::motion_csv_options{}.max_abs_angle)
    std::abort();  // accepted something the contract excludes
  if (clip.duration() * 20.0 < 1e5) {  // bounded work per input
    try {
      const auto r = wbwam::io::resample_linear(clip, 20.0);
      if (!r.joints.allFinite() || !r.root.allFinite() || !r.position.allFinite()) std::abort();
    } catch (const wbwam::error&) {
      std::abort();  // a valid clip must resample
    }
  }
  return 0;
}
