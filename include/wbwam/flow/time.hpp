// SPDX-License-Identifier: BSD-3-Clause
// Flow time and its two conventions. WB-WAM, Fast-WAM, Wan2.2 and openpi put noise at time 1
// (sigma); GR00T and the kinetix RTC code put data at time 1 (t). The convention is part of the
// type, so a GR00T time cannot be passed where a sigma is expected; `to_sigma` / `to_data_time`
// are the only ways across (sigma = 1 - t).
#pragma once

#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <span>

#include "wbwam/config.hpp"

namespace wbwam {

/// Convention tag: time 1 is pure noise, y_sigma = (1 - sigma) y0 + sigma eps (WB-WAM, Fast-WAM,
/// openpi, LeRobot; flow-matching.md table "Time-direction conventions").
struct noise_at_one {
  static constexpr const char* name = "noise_at_one";
};
/// Convention tag: time 1 is data, x_t = (1 - t) eps + t a (GR00T N1/N1.5/N1.6, kinetix RTC).
struct data_at_one {
  static constexpr const char* name = "data_at_one";
};

template <class C>
concept TimeConvention = std::same_as<C, noise_at_one> || std::same_as<C, data_at_one>;

/// A flow time in [0, 1] in convention `Convention`. Constructing one from a value that is NaN,
/// infinite or outside [0, 1] throws wbwam::error, so every flow_time that exists is valid.
template <TimeConvention Convention>
class flow_time {
 public:
  using convention = Convention;
  constexpr flow_time() = default;
  explicit constexpr flow_time(double v) : value_(v) {
    WBWAM_CHECK(v >= 0.0 && v <= 1.0, "flow time (", Convention::name, "): expected a value in [0, 1], got ", v);
  }
  constexpr double value() const { return value_; }
  friend constexpr auto operator<=>(const flow_time&, const flow_time&) = default;

 private:
  double value_ = 0.0;
};

/// sigma: noise level, 1 = noise (the WB-WAM time).
using sigma_time = flow_time<noise_at_one>;
/// t: GR00T/kinetix time, 1 = data.
using data_time = flow_time<data_at_one>;

/// sigma = 1 - t.
constexpr sigma_time to_sigma(data_time t) { return sigma_time(1.0 - t.value()); }
constexpr sigma_time to_sigma(sigma_time s) { return s; }
/// t = 1 - sigma.
constexpr data_time to_data_time(sigma_time s) { return data_time(1.0 - s.value()); }
constexpr data_time to_data_time(data_time t) { return t; }

/// Convert between conventions by tag: `convert<noise_at_one>(t)`.
template <TimeConvention To, TimeConvention From>
constexpr flow_time<To> convert(flow_time<From> x) {
  if constexpr (std::same_as<To, From>)
    return x;
  else
    return flow_time<To>(1.0 - x.value());
}

/// Batch conversion; `out` must have the size of `in`.
template <TimeConvention To, TimeConvention From>
void convert(std::span<const flow_time<From>> in, std::span<flow_time<To>> out) {
  WBWAM_CHECK_SIZE(out.size(), in.size(), "convert: output times");
  for (std::size_t i = 0; i < in.size(); ++i) out[i] = convert<To>(in[i]);
}

/// Number of training timesteps the network's time embedding is scaled to (b.1).
inline constexpr double num_train_timesteps = 1000.0;

/// Model timestep fed to the network: 1000 * sigma (b.1, `timestep = 1000 sigma`). The one
/// definition: nn's time embedding, the training step and the inference engine all call it.
constexpr double model_timestep(double sigma) { return num_train_timesteps * sigma; }
constexpr double model_timestep(sigma_time s) { return model_timestep(s.value()); }

/// x rounded to the nearest bfloat16 (8 exponent bits, 8 significant bits), ties to even — what
/// torch's `tensor.to(torch.bfloat16)` does to a float32 tensor: x is first rounded to float32 (the
/// reference computes 1000·σ in float32), then the low 16 bits of the float32 are rounded away.
/// NaN stays NaN; a value beyond the largest bfloat16 gives ±inf, as in torch. Exact bfloat16 values
/// (e.g. 0, 123, 300, 1000) come back unchanged; 777.7 gives 776, 257 gives 256 and 259 gives 260 (ties).
inline double round_to_bfloat16(double x) {
  const float f = static_cast<float>(x);
  if (std::isnan(f)) return static_cast<double>(f);
  std::uint32_t u = std::bit_cast<std::uint32_t>(f);
  u += 0x7fffu + ((u >> 16) & 1u);  // round to nearest, ties to the even bfloat16
  u &= 0xffff0000u;
  return static_cast<double>(std::bit_cast<float>(u));
}

/// The precision of the model timestep fed to the time embedding.
enum class timestep_precision {
  exact,     ///< t = 1000·σ in double (the default)
  bfloat16,  ///< t rounded to bfloat16 (flow-matching.md §b.10 "Time in bf16": the reference casts 1000σ to bf16)
};

/// The model timestep 1000·σ at `precision` (round_to_bfloat16 for timestep_precision::bfloat16).
inline double model_timestep(double sigma, timestep_precision precision) {
  const double t = model_timestep(sigma);
  return precision == timestep_precision::bfloat16 ? round_to_bfloat16(t) : t;
}

namespace detail {
/// phi_s(u) written as s u / (s u + (1 - u)): the same value, but the rounded denominator is never
/// below the rounded numerator, so the result never leaves [0, 1] by rounding.
constexpr double shift_map_unchecked(double u, double shift) {
  const double su = shift * u;
  return su / (su + (1.0 - u));
}
}  // namespace detail

/// The shift map phi_s(u) = s u / (1 + (s - 1) u) (b.1, Fast-WAM `scheduler_continuous.py`).
/// Maps [0, 1] onto [0, 1] monotonically; s > 1 pushes mass towards 1 (noise).
inline double shift_map(double u, double shift) {
  WBWAM_CHECK(std::isfinite(shift) && shift > 0.0, "shift map: expected a finite shift > 0, got ", shift);
  WBWAM_CHECK(u >= 0.0 && u <= 1.0, "shift map: expected u in [0, 1], got ", u);
  return detail::shift_map_unchecked(u, shift);
}

/// The inverse, u = sigma / (s - (s - 1) sigma).
inline double inverse_shift_map(double sigma, double shift) {
  WBWAM_CHECK(std::isfinite(shift) && shift > 0.0, "inverse shift map: expected a finite shift > 0, got ", shift);
  WBWAM_CHECK(sigma >= 0.0 && sigma <= 1.0, "inverse shift map: expected sigma in [0, 1], got ", sigma);
  return sigma / (shift - (shift - 1.0) * sigma);
}

}  // namespace wbwam
