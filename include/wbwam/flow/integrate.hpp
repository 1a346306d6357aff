// SPDX-License-Identifier: BSD-3-Clause
// Sampling: integrate dx/dsigma = v(x, sigma) from sigma = 1 (noise) to sigma = 0 (data) in place,
// on a Schedule, with an OdeSolver, in a workspace allocated once (Pinocchio's Model/Data split:
// the schedule and solver are the model, ode_workspace is the data).
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/flow/schedule.hpp"
#include "wbwam/flow/solver.hpp"

namespace wbwam {

/// A velocity field `F` over backend `B`: `f(x, sigma, v_out)` writes v_hat(x, sigma) into v_out,
/// with x a `B::const_view`, sigma a double in [0, 1] (noise at one) and v_out a `B::view` of x's
/// shape that never aliases x. It is called O::evaluations times per step and should not allocate.
template <class F, class B>
concept VelocityField = TensorBackend<B> && std::invocable<F&, typename B::const_view, double, typename B::view>;

/// A joint video/action field: `f(x_video, sigma_video, x_action, sigma_action, v_video, v_action)`,
/// one network call producing both velocities (Fast-WAM `infer_joint`).
template <class F, class B>
concept JointVelocityField = TensorBackend<B> && std::
    invocable<F&, typename B::const_view, double, typename B::const_view, double, typename B::view, typename B::view>;

/// Preallocated registers for the solvers: `buffers` tensors of one shape. Allocates only in the
/// constructor; integrate() never allocates.
template <TensorBackend Backend>
class ode_workspace {
 public:
  /// Enough registers for every solver shipped (rk4 needs 3).
  static constexpr std::size_t default_buffers = 3;
  explicit ode_workspace(shape3 shape, std::size_t buffers = default_buffers);
  ode_workspace(const ode_workspace&) = delete;  // the views point into this object's tensors
  ode_workspace& operator=(const ode_workspace&) = delete;
  ode_workspace(ode_workspace&&) noexcept = default;
  ode_workspace& operator=(ode_workspace&&) noexcept = default;
  shape3 shape() const { return shape_; }
  std::size_t buffers() const { return tensors_.size(); }
  typename Backend::view buffer(std::size_t i) { return views_[i]; }

 private:
  shape3 shape_;
  std::vector<typename Backend::tensor> tensors_;
  std::vector<typename Backend::view> views_;
};

/// Integrates x from sigma_0 = 1 to sigma_N = 0 in place: for k = 0..N-1, one solver step
/// sigma_k -> sigma_{k+1}. x holds the initial noise on entry and the sample on return.
/// Throws wbwam::error if x's shape differs from the workspace's, the workspace has fewer than
/// O::buffers registers, the schedule breaks its contract, or x is non-finite on entry or on return.
template <class Field, Schedule S, OdeSolver O, TensorBackend Backend>
requires VelocityField<Field, Backend>
void integrate(
    Field&& field, const S& schedule, const O& solver, ode_workspace<Backend>& workspace, typename Backend::view x);

/// The same with a 0/1 mask of x's shape: x ⊙= mask on entry and after every step, so masked
/// dims (e.g. layout padding 72..95) are exactly zero throughout (b.3 `_zero_inference_action_padding`).
/// Throws wbwam::error if the mask has another shape or holds a value other than 0 or 1.
template <class Field, Schedule S, OdeSolver O, TensorBackend Backend>
requires VelocityField<Field, Backend>
void integrate(Field&& field,
               const S& schedule,
               const O& solver,
               ode_workspace<Backend>& workspace,
               typename Backend::view x,
               typename Backend::const_view mask);

/// The default lock-step hook: does nothing.
struct no_step_hook {
  template <class V>
  void operator()(std::size_t, V, V) const {}
};

/// Video and action integrated together, each on its own schedule (both with N steps): step k
/// takes video sigma_v,k -> sigma_v,k+1 and action sigma_a,k -> sigma_a,k+1, every field call
/// seeing both states at the same stage. After step k (k = 1..N) the action mask (if any) is
/// applied and then `hook(k, x_video, x_action)` runs, e.g. to re-pin the clean first video frame
/// (b.1 `infer_joint`). Throws wbwam::error as integrate() does, and if the step counts differ.
template <class Field, Schedule SV, Schedule SA, OdeSolver O, TensorBackend Backend, class Hook = no_step_hook>
requires JointVelocityField<Field, Backend> &&
    std::invocable<Hook&, std::size_t, typename Backend::view, typename Backend::view>
void integrate_lockstep(Field&& field,
                        const SV& video_schedule,
                        const SA& action_schedule,
                        const O& solver,
                        ode_workspace<Backend>& video_workspace,
                        ode_workspace<Backend>& action_workspace,
                        typename Backend::view x_video,
                        typename Backend::view x_action,
                        std::optional<typename Backend::const_view> action_mask = std::nullopt,
                        Hook&& hook = {});

/// Fills x with independent standard normals (wbwam::standard_normal), in [b, t, d] row-major order.
template <TensorBackend Backend, std::uniform_random_bit_generator G>
void fill_standard_normal(typename Backend::view x, G& g);

/// The same from a fresh pcg32(seed): a fixed seed gives the same noise on every call (WB-WAM's
/// deployment uses a fixed inference seed, b.4).
template <TensorBackend Backend>
void fill_standard_normal(typename Backend::view x, std::uint64_t seed);

}  // namespace wbwam

#include "wbwam/flow/detail/integrate_impl.hpp"
