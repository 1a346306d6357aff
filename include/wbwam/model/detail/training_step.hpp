// SPDX-License-Identifier: BSD-3-Clause
// Implementation of model/training_step.hpp.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <thread>
#include <type_traits>
#include <utility>

#include "wbwam/config.hpp"
#include "wbwam/model/training_step.hpp"

namespace wbwam::model {

template <class Scalar>
const matrix<Scalar>& training_workspace<Scalar>::text_gradient(std::size_t b) const {
  WBWAM_CHECK(b < draws.size() && b < samples.size(), "training_workspace::text_gradient: expected a sample index < ",
              draws.size(), ", got ", b);
  return samples[b].d_text;
}

// --- the FK term -------------------------------------------------------------------------------------

template <KinematicModel Model, class Scalar>
training_fk_term<Model, Scalar>::training_fk_term(fk_loss_model<Model> loss, double lambda)
    : loss_(std::move(loss)), lambda_(0.0) {
  set_lambda(lambda);
}

template <KinematicModel Model, class Scalar>
void training_fk_term<Model, Scalar>::set_lambda(double lambda) {
  WBWAM_CHECK(std::isfinite(lambda) && lambda >= 0, "training_fk_term: expected a finite lambda_fk >= 0, got ", lambda);
  lambda_ = lambda;
}

template <KinematicModel Model, class Scalar>
void training_fk_term<Model, Scalar>::set_targets(std::span<const cref<Scalar>> targets) {
  if (targets_.size() < targets.size()) targets_.resize(targets.size());
  for (std::size_t b = 0; b < targets.size(); ++b) {
    const auto& t = targets[b];
    nn::check_cols(t, index_t(g1::body_dof), "training_fk_term::set_targets target");
    WBWAM_CHECK(t.allFinite(), "training_fk_term::set_targets: target ", b, " holds NaN or inf");
    nn::ensure_shape(targets_[b], t.rows(), t.cols());
    targets_[b] = t;
  }
  pending_ = targets.size();
}

template <KinematicModel Model, class Scalar>
void training_fk_term<Model, Scalar>::set_joint_offsets(std::span<const cref<Scalar>> offsets) {
  if (offsets_.size() < offsets.size()) offsets_.resize(offsets.size());
  for (std::size_t b = 0; b < offsets.size(); ++b) {
    const auto& o = offsets[b];
    nn::check_shape(o, 1, index_t(g1::body_dof), "training_fk_term::set_joint_offsets offset");
    WBWAM_CHECK(o.allFinite(), "training_fk_term::set_joint_offsets: offset ", b, " holds NaN or inf");
    nn::ensure_shape(offsets_[b], 1, o.cols());
    offsets_[b] = o;
  }
  pending_offsets_ = offsets.size();
}

template <KinematicModel Model, class Scalar>
double training_fk_term<Model, Scalar>::sample_term(std::size_t b,
                                                    cref<Scalar> mask,
                                                    cref<Scalar> va,
                                                    cref<Scalar> ya,
                                                    double sigma,
                                                    double w_sigma,
                                                    mref<Scalar> da,
                                                    double scale) {
  using F = fk_scalar;
  WBWAM_CHECK(b < pending_, "training_fk_term: no target ", b, " (set_targets gave ", pending_, ")");
  const index_t t = va.rows(), d = va.cols(), j = index_t(g1::body_dof);
  const matrix<Scalar>& target = targets_[b];
  nn::check_shape(target, t, j, "mot_training_step fk target");
  nn::check_shape(ya, t, d, "training_fk_term y_sigma");
  nn::check_shape(da, t, d, "training_fk_term d_action");
  if (mask.size() != 0) nn::check_shape(mask, t, d, "training_fk_term mask");
  if (!data_ || data_->max_horizon < t) data_.emplace(loss_, 1, t);  // warm-up (or a longer chunk)
  const auto n = static_cast<std::size_t>(t * d);
  v_hat_.resize(n);
  y_sigma_.resize(n);
  grad_.resize(n);
  dim_pad_.resize(n);
  step_pad_.assign(static_cast<std::size_t>(t), 0);
  target_.resize(static_cast<std::size_t>(t * j));
  for (index_t r = 0; r < t; ++r) {
    for (index_t c = 0; c < d; ++c) {
      const auto i = static_cast<std::size_t>(r * d + c);
      v_hat_[i] = static_cast<F>(va(r, c));
      y_sigma_[i] = static_cast<F>(ya(r, c));
      dim_pad_[i] = (mask.size() != 0 && mask(r, c) == Scalar(0)) ? 1 : 0;
    }
    for (index_t k = 0; k < j; ++k) target_[static_cast<std::size_t>(r * j + k)] = static_cast<F>(target(r, k));
  }
  const F sig = static_cast<F>(sigma), w = static_cast<F>(w_sigma);
  fk_loss_batch<F> fb;
  fb.batch = 1;
  fb.horizon = t;
  fb.dim = d;
  fb.v_hat = v_hat_.data();
  fb.y_sigma = y_sigma_.data();
  fb.sigma = &sig;
  fb.target = target_.data();
  fb.action_dim_is_pad = dim_pad_.data();
  fb.action_is_pad = step_pad_.data();
  fb.timestep_weight = &w;
  if (pending_offsets_ > 0) {  // relative actions: the chunk-start state added to the joint zero
    WBWAM_CHECK(pending_offsets_ == pending_, "training_fk_term: ", pending_offsets_, " joint offsets for ", pending_,
                " targets");
    joint_zero_.resize(static_cast<std::size_t>(j));
    for (index_t k = 0; k < j; ++k)
      joint_zero_[static_cast<std::size_t>(k)] =
          static_cast<F>(loss_.parameters().joint_zero[static_cast<std::size_t>(k)] +
                         static_cast<double>(offsets_[b](0, k)));
    fb.joint_zero = joint_zero_.data();
  }
  const auto r = fk_loss_value_and_gradient(loss_, *data_, fb, grad_.data());
  const double k = lambda_ * scale;
  for (index_t r0 = 0; r0 < t; ++r0)
    for (index_t c = 0; c < d; ++c)
      da(r0, c) += static_cast<Scalar>(k * static_cast<double>(grad_[static_cast<std::size_t>(r0 * d + c)]));
  return static_cast<double>(r.loss);
}

namespace detail {

/// No FK term.
struct no_fk_term {};

template <class T>
inline constexpr bool is_fk_term = !std::is_same_v<T, no_fk_term>;

/// [1, rows, cols] backend views of row-major matrix rows (samples of the batch buffers, one sample's video).
template <class Scalar>
typename training_backend<Scalar>::view rows_view(matrix<Scalar>& m, index_t first, index_t rows) {
  return training_backend<Scalar>::map(m.data() + first * m.cols(), shape3{1, rows, m.cols()});
}
template <class Scalar>
typename training_backend<Scalar>::view whole_view(matrix<Scalar>& m) {
  return rows_view(m, 0, m.rows());
}
/// The [B, T, A] view of a batch buffer [B·T, A].
template <class Scalar>
typename training_backend<Scalar>::view batch_view(matrix<Scalar>& m, index_t batch) {
  return training_backend<Scalar>::map(m.data(), shape3{batch, m.rows() / batch, m.cols()});
}

/// y = path(x0, eps, σ), u = the path's target, for one sample (σ in the path's convention).
template <class Path, class View>
void path_point_and_target(const Path& path, sigma_time sigma, View x0, View eps, View y, View u) {
  using C = typename Path::convention;
  const std::array<flow_time<C>, 1> t{convert<C>(sigma)};
  path.interpolate(x0, eps, t, y);
  path.target(x0, eps, t, u);
}


/// The step's thread count: training_config::threads (0: all cores), at most one per sample.
inline unsigned step_thread_count(unsigned requested, std::size_t batch) {
  unsigned n = requested != 0 ? requested : std::max(1u, std::thread::hardware_concurrency());
  if (static_cast<std::size_t>(n) > batch) n = static_cast<unsigned>(batch);
  return std::max(1u, n);
}

/// Makes (warm-up) the pool and the network copies a step of `nt` threads needs, for `net`.
template <class Scalar>
unsigned prepare_step_threads(const mot<Scalar>& net,
                              typename training_workspace<Scalar>::thread_state& th,
                              unsigned requested,
                              std::size_t batch) {
  const unsigned nt = step_thread_count(requested, batch);
  if (nt == 1) return 1;
  if (th.of != &net) {
    th.replicas.clear();
    th.source.clear();
    for (auto* p : net.video_parameters()) th.source.push_back(p);
    for (auto* p : net.action_parameters()) th.source.push_back(p);
    th.of = &net;
  }
  while (th.replicas.size() + 1 < nt) {
    auto r = std::make_unique<typename training_workspace<Scalar>::thread_replica>();
    r->net.emplace(r->reg, net.config());
    for (auto* p : r->net->video_parameters()) r->params.push_back(p);
    for (auto* p : r->net->action_parameters()) r->params.push_back(p);
    WBWAM_CHECK(r->params.size() == th.source.size(), "mot_training_step: the network copy has ", r->params.size(),
                " parameters, the network ", th.source.size());
    th.replicas.push_back(std::move(r));
  }
  if (!th.pool || th.pool->participants() < nt) {
    th.pool.reset();
    th.pool = std::make_unique<fork_join_pool>(nt);
  }
  return nt;
}

/// Thread k's copy gets the network's current weights (same shapes: no allocation).
template <class Scalar>
void copy_weights(typename training_workspace<Scalar>::thread_state& th, unsigned k) {
  auto& dst = th.replicas[k - 1]->params;
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i]->value = th.source[i]->value;
}

template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          class Path,
          class Mask,
          class Fk>
training_result mot_training_step_impl(const mot<Scalar>& net,
                                       training_workspace<Scalar>& ws,
                                       std::span<const training_sample<Scalar>> batch,
                                       const SV& video_sampler,
                                       const SA& action_sampler,
                                       const W& weight,
                                       G& g,
                                       const training_config& cfg,
                                       const Path& path,
                                       const Mask& mask,
                                       Fk& fk) {
  using B = training_backend<Scalar>;
  WBWAM_CHECK(!batch.empty(), "mot_training_step: expected a non-empty batch");
  const auto& tfc = cfg.teacher_forcing;
  WBWAM_CHECK(tfc.p_noise_cond >= 0 && tfc.p_noise_cond <= 1,
              "mot_training_step: expected teacher_forcing.p_noise_cond in [0, 1], got ", tfc.p_noise_cond);
  WBWAM_CHECK(cfg.p_all_video >= 0 && cfg.p_all_video <= 1, "mot_training_step: expected p_all_video in [0, 1], got ",
              cfg.p_all_video);
  if constexpr (is_fk_term<Fk>)
    WBWAM_CHECK(fk.pending_targets() == batch.size(), "mot_training_step: expected ", batch.size(),
                " FK targets (one per sample, fk.set_targets before every step), got ", fk.pending_targets());
  const auto& c = net.config();
  const index_t nb = static_cast<index_t>(batch.size()), ta = batch[0].action.rows(), na_ch = c.action_channels;
  const double inv_b = 1.0 / static_cast<double>(batch.size());
  if (ws.samples.size() < batch.size()) ws.samples.resize(batch.size());
  ws.draws.resize(batch.size());
  ws.w_action.resize(batch.size());
  for (auto* m : {&ws.a0, &ws.ea, &ws.ya, &ws.ua, &ws.va, &ws.da, &ws.am}) nn::ensure_shape(*m, nb * ta, na_ch);
  nn::ensure_shape(ws.no_video, 0, c.latent_channels);
  training_result out;

  // 1. Per sample, on this thread in sample order: validate, draw (the documented order: σ's, the
  // video access / conditioning branch, then ε_v, ε_a, ε_c). With the library's pcg32 the noise is
  // not drawn here: each noise block's generator state is recorded and the generator advanced past
  // it (pcg32::discard, 4 words per normal), and step 1b draws the same numbers from the recorded
  // states, in parallel. So the draws, and the generator after the step, are those of drawing inline.
  constexpr bool defer_noise = std::is_same_v<G, pcg32>;
  if constexpr (defer_noise) ws.noise_streams.resize(3 * batch.size());
  for (index_t b = 0; b < nb; ++b) {
    const auto& s = batch[static_cast<std::size_t>(b)];
    auto& sb = ws.samples[static_cast<std::size_t>(b)];
    auto& rec = ws.draws[static_cast<std::size_t>(b)];
    nn::check_shape(s.action, ta, na_ch, "mot_training_step action (every chunk of a batch has the T of sample 0)");
    if (s.action_mask.size() != 0) nn::check_shape(s.action_mask, ta, na_ch, "mot_training_step action_mask");
    const index_t sv = s.has_video ? s.grid.tokens() : 0;
    if (s.has_video) {
      WBWAM_CHECK(s.grid.frames >= 2 && s.grid.height >= 1 && s.grid.width >= 1,
                  "mot_training_step: expected a grid of >= 2 latent frames (frame 0 conditions) of at least 1x1 "
                  "tokens, got ",
                  s.grid.frames, "x", s.grid.height, "x", s.grid.width, " (sample ", b, ")");
      nn::check_shape(s.video, sv, c.latent_channels, "mot_training_step video");
    } else {
      WBWAM_CHECK(s.video.rows() == 0, "mot_training_step: sample ", b, " has has_video = false but carries ",
                  s.video.rows(),
                  " latent rows (a sample without video takes an empty video: the MoT runs without video tokens)");
    }
    const auto sig = sample_video_action(video_sampler, action_sampler, g);
    // Teacher forcing (flow-matching.md §b.3) only for samples with video: the others get neither
    // branch (and no video tokens at all).
    const bool tf = tfc.enabled && s.has_video;
    rec = sample_draws{sig.video.value(), sig.action.value(), action_video_access::none, tf, false, 0.0};
    if (tf) {
      const auto choice = sample_teacher_forcing_choice(g, true, cfg.p_all_video, tfc.p_noise_cond, video_sampler);
      rec.access = choice.access;
      rec.cond_noised = choice.noised;
      rec.sigma_cond = choice.sigma_cond;
      make_teacher_forcing_mask(sb.mask_tf, s.grid, ta, choice.access);
    } else if (s.has_video) {
      rec.access = sample_action_video_access(g, true, cfg.p_all_video);
      make_joint_mask(sb.mask, s.grid, ta, rec.access);
    } else {
      make_joint_mask(sb.mask_action, video_grid{}, ta, action_video_access::none);
    }
    // Noise: ε_v (with video), ε_a, ε_c (teacher-forced and noised), each row-major.
    if (s.has_video)
      for (auto* m : {&sb.x0, &sb.ev, &sb.yv, &sb.uv, &sb.vv, &sb.dv}) nn::ensure_shape(*m, sv, c.latent_channels);
    if (tf) nn::ensure_shape(sb.eps_cond, sv, c.latent_channels);  // sized either way: no allocation later
    auto noise = [&](Scalar* out, index_t n, std::size_t slot) {
      if constexpr (defer_noise) {
        ws.noise_streams[3 * static_cast<std::size_t>(b) + slot] = g;
        g.discard(4 * static_cast<std::uint64_t>(n));  // standard_normal: two uniforms of two words each
      } else {
        for (index_t i = 0; i < n; ++i) out[i] = static_cast<Scalar>(standard_normal(g));
      }
    };
    if (s.has_video) noise(sb.ev.data(), sb.ev.size(), 0);
    noise(ws.ea.data() + b * ta * na_ch, ta * na_ch, 1);
    if (tf && rec.cond_noised) noise(sb.eps_cond.data(), sb.eps_cond.size(), 2);
  }

  // The threads and their blocks of samples (steps 1b, 3 and 5b): per thread its contiguous block, on
  // its own network copy in steps 3 and 5b (k = 0: `net` itself).
  const unsigned nt = prepare_step_threads(net, ws.threads, cfg.threads, batch.size());
  // The split: contiguous blocks of about equal estimated cost (the token-wise products of each
  // expert: tokens · D · (D + FFN)), a function of the draws alone, so deterministic for a seed.
  auto& first = ws.threads.first;
  first.resize(nt + 1);  // the same size every step: no allocation after warm-up
  {
    auto cost = [&](index_t b) {
      const auto& s = batch[static_cast<std::size_t>(b)];
      const double sv = s.has_video ? static_cast<double>(s.grid.tokens()) : 0.0;
      const double nv = ws.draws[static_cast<std::size_t>(b)].teacher_forced ? 2 * sv : sv;
      return nv * static_cast<double>(c.video_dim * (c.video_dim + c.video_ffn)) +
             static_cast<double>(ta) * static_cast<double>(c.action_dim * (c.action_dim + c.action_ffn));
    };
    double total = 0;
    for (index_t b = 0; b < nb; ++b) total += cost(b);
    first[0] = 0;
    double acc = 0;
    index_t b = 0;
    for (unsigned k = 1; k < nt; ++k) {  // first[k]: the first sample past k/n of the total cost
      while (b < nb && acc + 0.5 * cost(b) < total * static_cast<double>(k) / static_cast<double>(nt)) acc += cost(b++);
      first[k] = b;
    }
    first[nt] = nb;
  }
  auto first_of = [&](unsigned k) { return first[k]; };

  // 1b. Per sample (thread k its block): the deferred noise, then the noisy inputs and targets.
  auto build_sample = [&](index_t b) {
    const auto& s = batch[static_cast<std::size_t>(b)];
    auto& sb = ws.samples[static_cast<std::size_t>(b)];
    const auto& rec = ws.draws[static_cast<std::size_t>(b)];
    const index_t sv = s.has_video ? s.grid.tokens() : 0, f0 = s.has_video ? s.grid.tokens_per_frame() : 0;
    if constexpr (defer_noise) {
      auto fill = [&](Scalar* out, index_t n, std::size_t slot) {
        pcg32 gs = ws.noise_streams[3 * static_cast<std::size_t>(b) + slot];
        for (index_t i = 0; i < n; ++i) out[i] = static_cast<Scalar>(standard_normal(gs));
      };
      if (s.has_video) fill(sb.ev.data(), sb.ev.size(), 0);
      fill(ws.ea.data() + b * ta * na_ch, ta * na_ch, 1);
      if (rec.teacher_forced && rec.cond_noised) fill(sb.eps_cond.data(), sb.eps_cond.size(), 2);
    }
    // The video: y_v = path(x₀, ε_v, σ_v) with frame 0 the clean latent (t = 0), u_v the path's target.
    if (s.has_video) {
      sb.x0 = s.video;
      path_point_and_target(path, sigma_time(rec.sigma_video), whole_view(sb.x0), whole_view(sb.ev), whole_view(sb.yv),
                            whole_view(sb.uv));
      sb.yv.topRows(f0) = sb.x0.topRows(f0);
    }
    if (rec.teacher_forced) {
      // The conditioning branch of the same clip: clean, or path(x₀, ε_c, σ_c); frame 0 always clean.
      nn::ensure_shape(sb.cond, sv, c.latent_channels);
      if (rec.cond_noised) {
        using C = typename Path::convention;
        const std::array<flow_time<C>, 1> t{convert<C>(sigma_time(rec.sigma_cond))};
        path.interpolate(whole_view(sb.x0), whole_view(sb.eps_cond), t, whole_view(sb.cond));
        sb.cond.topRows(f0) = sb.x0.topRows(f0);
      } else {
        sb.cond = sb.x0;
      }
    }
    // The action chunk: a₀, its mask, y_a = path(a₀, ε_a, σ_a) and u_a.
    ws.a0.middleRows(b * ta, ta) = s.action;
    if (s.action_mask.size() != 0)
      ws.am.middleRows(b * ta, ta) = s.action_mask;
    else
      ws.am.middleRows(b * ta, ta).setOnes();
    path_point_and_target(path, sigma_time(rec.sigma_action), rows_view(ws.a0, b * ta, ta), rows_view(ws.ea, b * ta, ta),
                          rows_view(ws.ya, b * ta, ta), rows_view(ws.ua, b * ta, ta));
  };
  if (nt == 1) {
    for (index_t b = 0; b < nb; ++b) build_sample(b);
  } else {
    auto work = [&](unsigned k) {
      for (index_t b = first_of(k); b < first_of(k + 1); ++b) build_sample(b);
    };
    ws.threads.pool->run(nt, work);
  }

  // 2. The mask strategy's input treatment over the batch (reference: a₀, y_a, u_a zero-filled where masked).
  mask.template prepare<B>(batch_view(ws.a0, nb), batch_view(ws.ya, nb), batch_view(ws.ua, nb), batch_view(ws.am, nb));

  // 3. Forward passes (thread k its block), the copies' weights refreshed first.
  auto net_of = [&](unsigned k) -> const mot<Scalar>& { return k == 0 ? net : *ws.threads.replicas[k - 1]->net; };
  auto forward_sample = [&](const mot<Scalar>& m, index_t b) {
    const auto& s = batch[static_cast<std::size_t>(b)];
    auto& sb = ws.samples[static_cast<std::size_t>(b)];
    const auto& rec = ws.draws[static_cast<std::size_t>(b)];
    const double t_v = model_timestep(rec.sigma_video, cfg.timesteps),
                 t_a = model_timestep(rec.sigma_action, cfg.timesteps);
    auto ya = ws.ya.middleRows(b * ta, ta);
    auto va = ws.va.middleRows(b * ta, ta);
    if (rec.teacher_forced) {
      const index_t sv = s.grid.tokens();
      const mot_inputs<Scalar> in{sb.yv, s.grid, t_v, ya, t_a, s.text, s.proprio, &sb.mask_tf};
      nn::ensure_shape(sb.vv_tf, 2 * sv, c.latent_channels);
      m.forward_teacher_forced(sb.net_tf, in, sb.cond, model_timestep(rec.sigma_cond, cfg.timesteps), sb.vv_tf, va);
    } else if (s.has_video) {
      const mot_inputs<Scalar> in{sb.yv, s.grid, t_v, ya, t_a, s.text, s.proprio, &sb.mask};
      m.forward(sb.net, in, sb.vv, va);
    } else {
      const mot_inputs<Scalar> in{ws.no_video, video_grid{}, t_v, ya, t_a, s.text, s.proprio, &sb.mask_action};
      m.forward(sb.net_action, in, ws.no_video, va);
    }
  };
  // training_config::batch_tokens: a block without video runs as one batch (mot::forward_batch).
  if (ws.blocks.size() < nt) ws.blocks.resize(nt);
  for (unsigned k = 0; k < nt; ++k) {
    auto& blk = ws.blocks[k];
    blk.batched = cfg.batch_tokens && first_of(k + 1) > first_of(k);
    for (index_t b = first_of(k); blk.batched && b < first_of(k + 1); ++b)
      blk.batched = !batch[static_cast<std::size_t>(b)].has_video;
    blk.inputs.clear();  // capacity kept: no allocation after warm-up
    if (!blk.batched) continue;
    for (index_t b = first_of(k); b < first_of(k + 1); ++b) {
      const auto& s = batch[static_cast<std::size_t>(b)];
      const auto& rec = ws.draws[static_cast<std::size_t>(b)];
      blk.inputs.push_back(mot_inputs<Scalar>{ws.no_video, video_grid{}, model_timestep(rec.sigma_video, cfg.timesteps),
                                              ws.ya.middleRows(b * ta, ta), model_timestep(rec.sigma_action, cfg.timesteps),
                                              s.text, s.proprio, &ws.samples[static_cast<std::size_t>(b)].mask_action});
    }
  }
  auto block_rows = [&](matrix<Scalar>& m, unsigned k) { return m.middleRows(first_of(k) * ta, (first_of(k + 1) - first_of(k)) * ta); };
  {
    auto work = [&](unsigned k) {
      if (k > 0) copy_weights<Scalar>(ws.threads, k);
      auto& blk = ws.blocks[k];
      if (blk.batched) {
        net_of(k).forward_batch(blk.net, std::span<const mot_inputs<Scalar>>(blk.inputs), block_rows(ws.va, k));
        return;
      }
      for (index_t b = first_of(k); b < first_of(k + 1); ++b) forward_sample(net_of(k), b);
    };
    if (nt == 1)
      work(0);
    else
      ws.threads.pool->run(nt, work);
  }

  // 4. The action loss and ∂L/∂v̂_a (ws.da), λ_a included.
  for (index_t b = 0; b < nb; ++b)
    ws.w_action[static_cast<std::size_t>(b)] =
        static_cast<Scalar>(weight(sigma_time(ws.draws[static_cast<std::size_t>(b)].sigma_action)));
  if constexpr (std::is_same_v<Mask, reference_masking>) {
    // reference_masking::loss, evaluated per sample with the loss accumulated in double: bit for bit
    // the step before the mask strategy became a parameter (tested against the generic path).
    const auto na = static_cast<double>(ta * na_ch);
    for (index_t b = 0; b < nb; ++b) {
      const double wa = weight(sigma_time(ws.draws[static_cast<std::size_t>(b)].sigma_action));
      auto da = ws.da.middleRows(b * ta, ta);
      da = ws.va.middleRows(b * ta, ta) - ws.ua.middleRows(b * ta, ta);
      out.action += inv_b * wa * static_cast<double>(da.squaredNorm()) / na;
      da *= static_cast<Scalar>(cfg.lambda_action * inv_b * wa * 2.0 / na);
    }
  } else {
    const Scalar l = mask.template loss<B>(batch_view(ws.va, nb), batch_view(ws.ua, nb), batch_view(ws.am, nb),
                                           std::span<const Scalar>(ws.w_action), batch_view(ws.da, nb));
    out.action = static_cast<double>(value_of(l));
    if (cfg.lambda_action != 1.0) ws.da *= static_cast<Scalar>(cfg.lambda_action);
  }

  // 5. Per sample, in sample order on this thread: the video loss and ∂L/∂v̂_v, the FK term.
  bool any_video = false;
  for (index_t b = 0; b < nb; ++b) {
    const auto& s = batch[static_cast<std::size_t>(b)];
    auto& sb = ws.samples[static_cast<std::size_t>(b)];
    const auto& rec = ws.draws[static_cast<std::size_t>(b)];
    auto da = ws.da.middleRows(b * ta, ta);
    if (s.has_video) {
      any_video = true;
      // Frames ≥ 1 only. sb.dv first holds v̂ − u, then ∂L/∂v̂.
      const index_t sv = s.grid.tokens(), f0 = s.grid.tokens_per_frame(), n = (sv - f0) * c.latent_channels;
      const double wv = weight(sigma_time(rec.sigma_video));
      sb.dv.setZero();
      if (rec.teacher_forced)
        sb.dv.bottomRows(sv - f0) = sb.vv_tf.middleRows(f0, sv - f0) - sb.uv.bottomRows(sv - f0);
      else
        sb.dv.bottomRows(sv - f0) = sb.vv.bottomRows(sv - f0) - sb.uv.bottomRows(sv - f0);
      out.video += inv_b * wv * static_cast<double>(sb.dv.squaredNorm()) / static_cast<double>(n);
      sb.dv *= static_cast<Scalar>(cfg.lambda_video * inv_b * wv * 2.0 / static_cast<double>(n));
    }
    if constexpr (is_fk_term<Fk>) {
      const double wa = weight(sigma_time(rec.sigma_action));
      out.fk += inv_b * fk.sample_term(static_cast<std::size_t>(b), s.action_mask, ws.va.middleRows(b * ta, ta),
                                       ws.ya.middleRows(b * ta, ta), rec.sigma_action, wa, da, inv_b);
    }
    if (cfg.text_gradient) nn::ensure_shape(sb.d_text, s.text.rows(), c.text_dim);
    if (rec.teacher_forced) {
      // The conditioning branch carries no loss: zero gradient into its output rows.
      const index_t sv = s.grid.tokens();
      nn::ensure_shape(sb.dv_tf, 2 * sv, c.latent_channels);
      sb.dv_tf.topRows(sv) = sb.dv;
      sb.dv_tf.bottomRows(sv).setZero();
    }
  }
  if constexpr (is_fk_term<Fk>) fk.consume_targets();

  // 5b. The backward passes: per thread its block, into its copy's gradients (thread 0: the registry's),
  // then the copies' gradients added into the registry's in the order k = 1, 2, … (per parameter).
  auto backward_sample = [&](const mot<Scalar>& m, index_t b) {
    const auto& s = batch[static_cast<std::size_t>(b)];
    auto& sb = ws.samples[static_cast<std::size_t>(b)];
    const auto& rec = ws.draws[static_cast<std::size_t>(b)];
    auto da = ws.da.middleRows(b * ta, ta);
    auto backward = [&](auto& net_ws, cref<Scalar> dv) {
      if (cfg.text_gradient)
        m.backward(net_ws, dv, da, sb.d_text);
      else
        m.backward(net_ws, dv, da);
    };
    if (rec.teacher_forced)
      backward(sb.net_tf, sb.dv_tf);
    else if (s.has_video)
      backward(sb.net, sb.dv);
    else
      backward(sb.net_action, ws.no_video);
  };
  auto backward_block = [&](unsigned k) {
    auto& blk = ws.blocks[k];
    if (!blk.batched) {
      for (index_t b = first_of(k); b < first_of(k + 1); ++b) backward_sample(net_of(k), b);
      return;
    }
    const mot<Scalar>& m = net_of(k);
    m.backward_batch(blk.net, block_rows(ws.da, k));
    if (cfg.text_gradient)
      for (index_t b = first_of(k); b < first_of(k + 1); ++b)
        m.batch_text_gradient(blk.net, b - first_of(k), ws.samples[static_cast<std::size_t>(b)].d_text);
  };
  if (nt == 1) {
    backward_block(0);
  } else {
    auto work = [&](unsigned k) {
      if (k > 0)
        for (auto* p : ws.threads.replicas[k - 1]->params) p->grad.setZero();
      backward_block(k);
    };
    ws.threads.pool->run(nt, work);
    auto reduce = [&](unsigned k) {
      const auto& src = ws.threads.source;
      for (std::size_t i = k; i < src.size(); i += nt)
        for (unsigned r = 1; r < nt; ++r) src[i]->grad += ws.threads.replicas[r - 1]->params[i]->grad;
    };
    ws.threads.pool->run(nt, reduce);
  }

  // 6. Frozen parameters keep a zero gradient; an unused video expert is idle (PyTorch: grad None).
  for (auto* p : net.action_parameters())
    if (p->frozen) p->grad.setZero();
  for (auto* p : net.video_parameters()) {
    if (p->frozen) p->grad.setZero();
    p->idle = !any_video && (p->grad.array() == Scalar(0)).all();
  }
  out.video_expert_reached = any_video;
  out.draws = std::span<const sample_draws>(ws.draws.data(), batch.size());
  out.total = cfg.lambda_video * out.video + cfg.lambda_action * out.action;
  if constexpr (is_fk_term<Fk>) out.total += fk.lambda() * out.fk;
  return out;
}

template <class Path, class Scalar>
inline constexpr bool is_linear_path = std::is_same_v<Path, linear_path<training_backend<Scalar>>>;

}  // namespace detail

