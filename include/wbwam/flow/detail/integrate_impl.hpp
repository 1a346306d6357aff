// SPDX-License-Identifier: BSD-3-Clause
// Implementation of integrate / integrate_lockstep (flow/integrate.hpp): the steppers that let one
// solver drive one state or a (video, action) pair, and the entry checks.
#pragma once

#include <utility>

#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"
#include "wbwam/flow/detail/schedule_impl.hpp"
#include "wbwam/flow/integrate.hpp"

namespace wbwam {

template <TensorBackend Backend>
ode_workspace<Backend>::ode_workspace(shape3 shape, std::size_t buffers) : shape_(shape) {
  WBWAM_CHECK(shape.batch > 0 && shape.horizon > 0 && shape.dim > 0, "ode_workspace: expected a non-empty shape, got ",
              shape);
  WBWAM_CHECK(buffers > 0, "ode_workspace: expected at least 1 buffer, got 0");
  tensors_.reserve(buffers);
  views_.reserve(buffers);
  for (std::size_t i = 0; i < buffers; ++i) tensors_.push_back(Backend::make(shape));
  for (std::size_t i = 0; i < buffers; ++i) views_.push_back(Backend::view_of(tensors_[i]));
}

namespace detail {

/// sigma_0 + c h, exact at the step's ends.
inline double stage_sigma(double sigma0, double sigma1, double c) {
  if (c == 0.0) return sigma0;
  if (c == 1.0) return sigma1;
  return sigma0 + c * (sigma1 - sigma0);
}

/// Register file of one state: r[0] = x, r[i] = workspace buffer i - 1.
template <TensorBackend Backend>
struct registers {
  typename Backend::view x;
  ode_workspace<Backend>* workspace;
  typename Backend::view operator[](int i) const {
    return i == 0 ? x : workspace->buffer(static_cast<std::size_t>(i - 1));
  }
};

template <TensorBackend Backend>
void step_set(const registers<Backend>& r, int dst, int src, double a_h, int k) {
  using scalar = typename Backend::scalar;
  Backend::axpby(r[dst], scalar(1), r[src], scalar(a_h), r[k]);
}

template <TensorBackend Backend, class Field>
struct single_stepper {
  Field& field;
  registers<Backend> r;
  double sigma0 = 1.0, sigma1 = 0.0;
  void eval(int src, double c, int dst) {
    field(typename Backend::const_view(r[src]), stage_sigma(sigma0, sigma1, c), r[dst]);
  }
  void set(int dst, int src, double a, int k) { step_set<Backend>(r, dst, src, a * (sigma1 - sigma0), k); }
  void add(int dst, double a, int k) { Backend::axpy(r[dst], typename Backend::scalar(a * (sigma1 - sigma0)), r[k]); }
  void copy(int dst, int src) { Backend::copy(r[dst], r[src]); }
};

template <TensorBackend Backend, class Field>
struct lockstep_stepper {
  Field& field;
  registers<Backend> video, action;
  double video0 = 1.0, video1 = 0.0, action0 = 1.0, action1 = 0.0;
  void eval(int src, double c, int dst) {
    field(typename Backend::const_view(video[src]), stage_sigma(video0, video1, c),
          typename Backend::const_view(action[src]), stage_sigma(action0, action1, c), video[dst], action[dst]);
  }
  void set(int dst, int src, double a, int k) {
    step_set<Backend>(video, dst, src, a * (video1 - video0), k);
    step_set<Backend>(action, dst, src, a * (action1 - action0), k);
  }
  void add(int dst, double a, int k) {
    Backend::axpy(video[dst], typename Backend::scalar(a * (video1 - video0)), video[k]);
    Backend::axpy(action[dst], typename Backend::scalar(a * (action1 - action0)), action[k]);
  }
  void copy(int dst, int src) {
    Backend::copy(video[dst], video[src]);
    Backend::copy(action[dst], action[src]);
  }
};

/// all_finite, with a vectorized fast path: a sum of finite values is finite unless it overflows,
/// and any NaN or inf makes the sum non-finite, so only a non-finite sum needs the elementwise scan.
template <TensorBackend Backend>
bool all_finite_fast(typename Backend::const_view x) {
  return is_finite(Backend::sum(x)) || Backend::all_finite(x);
}

template <TensorBackend Backend, OdeSolver O>
void check_state(const char* what,
                 const char* name,
                 const ode_workspace<Backend>& workspace,
                 typename Backend::const_view x) {
  WBWAM_CHECK(Backend::shape(x) == workspace.shape(), what, ": ", name, ": expected the workspace shape ",
              workspace.shape(), ", got ", Backend::shape(x));
  WBWAM_CHECK(workspace.buffers() >= O::buffers, what, ": the ", name, " workspace has ", workspace.buffers(),
              " buffers, expected at least ", O::buffers, " for ", O::name);
  WBWAM_CHECK(all_finite_fast<Backend>(x), what, ": expected a finite ", name, " on entry, got NaN or inf");
}

template <TensorBackend Backend>
void check_mask(const char* what, typename Backend::const_view x, typename Backend::const_view mask) {
  const shape3 s = Backend::shape(x);
  WBWAM_CHECK(Backend::shape(mask) == s, what, ": mask: expected the state's shape ", s, ", got ",
              Backend::shape(mask));
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        const auto m = value_of(Backend::at(mask, b, t, d));
        WBWAM_CHECK(m == 0 || m == 1, what, ": mask: expected only 0 or 1, got ", m, " at [", b, ", ", t, ", ", d, "]");
      }
}

template <TensorBackend Backend>
void check_result(const char* what, const char* name, typename Backend::const_view x) {
  WBWAM_CHECK(all_finite_fast<Backend>(x), what, ": the ", name,
              " became non-finite (NaN or inf) during integration: expected a finite velocity field");
}

template <class Field, Schedule S, OdeSolver O, TensorBackend Backend>
void integrate_impl(Field& field,
                    const S& schedule,
                    const O& solver,
                    ode_workspace<Backend>& workspace,
                    typename Backend::view x,
                    const typename Backend::const_view* mask) {
  constexpr const char* what = "integrate";
  check_schedule(schedule, what);
  check_state<Backend, O>(what, "state x", workspace, x);
  if (mask) {
    check_mask<Backend>(what, x, *mask);
    Backend::multiply(x, *mask);
  }
  single_stepper<Backend, Field> st{field, registers<Backend>{x, &workspace}};
  const std::size_t n = schedule.steps();
  for (std::size_t k = 0; k < n; ++k) {
    st.sigma0 = schedule.sigma(k);
    st.sigma1 = schedule.sigma(k + 1);
    solver.step(st);
    if (mask) Backend::multiply(x, *mask);
  }
  check_result<Backend>(what, "state x", x);
}

}  // namespace detail

