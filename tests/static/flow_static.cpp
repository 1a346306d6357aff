// SPDX-License-Identifier: BSD-3-Clause
// The flow-matching concepts, checked at compile time: every shipped model satisfies its concept,
// and near misses do not.
#include <Eigen/Core>
#include <concepts>
#include <span>
#include <type_traits>
#include <unsupported/Eigen/AutoDiff>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/flow.hpp"

namespace {
using namespace wbwam;
using AD = Eigen::AutoDiffScalar<Eigen::VectorXd>;

// --- time conventions: the two times do not mix silently ---------------------------------------
static_assert(!std::is_convertible_v<data_time, sigma_time> && !std::is_convertible_v<sigma_time, data_time>);
static_assert(!std::is_constructible_v<sigma_time, data_time>);
static_assert(!std::is_convertible_v<double, sigma_time>);  // explicit construction only (range-checked)
static_assert(std::same_as<decltype(to_sigma(data_time(0.5))), sigma_time>);
static_assert(to_sigma(data_time(0.25)).value() == 0.75);
static_assert(std::is_trivially_copyable_v<sigma_time> && sizeof(sigma_time) == sizeof(double));
static_assert(TimeConvention<noise_at_one> && TimeConvention<data_at_one> && !TimeConvention<double>);

// --- ProbabilityPath -----------------------------------------------------------------------------
static_assert(ProbabilityPath<linear_path<eigen_backend<double>>>);
static_assert(ProbabilityPath<linear_path<eigen_backend<float>>>);
static_assert(ProbabilityPath<linear_path<eigen_backend<AD>>>);
static_assert(ProbabilityPath<linear_path<plain_backend<double>>>);
static_assert(!ProbabilityPath<eigen_backend<double>>);
static_assert(!ProbabilityPath<int>);
struct path_without_target {
  using backend = eigen_backend<double>;
  using convention = noise_at_one;
  void interpolate(backend::const_view, backend::const_view, std::span<const sigma_time>, backend::view) const {}
};
static_assert(!ProbabilityPath<path_without_target>);

// --- TimeSampler ---------------------------------------------------------------------------------
static_assert(TimeSampler<shifted_uniform_sampler> && TimeSampler<uniform_sampler> &&
              TimeSampler<logit_normal_sampler>);
static_assert(TimeSampler<scaled_beta_sampler<noise_at_one>> && TimeSampler<scaled_beta_sampler<data_at_one>>);
static_assert(TimeSampler<converted_sampler<noise_at_one, scaled_beta_sampler<data_at_one>>>);
static_assert(std::same_as<decltype(gr00t_n16_beta_sampler())::convention, data_at_one>);
static_assert(
    std::same_as<decltype(with_convention<noise_at_one>(gr00t_n16_beta_sampler()))::convention, noise_at_one>);
struct sampler_returning_double {
  using convention = noise_at_one;
  template <class G>
  double sample(G&) const {
    return 0.5;
  }
  template <class G>
  void fill(G&, std::span<sigma_time>) const {}
  double cdf(double x) const { return x; }
};
static_assert(!TimeSampler<sampler_returning_double>);  // a raw double has no convention
struct sampler_without_cdf {
  using convention = noise_at_one;
  template <class G>
  sigma_time sample(G&) const {
    return sigma_time(0.5);
  }
  template <class G>
  void fill(G&, std::span<sigma_time>) const {}
};
static_assert(!TimeSampler<sampler_without_cdf>);

// --- LossWeight ------------------------------------------------------------------------------------
static_assert(LossWeight<gaussian_bump_weight> && LossWeight<uniform_weight>);
static_assert(!LossWeight<double>);
struct weight_of_double {
  double operator()(double) const { return 1.0; }
};
static_assert(!LossWeight<weight_of_double>);  // a weight takes a sigma_time, not a bare double

// --- Schedule --------------------------------------------------------------------------------------
static_assert(Schedule<shifted_schedule> && Schedule<linear_schedule>);
struct data_at_one_grid {
  using convention = data_at_one;
  std::size_t steps() const { return 4; }
  double sigma(std::size_t k) const { return double(k) / 4; }
};
static_assert(!Schedule<data_at_one_grid>);  // integrate walks sigma: 1 -> 0 only

// --- OdeSolver, VelocityField ----------------------------------------------------------------------
static_assert(OdeSolver<euler> && OdeSolver<heun> && OdeSolver<midpoint> && OdeSolver<rk4>);
static_assert(euler::order == 1 && heun::order == 2 && midpoint::order == 2 && rk4::order == 4);
static_assert(rk4::buffers <= ode_workspace<eigen_backend<double>>::default_buffers);
static_assert(Stepper<detail::stepper_archetype>);
struct solver_without_order {
  static constexpr std::size_t buffers = 1;
  static constexpr int evaluations = 1;
  static constexpr const char* name = "x";
  template <class St>
  void step(St&) const {}
};
static_assert(solver_without_order::name[0] == 'x' && !OdeSolver<solver_without_order> && !OdeSolver<int>);

using EB = eigen_backend<double>;
static_assert(VelocityField<gaussian_mixture_field<EB>, EB>);
static_assert(VelocityField<gaussian_mixture_field<eigen_backend<AD>>, eigen_backend<AD>>);
static_assert(!VelocityField<gaussian_mixture_field<plain_backend<double>>, EB>);  // wrong backend's views
inline constexpr auto wrong_arity = [](EB::const_view, EB::view) {};
static_assert(!VelocityField<decltype(wrong_arity), EB>);
inline constexpr auto joint = [](EB::const_view, double, EB::const_view, double, EB::view, EB::view) {};
static_assert(JointVelocityField<decltype(joint), EB> && !VelocityField<decltype(joint), EB>);
static_assert(!std::is_copy_constructible_v<ode_workspace<EB>> && std::is_move_constructible_v<ode_workspace<EB>>);
}  // namespace
