// SPDX-License-Identifier: BSD-3-Clause
// The parameter registry: every trainable tensor of a network, with a unique name (PyTorch /
// Wan style, e.g. "blocks.0.self_attn.q.weight"), a shape, its value and its gradient.
#pragma once

#include <cmath>
#include <deque>
#include <initializer_list>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn {

/// One named tensor. The value is stored as a row-major matrix [prod(shape[:-1]), shape[-1]]:
/// a Linear weight {out, in} is [out, in], a 1-D tensor {n} is [1, n], a scalar {} is [1, 1].
template <class Scalar>
struct parameter {
  std::string name;
  std::vector<index_t> shape;
  matrix<Scalar> value;
  matrix<Scalar> grad;
  /// Frozen (PyTorch `requires_grad = False`; set by `freeze`): the MoT training step leaves its
  /// gradient at zero, and adamw::step and clip_grad_norm leave it alone (no update, no decay, no moments).
  bool frozen = false;
  /// No gradient reached it since the last zero_grad (PyTorch: `grad is None`): adamw::step skips it
  /// (no decay, no moment update). Set by the code that knows a whole group went unused — the MoT
  /// training step for the video expert on a batch without video; zero_grad clears it.
  bool idle = false;

  index_t numel() const { return value.size(); }
  index_t ndim() const { return static_cast<index_t>(shape.size()); }
  /// The value as a row vector (for 1-D parameters: biases, norm weights).
  auto row() { return value.row(0); }
  auto row() const { return value.row(0); }
  auto grad_row() { return grad.row(0); }
};

/// The storage shape [rows, cols] of a tensor shape.
inline std::pair<index_t, index_t> storage_shape(const std::vector<index_t>& shape) {
  if (shape.empty()) return {1, 1};
  index_t rows = 1;
  for (std::size_t i = 0; i + 1 < shape.size(); ++i) rows *= shape[i];
  return {rows, shape.back()};
}

