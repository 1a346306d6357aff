// SPDX-License-Identifier: BSD-3-Clause
// safetensors element types: names, sizes and conversions of the floating-point ones to Scalar.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace wbwam::io {

/// The floating-point dtypes wbwam reads (F64, F32, F16, BF16) and writes (F64, F32).
enum class dtype { f64, f32, f16, bf16 };

inline const char* dtype_name(dtype t) {
  switch (t) {
    case dtype::f64:
      return "F64";
    case dtype::f32:
      return "F32";
    case dtype::f16:
      return "F16";
    case dtype::bf16:
      return "BF16";
  }
  return "?";
}

namespace detail {

/// Bytes per element of every dtype name of the safetensors spec, 0 for a name it does not define.
inline std::size_t spec_dtype_size(std::string_view name) {
  if (name == "F64" || name == "I64" || name == "U64") return 8;
  if (name == "F32" || name == "I32" || name == "U32") return 4;
  if (name == "F16" || name == "BF16" || name == "I16" || name == "U16") return 2;
  if (name == "BOOL" || name == "U8" || name == "I8" || name == "F8_E5M2" || name == "F8_E4M3") return 1;
  return 0;
}

/// The readable dtype of a name, or false when wbwam does not read it.
inline bool parse_dtype(std::string_view name, dtype& out) {
  if (name == "F64")
    out = dtype::f64;
  else if (name == "F32")
    out = dtype::f32;
  else if (name == "F16")
    out = dtype::f16;
  else if (name == "BF16")
    out = dtype::bf16;
  else
    return false;
  return true;
}

inline std::size_t dtype_size(dtype t) {
  switch (t) {
    case dtype::f64:
      return 8;
    case dtype::f32:
      return 4;
    case dtype::f16:
    case dtype::bf16:
      return 2;
  }
  return 0;
}

/// IEEE 754 binary16 → binary32, exact (subnormals, inf and NaN included).
inline float half_to_float(std::uint16_t h) {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  const std::uint32_t exp = (h >> 10) & 0x1fu;
  std::uint32_t mant = h & 0x3ffu;
  std::uint32_t bits = 0;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      int e = -1;
      do {
        ++e;
        mant <<= 1;
      } while ((mant & 0x400u) == 0);
      bits = sign | (static_cast<std::uint32_t>(127 - 15 - e) << 23) | ((mant & 0x3ffu) << 13);
    }
  } else if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  return std::bit_cast<float>(bits);
}

/// bfloat16 → binary32 (the high half of the float's bits).
inline float bf16_to_float(std::uint16_t h) { return std::bit_cast<float>(static_cast<std::uint32_t>(h) << 16); }

/// Element i of a little-endian buffer of dtype t, as double.
inline double load_element(const unsigned char* p, dtype t, std::size_t i) {
  switch (t) {
    case dtype::f64: {
      double v;
      std::memcpy(&v, p + 8 * i, 8);
      return v;
    }
    case dtype::f32: {
      float v;
      std::memcpy(&v, p + 4 * i, 4);
      return v;
    }
    case dtype::f16:
    case dtype::bf16: {
      std::uint16_t v;
      std::memcpy(&v, p + 2 * i, 2);
      return t == dtype::f16 ? half_to_float(v) : bf16_to_float(v);
    }
  }
  return 0.0;
}

}  // namespace detail
}  // namespace wbwam::io
