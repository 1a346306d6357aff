// SPDX-License-Identifier: BSD-3-Clause
// Shared fixture of the teacher-forcing step tests: a tiny MoT, a batch of clips, and a generator
// that replaces a chosen range of 32-bit words of a pcg32 stream (so that one named draw of the
// documented draw order — e.g. the noisy branch's ε_v — changes and nothing else does).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "../nn/gradcheck.hpp"
#include "tiny_mot.hpp"
#include "wbwam/model/training_step.hpp"

namespace wbwam::test::tf {

using namespace wbwam::model;

/// The shared tiny MoT of the model tests (tests/support/tiny_mot.hpp): 4 action channels.
inline mot_config tiny_config() { return test::tiny_mot_config(); }

/// pcg32 `base`, except that words lo ≤ n < hi of its stream come from pcg32 `other` instead. Both
/// advance on every call, so every draw outside [lo, hi) is exactly base's.
struct spliced_generator {
  using result_type = std::uint32_t;
  pcg32 base, other;
  std::uint64_t lo = 0, hi = 0, n = 0;
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return 0xffffffffu; }
  result_type operator()() {
    const result_type w = base(), o = other();
    const bool in = n >= lo && n < hi;
    ++n;
    return in ? o : w;
  }
};

/// 32-bit words per draw (core/random.hpp): uniform01 = 2 words, standard_normal = 4.
inline constexpr std::uint64_t words_uniform = 2, words_normal = 4;

/// Where a teacher-forced sample's draws sit in the stream (the order of training_step.hpp), for a
/// sample starting at word 0 with the shifted-uniform sampler.
struct draw_layout {
  std::uint64_t eps_v, eps_a, eps_c, end;
  draw_layout(bool noised, index_t video_values, index_t action_values) {
    eps_v = words_uniform * (4 + (noised ? 1 : 0));  // σ_v, σ_a, access, noise flag[, σ_c]
    eps_a = eps_v + words_normal * static_cast<std::uint64_t>(video_values);
    eps_c = eps_a + words_normal * static_cast<std::uint64_t>(action_values);
    end = eps_c + (noised ? words_normal * static_cast<std::uint64_t>(video_values) : 0);
  }
};

template <class Scalar>
struct setup {
  using mat_s = matrix<Scalar>;
  nn::parameter_registry<Scalar> reg;
  mot_config cfg;
  mot<Scalar> net;
  video_grid grid;
  index_t ta;
  std::vector<mat_s> video, action, mask, text, proprio;
  std::vector<training_sample<Scalar>> samples;
  shifted_uniform_sampler sampler{5.0};
  gaussian_bump_weight weight{5.0};
  training_workspace<Scalar> ws;

  /// One clip per entry of has_video; clip 3 (if any) masks a dim and a time step.
  setup(const std::vector<bool>& has_video,
        std::uint64_t seed = 90,
        video_grid grid_ = {3, 2, 2},
        index_t ta_ = 3,
        mot_config cfg_ = tiny_config(),
        double jitter = 0.3)
      : cfg(cfg_), net(reg, cfg_), grid(grid_), ta(ta_) {
    pcg32 g(seed);
    net.init_default(g);
    for (auto& p : reg)
      p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), jitter).template cast<Scalar>();
    const std::size_t n = has_video.size();
    for (std::size_t b = 0; b < n; ++b) {
      video.push_back(test::random_matrix(g, grid.tokens(), cfg.latent_channels).template cast<Scalar>());
      action.push_back(test::random_matrix(g, ta, cfg.action_channels, 0.5).template cast<Scalar>());
      mask.push_back(mat_s::Ones(ta, cfg.action_channels));
      text.push_back(test::random_matrix(g, 2, cfg.text_dim).template cast<Scalar>());
      proprio.push_back(test::random_matrix(g, 1, cfg.proprio_dim).template cast<Scalar>());
    }
    if (n > 3) {
      mask[3].rightCols(1).setZero();
      mask[3].bottomRows(1).setZero();
    }
    for (std::size_t b = 0; b < n; ++b)  // a sample without video takes no latents (and no grid)
      samples.push_back(training_sample<Scalar>{
          has_video[b] ? nn::cref<Scalar>(video[b]) : nn::cref<Scalar>(video[b].topRows(0)),
          has_video[b] ? grid : video_grid{}, has_video[b], action[b],
          b == 3 ? nn::cref<Scalar>(mask[b]) : nn::cref<Scalar>(mask[b].topRows(0)), text[b], proprio[b]});
  }
  index_t sv() const { return grid.tokens(); }
  index_t f0() const { return grid.tokens_per_frame(); }

  template <class G>
  training_result step(G& g, const training_config& tc) {
    return mot_training_step(net, ws, std::span<const training_sample<Scalar>>(samples), sampler, sampler, weight, g,
                             tc);
  }
  /// zero_grad, one step from a fresh pcg32(seed).
  training_result step_seed(std::uint64_t seed, const training_config& tc) {
    reg.zero_grad();
    pcg32 g(seed);
    return step(g, tc);
  }
  std::vector<mat_s> grads() const {
    std::vector<mat_s> out;
    for (const auto& p : reg) out.push_back(p.grad);
    return out;
  }
};

inline training_config tf_on(double p_noise = 0.5, double p_all = 0.5) {
  training_config tc;
  tc.p_all_video = p_all;
  tc.teacher_forcing.enabled = true;
  tc.teacher_forcing.p_noise_cond = p_noise;
  return tc;
}

/// A seed whose first sample (with video) draws `access` and `noised` under `tc`.
template <class Scalar>
std::uint64_t seed_for(setup<Scalar>& s, action_video_access access, bool noised, const training_config& tc) {
  for (std::uint64_t seed = 1; seed < 1000; ++seed) {
    const auto r = s.step_seed(seed, tc);
    if (r.draws[0].access == access && r.draws[0].cond_noised == noised) return seed;
  }
  ADD_FAILURE() << "no seed found";
  return 0;
}

template <class M>
bool bit_equal(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

}  // namespace wbwam::test::tf