/// "[a, b, c]" for messages.
inline std::string shape_string(const std::vector<index_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

/// Named parameters in registration order. References returned by `add` stay valid for the life
/// of the registry (the storage is a deque), so modules keep pointers to their parameters.
/// Names must be unique; lookups of unknown names throw wbwam::error.
template <class Scalar>
class parameter_registry {
 public:
  using scalar = Scalar;

  parameter_registry() = default;
  parameter_registry(const parameter_registry&) = delete;  // modules point into it
  parameter_registry& operator=(const parameter_registry&) = delete;

  /// Register a zero-initialised tensor `name` of `shape` (gradient zeroed too).
  parameter<Scalar>& add(const std::string& name, std::vector<index_t> shape) {
    WBWAM_CHECK(!name.empty(), "parameter_registry::add: expected a non-empty name");
    WBWAM_CHECK(index_.find(name) == index_.end(), "parameter_registry::add: duplicate parameter name '", name, "'");
    for (index_t d : shape)
      WBWAM_CHECK(d >= 0, "parameter_registry::add: '", name, "' expected non-negative extents, got ",
                  shape_string(shape));
    const auto [rows, cols] = storage_shape(shape);
    params_.push_back(parameter<Scalar>{name, std::move(shape), matrix<Scalar>::Zero(rows, cols),
                                        matrix<Scalar>::Zero(rows, cols), false, false});
    index_.emplace(name, params_.size() - 1);
    return params_.back();
  }

  bool contains(const std::string& name) const { return index_.find(name) != index_.end(); }

  parameter<Scalar>& get(const std::string& name) { return params_[lookup(name)]; }
  const parameter<Scalar>& get(const std::string& name) const { return params_[lookup(name)]; }

  /// Set every gradient to zero (modules accumulate into gradients) and clear the `idle` flags.
  void zero_grad() {
    for (auto& p : params_) {
      p.grad.setZero();
      p.idle = false;
    }
  }

  std::size_t size() const { return params_.size(); }
  /// Total number of scalars over all parameters.
  index_t numel() const {
    index_t n = 0;
    for (const auto& p : params_) n += p.numel();
    return n;
  }

  auto begin() { return params_.begin(); }
  auto end() { return params_.end(); }
  auto begin() const { return params_.begin(); }
  auto end() const { return params_.end(); }
  parameter<Scalar>& operator[](std::size_t i) { return params_[i]; }
  const parameter<Scalar>& operator[](std::size_t i) const { return params_[i]; }

 private:
  std::size_t lookup(const std::string& name) const {
    const auto it = index_.find(name);
    WBWAM_CHECK(it != index_.end(), "parameter_registry: unknown parameter name '", name, "' (", params_.size(),
                " parameters registered)");
    return it->second;
  }
  std::deque<parameter<Scalar>> params_;
  std::map<std::string, std::size_t> index_;
};

/// Whether parameter `name` matches `pattern`: '*' matches any run of characters (dots included),
/// every other character itself, and a pattern also names the module subtree below it — "video"
/// matches "video" and "video.blocks.0.ffn.0.weight", but not "video_head.weight";
/// "action.blocks.*.ffn" matches every action block's FFN parameters.
inline bool parameter_name_matches(std::string_view pattern, std::string_view name) {
  // Iterative glob with one back-tracking point (the last '*'), then the subtree rule.
  auto glob = [](std::string_view p, std::string_view n, bool subtree) {
    std::size_t i = 0, j = 0, star = std::string_view::npos, mark = 0;
    while (j < n.size()) {
      if (i < p.size() && p[i] == '*') {
        star = i++;
        mark = j;
      } else if (i < p.size() && p[i] == n[j]) {
        ++i;
        ++j;
      } else if (i == p.size() && subtree && n[j] == '.') {
        return true;  // the pattern matched a module prefix of the name
      } else if (star != std::string_view::npos) {
        i = star + 1;
        j = ++mark;
      } else {
        return false;
      }
    }
    while (i < p.size() && p[i] == '*') ++i;
    return i == p.size();
  };
  return glob(pattern, name, true);
}

/// Freezes (or, with `frozen = false`, unfreezes) every parameter whose name matches one of
/// `patterns` (parameter_name_matches). Returns how many parameters matched. A pattern that matches
/// no parameter throws wbwam::error (a misspelt name must not silently freeze nothing).
template <class Scalar>
std::size_t freeze(parameter_registry<Scalar>& reg, std::span<const std::string> patterns, bool frozen = true) {
  for (const auto& pattern : patterns) {
    WBWAM_CHECK(!pattern.empty(), "freeze: expected non-empty name patterns");
    bool hit = false;
    for (const auto& p : reg) hit = hit || parameter_name_matches(pattern, p.name);
    WBWAM_CHECK(hit, "freeze: the pattern '", pattern, "' matches none of the ", reg.size(), " parameters");
  }
  std::size_t n = 0;
  for (auto& p : reg) {
    bool hit = false;
    for (const auto& pattern : patterns) hit = hit || parameter_name_matches(pattern, p.name);
    if (!hit) continue;
    p.frozen = frozen;
    ++n;
  }
  return n;
}
template <class Scalar>
std::size_t freeze(parameter_registry<Scalar>& reg, std::initializer_list<std::string> patterns, bool frozen = true) {
  return freeze(reg, std::span<const std::string>(patterns.begin(), patterns.size()), frozen);
}

// --- initialisers (randomness only through wbwam::pcg32-style generators) ------------------------

/// value ~ U(-bound, bound) elementwise (PyTorch nn.Linear uses bound = 1/sqrt(fan_in)).
template <class Scalar, std::uniform_random_bit_generator G>
void init_uniform(parameter<Scalar>& p, G& g, double bound) {
  for (index_t i = 0; i < p.value.size(); ++i) p.value.data()[i] = static_cast<Scalar>(uniform(g, -bound, bound));
}

/// value ~ N(0, std²) elementwise.
template <class Scalar, std::uniform_random_bit_generator G>
void init_normal(parameter<Scalar>& p, G& g, double std) {
  for (index_t i = 0; i < p.value.size(); ++i) p.value.data()[i] = static_cast<Scalar>(std * standard_normal(g));
}

/// Xavier/Glorot uniform for a 2-D weight [fan_out, fan_in]: bound = sqrt(6 / (fan_in + fan_out)).
template <class Scalar, std::uniform_random_bit_generator G>
void init_xavier_uniform(parameter<Scalar>& p, G& g) {
  const double fan_out = static_cast<double>(p.value.rows()), fan_in = static_cast<double>(p.value.cols());
  init_uniform(p, g, std::sqrt(6.0 / (fan_in + fan_out)));
}

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(parameter_registry);

}  // namespace wbwam::nn
