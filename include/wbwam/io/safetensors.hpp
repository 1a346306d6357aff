// SPDX-License-Identifier: BSD-3-Clause
// Checkpoints in the safetensors format (huggingface/safetensors): an 8-byte little-endian header
// length N, N bytes of JSON header, then the raw little-endian tensor bytes. The header maps each
// tensor name to {"dtype", "shape", "data_offsets": [begin, end]} (offsets into the data buffer) and
// may hold "__metadata__": {string: string} — wbwam stores the model config, the normaliser mode
// and stats, and the action layout there. Needs target wbwam::json (nlohmann-json).
//
// Reading accepts F64, F32, F16, BF16 (converted to the registry's Scalar); writing emits F32 (the
// default) or F64. The reader rejects, with a wbwam::error naming the tensor where there is one:
// truncated files, a header longer than the limit (100 MB) or than the file, malformed JSON,
// duplicate names, unknown or unsupported dtypes, offsets out of range / overlapping / leaving
// holes or trailing bytes, byte ranges that do not match the shape, and NaN/inf values.
// Loading into a registry also rejects missing tensors, shape mismatches and (strict mode)
// tensors the registry does not know. A failed load leaves the registry unchanged.
#pragma once

#include <bit>
#include <cmath>
#include <cstring>
#include <string_view>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "wbwam/io/detail/safetensors_parse.hpp"
#include "wbwam/io/file.hpp"
#include "wbwam/nn/parameters.hpp"

namespace wbwam::io {

static_assert(std::endian::native == std::endian::little, "wbwam's safetensors I/O assumes a little-endian host");

/// A parsed, validated safetensors file held in memory.
class safetensors_file {
 public:
  /// Parse the bytes of a whole file (validated; throws wbwam::error).
  static safetensors_file parse(std::vector<unsigned char> bytes, const safetensors_limits& limits = {}) {
    safetensors_file f;
    auto h = detail::parse_header(bytes.data(), bytes.size(), limits);
    f.tensors_ = std::move(h.tensors);
    f.metadata_ = std::move(h.metadata);
    f.data_begin_ = h.data_begin;
    f.bytes_ = std::move(bytes);
    for (std::size_t i = 0; i < f.tensors_.size(); ++i) f.index_.emplace(f.tensors_[i].name, i);
    return f;
  }

  /// Read and parse a file from disk: a regular file of at most `limits.max_file_bytes` (io/file.hpp).
  /// Every error names the path.
  static safetensors_file read(const std::string& path, const safetensors_limits& limits = {}) {
    const std::string text = read_input_file(path, "safetensors file", file_limits{limits.max_file_bytes});
    std::vector<unsigned char> bytes(text.begin(), text.end());
    try {
      return parse(std::move(bytes), limits);
    } catch (const error& e) {
      ::wbwam::detail::raise(::wbwam::detail::concat("safetensors file '", path, "': ",
                                                     std::string_view(e.what()).substr(7)));  // drop "wbwam: "
    }
  }

  /// The "__metadata__" entries (empty when absent).
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  /// A metadata value; throws wbwam::error naming the key when absent.
  const std::string& metadata(const std::string& key) const {
    const auto it = metadata_.find(key);
    WBWAM_CHECK(it != metadata_.end(), "safetensors: no metadata key '", key, "'");
    return it->second;
  }
  /// All tensors, in data-offset order.
  const std::vector<safetensors_tensor>& tensors() const { return tensors_; }
  bool contains(const std::string& name) const { return index_.count(name) != 0; }
  const safetensors_tensor& tensor(const std::string& name) const {
    const auto it = index_.find(name);
    WBWAM_CHECK(it != index_.end(), "safetensors: no tensor named '", name, "' in the file");
    return tensors_[it->second];
  }

  /// The raw little-endian bytes of `t` in the file: [data(t), data(t) + t.end - t.begin).
  const unsigned char* data(const safetensors_tensor& t) const { return bytes_.data() + data_begin_ + t.begin; }

  /// Convert the values of `t` into dst[0 .. numel) as Scalar; NaN/inf throws naming the tensor.
  template <class Scalar>
  void copy_values(const safetensors_tensor& t, Scalar* dst) const {
    const unsigned char* p = bytes_.data() + data_begin_ + t.begin;
    const std::uint64_t n = t.numel();
    for (std::uint64_t i = 0; i < n; ++i) {
      const double v = detail::load_element(p, t.type, i);
      WBWAM_CHECK(std::isfinite(v), "safetensors: tensor '", t.name, "': element ", i, " is ", v,
                  " (expected finite values)");
      if constexpr (std::is_floating_point_v<Scalar>)  // checked before the cast (out of range is UB)
        WBWAM_CHECK(std::abs(v) <= static_cast<double>(std::numeric_limits<Scalar>::max()), "safetensors: tensor '",
                    t.name, "': element ", i, " = ", v, " overflows the model's scalar type");
      dst[i] = static_cast<Scalar>(v);
    }
  }

