// SPDX-License-Identifier: BSD-3-Clause
// `wbwam schedule`, `wbwam weight`, `wbwam sample-times`: the flow-matching constants as JSON.
#include <algorithm>
#include <cstdio>
#include <limits>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "command.hpp"
#include "wbwam/config.hpp"
#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/schedule.hpp"
#include "wbwam/flow/time_sampler.hpp"

namespace wbwam::cli {
namespace {

/// Shortest text that reads back to the same double (17 significant digits).
std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void write_array(std::ostream& out, const std::vector<double>& values) {
  out << '[';
  for (std::size_t i = 0; i < values.size(); ++i) out << (i ? ", " : "") << number(values[i]);
  out << ']';
}

std::size_t positive_count(const arguments& args, const std::string& key, long fallback, long limit) {
  const long n = args.get_long(key, fallback);
  WBWAM_CHECK(n > 0 && n <= limit, "--", key, ": expected an integer in [1, ", limit, "], got ", n);
  return static_cast<std::size_t>(n);
}

int schedule_command(const arguments& args, std::ostream& out) {
  args.allow_only({"steps", "shift", "sigma-shift", "grid"});
  const std::size_t steps = positive_count(args, "steps", 20, 100000);
  const std::string grid = args.get_or("grid", "shifted");
  std::vector<double> sigmas;
  double shift = 1.0;
  if (grid == "shifted") {
    std::optional<double> sigma_shift;
    if (args.has("sigma-shift")) sigma_shift = args.get_double("sigma-shift", 0.0);
    const shifted_schedule s(steps, args.get_double("shift", 5.0), sigma_shift);
    sigmas = s.sigmas();
    shift = s.shift();
  } else if (grid == "linear") {
    WBWAM_CHECK(!args.has("shift") && !args.has("sigma-shift"),
                "--grid linear: expected no --shift / --sigma-shift (the linear grid has none)");
    const linear_schedule s(steps);
    for (std::size_t k = 0; k <= steps; ++k) sigmas.push_back(s.sigma(k));
  } else {
    detail::raise(detail::concat("--grid: expected 'shifted' or 'linear', got '", grid, "'"));
  }
  std::vector<double> timesteps;
  for (std::size_t k = 0; k < steps; ++k) timesteps.push_back(num_train_timesteps * sigmas[k]);
  out << "{\"grid\": \"" << grid << "\", \"steps\": " << steps << ", \"shift\": " << number(shift)
      << ",\n \"sigmas\": ";
  write_array(out, sigmas);
  out << ",\n \"timesteps\": ";
  write_array(out, timesteps);
  out << "}\n";
  return 0;
}

int weight_command(const arguments& args, std::ostream& out) {
  args.allow_only({"sigma", "shift", "weight"});
  const std::vector<double> sigma = args.get_doubles("sigma");
  const std::string kind = args.get_or("weight", "gaussian-bump");
  std::vector<double> w;
  if (kind == "gaussian-bump") {
    const gaussian_bump_weight bump(args.get_double("shift", 5.0));
    for (double s : sigma) w.push_back(bump(sigma_time(s)));
    out << "{\"weight\": \"gaussian-bump\", \"shift\": " << number(bump.shift())
        << ", \"y_min\": " << number(bump.y_min()) << ", \"normalizer\": " << number(bump.normalizer());
  } else if (kind == "uniform") {
    WBWAM_CHECK(!args.has("shift"), "--weight uniform: expected no --shift (the uniform weight has none)");
    for (double s : sigma) w.push_back(uniform_weight{}(sigma_time(s)));
    out << "{\"weight\": \"uniform\"";
  } else {
    detail::raise(detail::concat("--weight: expected 'gaussian-bump' or 'uniform', got '", kind, "'"));
  }
  out << ",\n \"sigma\": ";
  write_array(out, sigma);
  out << ",\n \"w\": ";
  write_array(out, w);
  out << "}\n";
  return 0;
}

template <class Sampler>
void write_times(
    const Sampler& sampler, const std::string& name, std::size_t n, std::uint64_t seed, std::ostream& out) {
  using time_type = flow_time<typename Sampler::convention>;
  std::vector<time_type> times(n);
  pcg32 g(seed);
  sampler.fill(g, std::span<time_type>(times));
  std::vector<double> values(n);
  std::transform(times.begin(), times.end(), values.begin(), [](time_type t) { return t.value(); });
  double sum = 0.0;
  for (double v : values) sum += v;
  out << "{\"sampler\": \"" << name << "\", \"convention\": \"" << Sampler::convention::name << "\", \"n\": " << n
      << ", \"seed\": " << seed << ", \"mean\": " << number(sum / static_cast<double>(n))
      << ", \"min\": " << number(*std::min_element(values.begin(), values.end()))
      << ", \"max\": " << number(*std::max_element(values.begin(), values.end())) << ",\n \"times\": ";
  write_array(out, values);
  out << "}\n";
}

int sample_times_command(const arguments& args, std::ostream& out) {
  const std::string name = args.get("sampler");
  const std::size_t n = positive_count(args, "n", 10000, 10000000);
  const long seed = args.get_long("seed", 1);
  WBWAM_CHECK(seed >= 0, "--seed: expected a non-negative integer, got ", seed);
  const auto useed = static_cast<std::uint64_t>(seed);
  if (name == "shifted") {
    args.allow_only({"sampler", "n", "seed", "shift"});
    write_times(shifted_uniform_sampler(args.get_double("shift", 5.0)), name, n, useed, out);
  } else if (name == "uniform") {
    args.allow_only({"sampler", "n", "seed"});
    write_times(uniform_sampler{}, name, n, useed, out);
  } else if (name == "logit-normal") {
    args.allow_only({"sampler", "n", "seed", "m", "s"});
    write_times(logit_normal_sampler(args.get_double("m", 0.0), args.get_double("s", 1.0)), name, n, useed, out);
  } else if (name == "beta-openpi") {
    args.allow_only({"sampler", "n", "seed"});
    write_times(openpi_beta_sampler(), name, n, useed, out);
  } else if (name == "beta-gr00t") {
    args.allow_only({"sampler", "n", "seed"});
    write_times(gr00t_n16_beta_sampler(), name, n, useed, out);
  } else {
    detail::raise(detail::concat(
        "--sampler: expected one of shifted, uniform, logit-normal, beta-openpi, beta-gr00t, got '", name, "'"));
  }
  return 0;
}

const register_command schedule_registration{command{
    "schedule", "schedule [--steps 20] [--shift 5] [--sigma-shift S] [--grid shifted|linear]", schedule_command}};
const register_command weight_registration{
    command{"weight", "weight --sigma 0.1,0.5 [--shift 5] [--weight gaussian-bump|uniform]", weight_command}};
const register_command sample_times_registration{
    command{"sample-times",
            "sample-times --sampler shifted|uniform|logit-normal|beta-openpi|beta-gr00t [--shift 5] [--m 0 --s 1] "
            "[--n 10000] [--seed 1]",
            sample_times_command}};

}  // namespace
}  // namespace wbwam::cli
