// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer entry for the URDF loader: any byte string must either parse into a valid
// robot_description or throw wbwam::error. Crashes, sanitizer reports, other exceptions and
// descriptions that break the loader's own invariants are bugs.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "wbwam/io/urdf.hpp"

// urdfdom 3.0.1 itself leaks its partially built model when it rejects some documents (reproduced
// with a plain program calling urdf::parseURDF under ASan, without wbwam). That leak is not ours
// and not fixable here, so LeakSanitizer ignores allocations made inside liburdfdom_model only.
extern "C" const char* __lsan_default_suppressions() { return "leak:liburdfdom_model.so\n"; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view xml(reinterpret_cast<const char*>(data), size);
  wbwam::robot_description d;
  try {
    d = wbwam::parse_urdf(xml);
  } catch (const wbwam::error&) {
    return 0;
  }
  // Invariants of an accepted description.
  if (d.links.empty() || d.joints.size() + 1 != d.links.size() || d.root_link.empty()) std::abort();
  for (const auto& j : d.joints) {
    if (j.kind == wbwam::joint_kind::fixed) continue;
    const double n = std::sqrt(j.axis[0] * j.axis[0] + j.axis[1] * j.axis[1] + j.axis[2] * j.axis[2]);
    if (!(std::abs(n - 1) < 1e-12)) std::abort();
    if (j.kind == wbwam::joint_kind::revolute && !(j.lower <= j.upper)) std::abort();
  }
  for (const auto& l : d.links)
    if (!(l.mass >= 0) || !std::isfinite(l.mass)) std::abort();
  return 0;
}