template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          TrainingPath<Scalar> Path,
          class Mask>
  requires MaskStrategy<Mask, training_backend<Scalar>>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg,
                                  const Path& path,
                                  const Mask& mask) {
  detail::no_fk_term none;
  return detail::mot_training_step_impl(net, ws, batch, video_sampler, action_sampler, weight, g, cfg, path, mask,
                                        none);
}

template <class Scalar, TimeSampler SV, TimeSampler SA, LossWeight W, std::uniform_random_bit_generator G>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg) {
  return mot_training_step(net, ws, batch, video_sampler, action_sampler, weight, g, cfg,
                           default_training_path<Scalar>{}, default_mask_strategy{});
}

template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          TrainingPath<Scalar> Path,
          class Mask,
          KinematicModel Model>
  requires MaskStrategy<Mask, training_backend<Scalar>>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg,
                                  const Path& path,
                                  const Mask& mask,
                                  training_fk_term<Model, Scalar>& fk) {
  static_assert(detail::is_linear_path<Path, Scalar>,
                "mot_training_step: the FK term needs the linear path (the FK loss recovers x0_hat = y_sigma - "
                "sigma * v_hat)");
  return detail::mot_training_step_impl(net, ws, batch, video_sampler, action_sampler, weight, g, cfg, path, mask, fk);
}

template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          KinematicModel Model>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg,
                                  training_fk_term<Model, Scalar>& fk) {
  return mot_training_step(net, ws, batch, video_sampler, action_sampler, weight, g, cfg,
                           default_training_path<Scalar>{}, default_mask_strategy{}, fk);
}

}  // namespace wbwam::model