 private:
  std::vector<unsigned char> bytes_;
  std::vector<safetensors_tensor> tensors_;
  std::map<std::string, std::size_t> index_;
  std::map<std::string, std::string> metadata_;
  std::uint64_t data_begin_ = 0;
};

/// Serialise the registry's values (in registration order) with `metadata`. The header is padded
/// with spaces so that the data buffer starts at a multiple of 8 bytes (as the reference writer).
/// NaN/inf values throw naming the parameter.
template <class Scalar>
std::vector<unsigned char> serialize_safetensors(const nn::parameter_registry<Scalar>& reg,
                                                 const std::map<std::string, std::string>& metadata = {},
                                                 dtype type = dtype::f32) {
  WBWAM_CHECK(type == dtype::f32 || type == dtype::f64, "safetensors: wbwam writes F32 or F64, got ", dtype_name(type));
  const std::size_t esize = detail::dtype_size(type);
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::uint64_t offset = 0;
  for (const auto& p : reg) {
    WBWAM_CHECK(p.name != "__metadata__", "safetensors: a parameter may not be named __metadata__");
    WBWAM_CHECK(p.value.allFinite(), "safetensors: parameter '", p.name, "' holds NaN or inf; refusing to write it");
    const std::uint64_t nbytes = static_cast<std::uint64_t>(p.numel()) * esize;
    header[p.name] = {{"dtype", dtype_name(type)}, {"shape", p.shape}, {"data_offsets", {offset, offset + nbytes}}};
    offset += nbytes;
  }
  std::string text = header.dump();
  text.append((8 - (text.size() % 8)) % 8, ' ');
  std::vector<unsigned char> out(8 + text.size() + offset);
  const std::uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<unsigned char>((n >> (8 * i)) & 0xffu);
  std::memcpy(out.data() + 8, text.data(), text.size());
  unsigned char* data = out.data() + 8 + text.size();
  for (const auto& p : reg) {
    for (index_t i = 0; i < p.numel(); ++i) {
      const Scalar v = p.value.data()[i];
      if (type == dtype::f32) {
        const auto f = static_cast<float>(v);
        std::memcpy(data, &f, 4);
      } else {
        const auto d = static_cast<double>(v);
        std::memcpy(data, &d, 8);
      }
      data += esize;
    }
  }
  return out;
}

/// Write the registry to `path` (see serialize_safetensors).
template <class Scalar>
void save_safetensors(const std::string& path,
                      const nn::parameter_registry<Scalar>& reg,
                      const std::map<std::string, std::string>& metadata = {},
                      dtype type = dtype::f32) {
  const auto bytes = serialize_safetensors(reg, metadata, type);
  write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                        "safetensors file");
}

struct load_options {
  /// Reject tensors of the file that the registry does not have (default). Off: ignore them.
  bool strict = true;
};

/// Copy the file's tensors into the registry's values: every registry parameter must be in the file
/// with the same shape. All checks and conversions happen before any value is overwritten.
template <class Scalar>
void load_safetensors(const safetensors_file& file, nn::parameter_registry<Scalar>& reg, load_options opt = {}) {
  std::vector<nn::matrix<Scalar>> staged;
  staged.reserve(reg.size());
  for (const auto& p : reg) {
    WBWAM_CHECK(file.contains(p.name), "safetensors: tensor '", p.name,
                "' expected by the model is missing from the file");
    const auto& t = file.tensor(p.name);
    bool same = t.shape.size() == p.shape.size();
    for (std::size_t i = 0; same && i < t.shape.size(); ++i) same = t.shape[i] == static_cast<std::int64_t>(p.shape[i]);
    std::vector<index_t> fs(t.shape.begin(), t.shape.end());
    WBWAM_CHECK(same, "safetensors: tensor '", p.name, "': shape ", nn::shape_string(fs),
                " in the file, the model expects ", nn::shape_string(p.shape));
    staged.emplace_back(p.value.rows(), p.value.cols());
    file.copy_values(t, staged.back().data());
  }
  if (opt.strict)
    for (const auto& t : file.tensors())
      WBWAM_CHECK(reg.contains(t.name), "safetensors: tensor '", t.name,
                  "' in the file is not a parameter of the model");
  for (std::size_t i = 0; i < reg.size(); ++i) reg[i].value = std::move(staged[i]);
}

/// Read `path` into the registry and return its metadata.
template <class Scalar>
std::map<std::string, std::string> load_safetensors(const std::string& path,
                                                    nn::parameter_registry<Scalar>& reg,
                                                    load_options opt = {}) {
  const auto file = safetensors_file::read(path);
  load_safetensors(file, reg, opt);
  return file.metadata();
}

}  // namespace wbwam::io
