// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: arbitrary bytes through the safetensors reader. Any input must either parse
// (and then every tensor converts or throws wbwam::error) or be rejected with wbwam::error; crashes,
// sanitizer reports, other exceptions and huge allocations are bugs.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "wbwam/io/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<unsigned char> bytes(data, data + size);
  try {
    wbwam::io::safetensors_limits limits;
    limits.max_header_bytes = 1u << 20;
    const auto file = wbwam::io::safetensors_file::parse(std::move(bytes), limits);
    for (const auto& t : file.tensors()) {
      std::vector<float> values(static_cast<std::size_t>(t.numel()));
      try {
        file.copy_values(t, values.data());
      } catch (const wbwam::error&) {
      }
    }
    wbwam::nn::parameter_registry<float> reg;
    for (const auto& t : file.tensors()) {
      std::vector<wbwam::index_t> shape(t.shape.begin(), t.shape.end());
      reg.add(t.name, shape);
    }
    wbwam::io::load_safetensors(file, reg);
  } catch (const wbwam::error&) {
  }
  return 0;
}
