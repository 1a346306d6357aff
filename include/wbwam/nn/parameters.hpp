// SPDX-License-Identifier: BSD-3-Clause
// The parameter registry: every trainable tensor of a network, with a unique name (PyTorch /
// Wan style, e.g. "blocks.0.self_attn.q.weight"), a shape, its value and its gradient.
#pragma once

#include <cmath>
#include <deque>
#include <map>
#include <string>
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
    params_.push_back(
        parameter<Scalar>{name, std::move(shape), matrix<Scalar>::Zero(rows, cols), matrix<Scalar>::Zero(rows, cols)});
    index_.emplace(name, params_.size() - 1);
    return params_.back();
  }

  bool contains(const std::string& name) const { return index_.find(name) != index_.end(); }

  parameter<Scalar>& get(const std::string& name) { return params_[lookup(name)]; }
  const parameter<Scalar>& get(const std::string& name) const { return params_[lookup(name)]; }

  /// Set every gradient to zero (modules accumulate into gradients).
  void zero_grad() {
    for (auto& p : params_) p.grad.setZero();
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
