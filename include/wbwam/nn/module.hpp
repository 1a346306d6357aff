// SPDX-License-Identifier: BSD-3-Clause
// The Module concept: a token-wise layer with a forward pass and a backward pass.
#pragma once

#include <concepts>

#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn {

/// A token-wise module `M` (Linear, LayerNorm, RMSNorm, GELU, SiLU, feed_forward) provides
///  - `M::scalar`, `M::workspace` (default-constructible; sized on the first forward, reused after)
///  - `m.input_dim()`, `m.output_dim()`
///  - `m.forward(ws, x, y)`: x [N, input_dim] -> y [N, output_dim]; caches in `ws` what backward needs.
///  - `m.backward(ws, dy, dx)`: given ∂L/∂y [N, output_dim] of the last forward on `ws`, writes
///    ∂L/∂x [N, input_dim] into dx (an empty dx skips it) and ADDS ∂L/∂θ into the parameters'
///    gradients (so a batch looped over samples accumulates; call registry.zero_grad() per step).
///  - `m.apply(x, y)`: inference forward, no caching, no workspace.
/// The module itself is the constant structure (config + pointers into a parameter_registry);
/// everything a call writes lives in the workspace, so one module serves many workspaces.
template <class M>
concept Module =
    requires(const M& m, typename M::workspace& ws, cref<typename M::scalar> x, mref<typename M::scalar> y) {
  typename M::scalar;
  requires std::default_initializable<typename M::workspace>;
  { m.input_dim() } -> std::convertible_to<index_t>;
  { m.output_dim() } -> std::convertible_to<index_t>;
  m.forward(ws, x, y);
  m.backward(ws, x, y);
  m.apply(x, y);
};

}  // namespace wbwam::nn
