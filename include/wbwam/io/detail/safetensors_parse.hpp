// SPDX-License-Identifier: BSD-3-Clause
// safetensors header parsing and validation (every malformed-file path ends in a wbwam::error).
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "wbwam/config.hpp"
#include "wbwam/io/detail/safetensors_dtype.hpp"
#include "wbwam/io/json.hpp"

namespace wbwam::io {

/// One tensor of a safetensors file: its name, dtype, shape and byte range [begin, end) within the
/// data buffer (which starts right after the header).
struct safetensors_tensor {
  std::string name;
  dtype type = dtype::f32;
  std::vector<std::int64_t> shape;
  std::uint64_t begin = 0, end = 0;
  std::uint64_t numel() const {
    std::uint64_t n = 1;
    for (auto d : shape) n *= static_cast<std::uint64_t>(d);
    return n;
  }
};

/// Limits on what the reader accepts.
struct safetensors_limits {
  std::uint64_t max_header_bytes = 100ull << 20;  ///< 100 MB, the cap of the reference implementation
  std::uint64_t max_file_bytes = 16ull << 30;     ///< largest file safetensors_file::read accepts (16 GiB)
};

namespace detail {

inline std::uint64_t read_u64_le(const unsigned char* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

inline std::uint64_t json_uint(const nlohmann::json& j, const std::string& tensor, const char* what) {
  WBWAM_CHECK(j.is_number_unsigned() || (j.is_number_integer() && j.get<std::int64_t>() >= 0), "safetensors: tensor '",
              tensor, "': expected ", what, " to be a non-negative integer, got ", json_shown(j));
  return j.get<std::uint64_t>();
}

/// A shape for a message, at most 8 extents.
inline std::string shape_shown(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size() && i < 8; ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() > 8 ? ", ...]" : "]");
}

struct parsed_header {
  std::vector<safetensors_tensor> tensors;  // in offset order
  std::map<std::string, std::string> metadata;
  std::uint64_t data_begin = 0;
};

/// Parse and validate the header of `bytes` (the whole file).
inline parsed_header parse_header(const unsigned char* bytes, std::uint64_t size, const safetensors_limits& limits) {
  WBWAM_CHECK(size >= 8, "safetensors: truncated file: ", size, " bytes, expected at least 8 (the header length)");
  const std::uint64_t n = read_u64_le(bytes);
  WBWAM_CHECK(n <= limits.max_header_bytes, "safetensors: header length ", n, " bytes exceeds the limit of ",
              limits.max_header_bytes, " bytes");
  WBWAM_CHECK(n <= size - 8, "safetensors: truncated file: header of ", n, " bytes but only ", size - 8,
              " bytes follow the length");
  WBWAM_CHECK(n >= 2 && bytes[8] == '{', "safetensors: expected the header to be a JSON object starting with '{'");
  parsed_header out;
  out.data_begin = 8 + n;
  const std::uint64_t buffer = size - out.data_begin;

  // Duplicate names (nlohmann would silently keep the last one) and deep nesting are refused.
  const nlohmann::json header = parse_json_strict(
      std::string_view(reinterpret_cast<const char*>(bytes + 8), static_cast<std::size_t>(n)), "safetensors header");
  WBWAM_CHECK(header.is_object(), "safetensors: expected the header to be a JSON object, got ", header.type_name());

  for (const auto& [name, entry] : header.items()) {
    if (name == "__metadata__") {
      WBWAM_CHECK(entry.is_object(), "safetensors: expected __metadata__ to be an object, got ", entry.type_name());
      for (const auto& [k, v] : entry.items()) {
        WBWAM_CHECK(v.is_string(), "safetensors: __metadata__['", k, "']: expected a string, got ", v.type_name());
        out.metadata.emplace(k, v.get<std::string>());
      }
      continue;
    }
    WBWAM_CHECK(entry.is_object(), "safetensors: tensor '", name, "': expected an object, got ", entry.type_name());
    for (const auto& [k, v] : entry.items()) {
      (void)v;
      WBWAM_CHECK(k == "dtype" || k == "shape" || k == "data_offsets", "safetensors: tensor '", name,
                  "': unexpected field '", k, "' (expected dtype, shape, data_offsets)");
    }
    WBWAM_CHECK(entry.contains("dtype") && entry.contains("shape") && entry.contains("data_offsets"),
                "safetensors: tensor '", name, "': expected the fields dtype, shape and data_offsets");
    const auto& jd = entry["dtype"];
    WBWAM_CHECK(jd.is_string(), "safetensors: tensor '", name, "': expected dtype to be a string, got ", json_shown(jd));
    const auto dname = jd.get<std::string>();
    safetensors_tensor t;
    t.name = name;
    WBWAM_CHECK(spec_dtype_size(dname) != 0, "safetensors: tensor '", name, "': unknown dtype '", dname, "'");
    WBWAM_CHECK(parse_dtype(dname, t.type), "safetensors: tensor '", name, "': dtype ", dname,
                " is not supported (wbwam reads F64, F32, F16, BF16)");
    const auto& js = entry["shape"];
    WBWAM_CHECK(js.is_array(), "safetensors: tensor '", name, "': expected shape to be an array, got ", json_shown(js));
    std::uint64_t numel = 1;
    bool overflow = false;
    for (const auto& d : js) {
      const std::uint64_t e = json_uint(d, name, "every shape entry");
      if (e != 0 && numel > std::numeric_limits<std::uint64_t>::max() / e) overflow = true;
      numel *= e;
      t.shape.push_back(
          static_cast<std::int64_t>(std::min<std::uint64_t>(e, std::numeric_limits<std::int64_t>::max())));
    }
    const std::uint64_t esize = dtype_size(t.type);
    WBWAM_CHECK(!overflow && numel <= buffer / esize + 1, "safetensors: tensor '", name, "': shape ", shape_shown(t.shape),
                " does not fit in the ", buffer, "-byte data buffer");
    const auto& jo = entry["data_offsets"];
    WBWAM_CHECK(jo.is_array() && jo.size() == 2, "safetensors: tensor '", name,
                "': expected data_offsets to be [begin, end], got ", json_shown(jo));
    t.begin = json_uint(jo[0], name, "data_offsets[0]");
    t.end = json_uint(jo[1], name, "data_offsets[1]");
    WBWAM_CHECK(t.begin <= t.end && t.end <= buffer, "safetensors: tensor '", name, "': data_offsets [", t.begin, ", ",
                t.end, "] out of range of the ", buffer, "-byte data buffer");
    WBWAM_CHECK(t.end - t.begin == numel * esize, "safetensors: tensor '", name, "': data_offsets span ",
                t.end - t.begin, " bytes but shape ", shape_shown(t.shape), " of ", dname, " needs ", numel * esize);
    out.tensors.push_back(std::move(t));
  }

  // The byte buffer must be covered exactly: no overlap, no hole, nothing left over.
  std::sort(out.tensors.begin(), out.tensors.end(),
            [](const auto& a, const auto& b) { return a.begin != b.begin ? a.begin < b.begin : a.end < b.end; });
  std::uint64_t pos = 0;
  const safetensors_tensor* prev = nullptr;
  for (const auto& t : out.tensors) {
    WBWAM_CHECK(t.begin >= pos, "safetensors: tensor '", t.name, "' (bytes [", t.begin, ", ", t.end,
                ")) overlaps tensor '", prev ? prev->name : std::string(), "' (ending at ", pos, ")");
    WBWAM_CHECK(t.begin == pos, "safetensors: hole in the data buffer: bytes [", pos, ", ", t.begin,
                ") before tensor '", t.name, "' belong to no tensor");
    pos = t.end;
    prev = &t;
  }
  WBWAM_CHECK(pos == buffer, "safetensors: the data buffer has ", buffer, " bytes but the tensors cover only ", pos,
              " (trailing bytes belong to no tensor)");
  return out;
}

}  // namespace detail
}  // namespace wbwam::io
