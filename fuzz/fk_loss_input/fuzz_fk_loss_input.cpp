// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target for the input of `wbwam fk-loss` (strict JSON + the schema of docs/fk_loss.md)
// and the FK loss on the compiled-in G1: any input either evaluates to a finite loss, metrics and
// gradient, or fails with wbwam::error. Any other exception, crash, sanitizer report or leak is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fk_loss_input.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const wbwam::cli::fk_loss_input in = wbwam::cli::parse_fk_loss_input(wbwam::io::parse_json_strict(text, "fuzz"));
    if (in.B * in.T > 4096) return 0;  // bounded work per input
    const nlohmann::json r = wbwam::cli::evaluate_fk_loss(wbwam::robots::g1_29dof_rev_1_0<double>(), in, true);
    if (!std::isfinite(r.at("loss").get<double>())) std::abort();  // evaluate_fk_loss must have refused it
  } catch (const wbwam::error&) {
  }
  return 0;
}
