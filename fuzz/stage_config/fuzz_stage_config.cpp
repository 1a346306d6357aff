// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target for the trainer's stage configurations (train/config.hpp): any text either parses
// to a configuration that validates and survives a YAML round trip, or fails with wbwam::error. Any
// other exception (a yaml-cpp one leaking through), crash, sanitizer report or leak is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "wbwam/train/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const wbwam::train::stage_config c = wbwam::train::parse_stage_config(text, "fuzz");
    wbwam::train::validate(c, "fuzz");
    const wbwam::train::stage_config back = wbwam::train::parse_stage_config(wbwam::train::to_yaml(c), "round trip");
    if (wbwam::train::to_yaml(back) != wbwam::train::to_yaml(c)) std::abort();  // the round trip must be exact
  } catch (const wbwam::error&) {
  }
  return 0;
}