template <class Field, Schedule S, OdeSolver O, TensorBackend Backend>
requires VelocityField<Field, Backend>
void integrate(
    Field&& field, const S& schedule, const O& solver, ode_workspace<Backend>& workspace, typename Backend::view x) {
  detail::integrate_impl(field, schedule, solver, workspace, x, nullptr);
}

template <class Field, Schedule S, OdeSolver O, TensorBackend Backend>
requires VelocityField<Field, Backend>
void integrate(Field&& field,
               const S& schedule,
               const O& solver,
               ode_workspace<Backend>& workspace,
               typename Backend::view x,
               typename Backend::const_view mask) {
  detail::integrate_impl(field, schedule, solver, workspace, x, &mask);
}

template <class Field, Schedule SV, Schedule SA, OdeSolver O, TensorBackend Backend, class Hook>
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
                        std::optional<typename Backend::const_view> action_mask,
                        Hook&& hook) {
  constexpr const char* what = "integrate_lockstep";
  detail::check_schedule(video_schedule, "integrate_lockstep (video schedule)");
  detail::check_schedule(action_schedule, "integrate_lockstep (action schedule)");
  WBWAM_CHECK(video_schedule.steps() == action_schedule.steps(), what,
              ": expected the video and action schedules to have the same number of steps, got ",
              video_schedule.steps(), " (video) and ", action_schedule.steps(), " (action)");
  detail::check_state<Backend, O>(what, "video state", video_workspace, x_video);
  detail::check_state<Backend, O>(what, "action state", action_workspace, x_action);
  WBWAM_CHECK(&video_workspace != &action_workspace, what, ": expected two distinct workspaces, got one twice");
  if (action_mask) {
    detail::check_mask<Backend>(what, x_action, *action_mask);
    Backend::multiply(x_action, *action_mask);
  }
  detail::lockstep_stepper<Backend, Field> st{field, detail::registers<Backend>{x_video, &video_workspace},
                                              detail::registers<Backend>{x_action, &action_workspace}};
  const std::size_t n = video_schedule.steps();
  for (std::size_t k = 0; k < n; ++k) {
    st.video0 = video_schedule.sigma(k);
    st.video1 = video_schedule.sigma(k + 1);
    st.action0 = action_schedule.sigma(k);
    st.action1 = action_schedule.sigma(k + 1);
    solver.step(st);
    if (action_mask) Backend::multiply(x_action, *action_mask);
    hook(k + 1, x_video, x_action);
  }
  detail::check_result<Backend>(what, "video state", x_video);
  detail::check_result<Backend>(what, "action state", x_action);
}

template <TensorBackend Backend, std::uniform_random_bit_generator G>
void fill_standard_normal(typename Backend::view x, G& g) {
  using scalar = typename Backend::scalar;
  const shape3 s = Backend::shape(x);
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) Backend::at(x, b, t, d) = scalar(standard_normal(g));
}

template <TensorBackend Backend>
void fill_standard_normal(typename Backend::view x, std::uint64_t seed) {
  pcg32 g(seed);
  fill_standard_normal<Backend>(x, g);
}

}  // namespace wbwam
