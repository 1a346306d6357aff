// SPDX-License-Identifier: BSD-3-Clause
// Implementation of train/trainer.hpp.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <utility>

#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/model/checkpoint.hpp"
#include "wbwam/model/layout_config.hpp"

namespace wbwam::train {

namespace detail {

inline std::vector<data::episode> validated_episodes(std::vector<data::episode> episodes) {
  WBWAM_CHECK(!episodes.empty(), "trainer: expected at least one episode, got none");
  for (std::size_t i = 0; i < episodes.size(); ++i)
    data::validate(episodes[i], "trainer: episode " + std::to_string(i) + " ('" + episodes[i].name + "')");
  return episodes;
}

inline data::weighted_sources trainer_windows(std::span<const data::episode> episodes, const stage_config& c,
                                              index_t stride) {
  const auto windows = data::enumerate_windows(episodes, stride);
  const auto groups = data::group_by_source(episodes, windows);
  std::vector<std::pair<std::string, double>> weights(c.sources.begin(), c.sources.end());
  return data::weigh_sources(groups, weights);
}

inline data::window_stats trainer_stats(std::span<const data::episode> episodes, const stage_config& c) {
  WBWAM_CHECK(c.stats.stepwise, "trainer: stats.stepwise = false is not supported (the step-wise action stats of "
                                "the reference are the only ones the trainer computes)");
  data::window_stats_options o;
  o.mode = parse_norm_mode(c.stats.mode);
  o.downsample = c.stats.downsample_rate;
  o.layout = std::string(g1_wuji_layout::name);
  return data::compute_window_stats(episodes, {}, o, data::action_representation::from_name(c.actions.representation));
}

inline model::hashing_tokenizer checkpoint_tokenizer(const std::string& path) {
  return read_training_checkpoint_info(io::safetensors_file::read(path), g1_wuji_layout::name).tokenizer;
}

inline nn::adamw_config trainer_adamw(const optimizer_config& o) {
  nn::adamw_config a;
  a.beta1 = o.beta1;
  a.beta2 = o.beta2;
  a.eps = o.eps;
  a.weight_decay = o.weight_decay;
  a.decay_only_matrices = o.decay_only_matrices;
  return a;
}

/// Warm-up over ⌊warmup_fraction·K⌋ steps (clamped to [0, K − 1]) from lr/W, then cosine to
/// lr_floor·lr: reference_warmup_cosine for the reference's 0.05 and 0.01 (§b.10).
inline nn::warmup_cosine_schedule trainer_schedule(const stage_config& c) {
  const long k = c.steps;
  const long w = std::clamp(static_cast<long>(std::floor(c.schedule.warmup_fraction * static_cast<double>(k))), 0L,
                            k - 1);
  return nn::warmup_cosine_schedule{c.optimizer.lr, c.schedule.lr_floor * c.optimizer.lr, w, k,
                                    w > 0 ? 1.0 / static_cast<double>(w) : 0.0};
}

inline model::training_config trainer_step_config(const stage_config& c) {
  model::training_config t;
  t.lambda_video = c.loss.lambda_video;
  t.lambda_action = c.loss.lambda_action;
  t.p_all_video = c.loss.p_all_video;
  t.teacher_forcing.enabled = c.loss.teacher_forcing;
  t.teacher_forcing.p_noise_cond = c.loss.p_noise_cond;
  return t;
}

inline fk_loss_parameters trainer_fk_parameters(const fk_loss_config& f) {
  fk_loss_parameters p;
  p.weight = f.weight;
  p.position_scale = f.position_scale;
  p.orientation_weight = f.orientation_weight;
  p.orientation_scale = f.orientation_scale;
  for (std::size_t i = 0; i < 3; ++i) p.group_weights[i] = f.group_weights[i];
  return p;
}

/// With a video encoder, every episode with frames must have its frames on the window starts.
inline void check_video_windows(std::span<const data::episode> episodes, const trainer_options& o) {
  if (!o.video_encoder) return;
  for (const auto& e : episodes)
    WBWAM_CHECK(e.video.empty() || o.window_stride % e.video.row_stride == 0, "trainer: episode '", e.name,
                "' field 'video.row_stride': one frame per ", e.video.row_stride, " rows, but window_stride ",
                o.window_stride, " starts windows on rows without a frame (use a multiple of ", e.video.row_stride,
                ")");
}

inline trainer_options with_tokenizer(trainer_options o, model::hashing_tokenizer t) {
  o.tokenizer = t;
  return o;
}

}  // namespace detail

template <class Scalar>
trainer<Scalar>::trainer(stage_config config, model::mot_config model, std::vector<data::episode> episodes,
                         std::string out_dir, trainer_options options)
    : config_((validate(config, "trainer"), std::move(config))),
      options_(options),
      episodes_(detail::validated_episodes(std::move(episodes))),
      out_dir_(std::move(out_dir)),
      net_((model::check_config_for_layout<g1_wuji_layout>(model, "trainer: the model config"), reg_), model),
      text_enc_(text_reg_, options.tokenizer, model.text_dim),
      windows_(detail::trainer_windows(episodes_, config_, options.window_stride)),
      sampler_(windows_.sources, static_cast<std::uint64_t>(config_.batch_size), config_.seed),
      stats_(detail::trainer_stats(episodes_, config_)),
      opt_(reg_, detail::trainer_adamw(config_.optimizer)),
      schedule_(detail::trainer_schedule(config_)),
      time_sampler_(detail::any_time_sampler::from(config_.flow)),
      weight_(detail::any_loss_weight::from(config_.flow)),
      step_config_(detail::trainer_step_config(config_)),
      no_video_(0, model.latent_channels) {
  WBWAM_CHECK(!out_dir_.empty(), "trainer: expected an output folder, got an empty path");
  std::error_code ec;
  std::filesystem::create_directories(out_dir_, ec);
  WBWAM_CHECK(std::filesystem::is_directory(out_dir_), "trainer: cannot create the output folder '", out_dir_,
              "'", ec ? ": " + ec.message() : std::string());
  repr_ = data::action_representation::from_name(config_.actions.representation);
  detail::check_video_windows(episodes_, options_);
  if (options_.video_encoder) {
    video_enc_.emplace(*options_.video_encoder);
    check_video_encoder(*video_enc_, model, "trainer: options.video_encoder");
    video_grid_ = window_latent_grid(*video_enc_);
  }
  pcg32 g_init(config_.seed, 1);
  net_.init_default(g_init);
  text_enc_.init_default(g_init, options_.text_std);
  rebuild_normalizers();
  step_config_.threads = options_.threads;  // the multi-core step (issue 14)
  step_config_.batch_tokens = options_.batch_tokens;
  if (!options_.data_parallel) check_single_process_launch("trainer");
}

template <class Scalar>
trainer<Scalar>::trainer(initialize_from init, stage_config config, model::mot_config model,
                         std::vector<data::episode> episodes, std::string out_dir, trainer_options options)
    : trainer(std::move(config), model, std::move(episodes), std::move(out_dir),
              detail::with_tokenizer(options, detail::checkpoint_tokenizer(init.checkpoint))) {
  initialize_weights(init);
}

template <class Scalar>
void trainer<Scalar>::initialize_weights(const initialize_from& init) {
  const io::safetensors_file file = io::safetensors_file::read(init.checkpoint);
  const training_checkpoint_info info = read_training_checkpoint_info(file, g1_wuji_layout::name);
  model::check_config_matches(net_.config(), info.model);
  if (init.keep_stats) {
    WBWAM_CHECK(info.config.actions.representation == config_.actions.representation, "training checkpoint '",
                init.checkpoint, "': keep_stats: its stats are of action representation '",
                info.config.actions.representation, "', the stage's is '", config_.actions.representation, "'");
    WBWAM_CHECK(info.config.stats.mode == config_.stats.mode, "training checkpoint '", init.checkpoint,
                "': keep_stats: its stats are of mode '", info.config.stats.mode, "', the stage's is '",
                config_.stats.mode, "'");
    const normalizer check_action(info.action_stats), check_state(info.state_stats);  // validated before the load
  }
  load_training_weights(file, reg_, text_reg_);  // all or nothing
  if (init.keep_stats) {
    stats_.action = info.action_stats;
    stats_.state = info.state_stats;
  }
  rebuild_normalizers();  // also re-encodes the texts with the loaded embedding
}

template <class Scalar>
void trainer<Scalar>::set_fk_joint_offsets(std::size_t first, std::size_t count) {
  // Relative body dims: the FK term adds the raw chunk-start state back before FK (samples
  // [first, first + count) of the batch: this rank's shard).
  const auto b = static_cast<index_t>(refs_.size()), j = index_t(g1::body_dof);
  bool any = false;
  for (index_t k = 0; k < j; ++k) any = any || repr_.is_relative(k);
  if (!any) return;
  nn::ensure_shape(fk_offsets_, b, j);
  for (index_t i = 0; i < b; ++i)
    for (index_t k = 0; k < j; ++k) fk_offsets_(i, k) = repr_.is_relative(k) ? raw_.proprio(i, k) : Scalar(0);
  fk_offset_refs_.clear();
  for (index_t i = 0; i < b; ++i) fk_offset_refs_.emplace_back(fk_offsets_.row(i));
  fk_->set_joint_offsets(std::span<const nn::cref<Scalar>>(fk_offset_refs_).subspan(first, count));
}

template <class Scalar>
trainer<Scalar>::trainer(const training_checkpoint_info& info, std::vector<data::episode> episodes, std::string out_dir,
                         trainer_options options)
    : trainer(info.config, info.model, std::move(episodes), std::move(out_dir),
              detail::with_tokenizer(options, info.tokenizer)) {}

template <class Scalar>
trainer<Scalar>::trainer(resume_from resume, std::vector<data::episode> episodes, std::string out_dir,
                         trainer_options options)
    : trainer(read_training_checkpoint_info(io::safetensors_file::read(resume.checkpoint), g1_wuji_layout::name),
              std::move(episodes), std::move(out_dir), options) {
  load_checkpoint(resume.checkpoint);
}

template <class Scalar>
void trainer<Scalar>::rebuild_normalizers() {
  action_norm_ = normalizer(stats_.action);
  state_norm_ = normalizer(stats_.state);
  fk_.reset();
  if (config_.fk_loss.enabled)
    fk_.emplace(fk_loss_model<robot_type>(robot_type{}, action_norm_, detail::trainer_fk_parameters(config_.fk_loss)),
                config_.fk_loss.lambda);
  text_.resize(episodes_.size());
  for (std::size_t e = 0; e < episodes_.size(); ++e) text_enc_.encode(episodes_[e].text, text_[e]);
}

template <class Scalar>
model::training_result trainer<Scalar>::forward_backward(long at, bool advance_sampler) {
  const auto b = static_cast<std::size_t>(config_.batch_size);
  draws_.resize(b);
  refs_.resize(b);
  if (advance_sampler)
    sampler_.next(draws_);
  else
    for (std::size_t i = 0; i < b; ++i) draws_[i] = sampler_.draw(static_cast<std::uint64_t>(at), i);
  for (std::size_t i = 0; i < b; ++i) refs_[i] = windows_[draws_[i]];
  data::assemble_batch<Scalar>(episodes_, refs_, repr_, &action_norm_, &state_norm_, batch_);
  samples_.clear();
  video_latents_.resize(b);
  for (std::size_t i = 0; i < b; ++i) {
    const auto bi = static_cast<index_t>(i);
    const bool v = encode_sample_video(i);
    samples_.push_back({v ? nn::cref<Scalar>(video_latents_[i]) : nn::cref<Scalar>(no_video_),
                        v ? video_grid_ : model::video_grid{}, v, batch_.sample_action(bi), batch_.sample_mask(bi),
                        text_[refs_[i].episode], batch_.sample_proprio(bi)});
  }
  // Every draw of step s is a pure function of (seed, s): the sampler's by construction, the flow
  // step's from a generator seeded with SplitMix64(seed ⊕ SplitMix64(s)).
  pcg32 g(detail::splitmix64(config_.seed ^ detail::splitmix64(static_cast<std::uint64_t>(at))), 3);
  reg_.zero_grad();
  const std::span<const model::training_sample<Scalar>> batch = data_parallel_shard(g);  // all of it on one rank
  if (fk_) {
    data::assemble_batch<Scalar>(episodes_, refs_, repr_, nullptr, nullptr, raw_);  // un-normalized FK targets
    targets_.clear();
    for (std::size_t i = 0; i < b; ++i)
      targets_.emplace_back(raw_.sample_action(static_cast<index_t>(i)).leftCols(index_t(g1::body_dof)));
    const auto first = static_cast<std::size_t>(batch.data() - samples_.data());  // this rank's shard
    fk_->set_targets(std::span<const nn::cref<Scalar>>(targets_).subspan(first, batch.size()));
    set_fk_joint_offsets(first, batch.size());
    return model::mot_training_step(net_, ws_, batch, time_sampler_, time_sampler_, weight_, g, step_config_, *fk_);
  }
  return model::mot_training_step(net_, ws_, batch, time_sampler_, time_sampler_, weight_, g, step_config_);
}

template <class Scalar>
bool trainer<Scalar>::encode_sample_video(std::size_t i) {
  const data::episode& e = episodes_[refs_[i].episode];
  if (!video_enc_ || e.video.empty()) return false;
  auto& lat = video_latents_[i];
  if (lat.rows() != video_grid_.tokens() || lat.cols() != video_enc_->latent_channels())
    lat.resize(video_grid_.tokens(), video_enc_->latent_channels());
  encode_window_video(*video_enc_, e, refs_[i].k, video_pixels_, lat);
  return true;
}

template <class Scalar>
model::training_loss trainer<Scalar>::probe_loss(long probe_step) {
  WBWAM_CHECK(probe_step >= 0, "trainer::probe_loss: expected a step >= 0, got ", probe_step);
  model::training_loss l = forward_backward(probe_step, false);
  if (options_.data_parallel.size() > 1) {  // the global batch's loss: the mean of the shards' (collective)
    std::array<double, 4> t{l.total, l.video, l.action, l.fk};
    options_.data_parallel.all_reduce_sum(std::span<double>(t));
    for (double& x : t) x /= options_.data_parallel.size();
    l = {t[0], t[1], t[2], t[3]};
  }
  return l;
}

template <class Scalar>
step_result trainer<Scalar>::step() {
  WBWAM_CHECK(step_ < config_.steps, "trainer: the stage is complete (", config_.steps, " steps)");
  data_parallel_start();
  const model::training_loss r = reduced_forward_backward(step_);  // forward_backward on one rank
  step_result out;
  out.loss = r.total;
  out.video = r.video;
  out.action = r.action;
  out.fk = r.fk;
  out.grad_norm = config_.optimizer.grad_clip > 0 ? nn::clip_grad_norm(reg_, config_.optimizer.grad_clip)
                                                  : nn::grad_global_norm(reg_);
  WBWAM_CHECK(std::isfinite(out.loss) && std::isfinite(out.grad_norm), "trainer: step ", step_ + 1,
              " gave a non-finite loss (", out.loss, ") or gradient norm (", out.grad_norm, ")");
  out.lr = schedule_(step_);
  opt_.step(reg_, out.lr);
  ++step_;
  return out;
}

template <class Scalar>
std::string trainer<Scalar>::checkpoint_path(long step) const {
  char name[64];
  std::snprintf(name, sizeof name, "checkpoint_%08ld.safetensors", step);
  return (std::filesystem::path(out_dir_) / name).string();
}

template <class Scalar>
long trainer<Scalar>::run(long steps) {
  WBWAM_CHECK(steps >= 0, "trainer::run: expected a number of steps >= 0, got ", steps);
  const long n = std::min(steps, config_.steps - step_);
  if (n <= 0) return 0;
  const std::string csv_path = (std::filesystem::path(out_dir_) / "train.csv").string();
  data_parallel_start();
  open_csv_log(csv_path);  // unless open
  meter_.emplace(step_, monotonic_seconds(), config_.batch_size);
  for (long i = 0; i < n; ++i) {
    const step_result r = step();
    const std::array<double, 6> row{r.loss, r.video, r.action, r.fk, r.grad_norm, r.lr};
    if (csv_) csv_->write(step_, row);  // rank 0 alone logs
    const bool last = step_ == config_.steps;
    if (options_.progress != nullptr && writes_files() && (step_ % config_.log_interval == 0 || last)) {
      const std::array<loss_term, 4> terms{{{"loss", r.loss}, {"video", r.video}, {"action", r.action}, {"fk", r.fk}}};
      const double now = monotonic_seconds();
      progress_info p;
      p.step = step_;
      p.total_steps = config_.steps;
      p.terms = terms;
      p.lr = r.lr;
      p.samples_per_second = meter_->samples_per_second(step_, now);
      p.eta_seconds = meter_->eta_seconds(step_, config_.steps, now);
      std::fprintf(options_.progress, "%s\n", format_progress(p).c_str());
      std::fflush(options_.progress);
    }
    if ((config_.checkpoint_interval > 0 && step_ % config_.checkpoint_interval == 0) || last)
      save_checkpoint_agreed(step_);
    if (last) finish_stage_agreed();
  }
  return n;
}

template <class Scalar>
void trainer<Scalar>::finish_stage() {
  const std::string csv_path = (std::filesystem::path(out_dir_) / "train.csv").string();
  const csv_log log = read_csv_log(csv_path);
  std::vector<std::string> columns{"loss", "action"};
  for (const char* extra : {"video", "fk"}) {
    const auto c = static_cast<std::size_t>(std::find(log.columns.begin(), log.columns.end(), extra) -
                                            log.columns.begin());
    bool any = false;
    for (const auto& row : log.rows) any = any || (c < row.size() && row[c] != 0);
    if (any) columns.emplace_back(extra);
  }
  plot_options o;
  o.title = std::string("training loss (") + std::string(to_string(config_.stage)) + ")";
  o.log_y = true;
  write_loss_curves_svg((std::filesystem::path(out_dir_) / "loss.svg").string(), curves_from_csv(log, columns), o);
}

template <class Scalar>
void trainer<Scalar>::save_checkpoint(const std::string& path) const {
  training_checkpoint_info info;
  info.layout = std::string(g1_wuji_layout::name);
  info.model = net_.config();
  info.config = config_;
  info.step = step_;
  info.adamw_steps = opt_.steps();
  info.seed = config_.seed;
  info.sampler = sampler_.state();
  info.action_stats = stats_.action;
  info.state_stats = stats_.state;
  info.tokenizer = text_enc_.tokenizer();
  info.world_size = options_.data_parallel.size();
  save_training_checkpoint(path, info, reg_, text_reg_, opt_);
}

template <class Scalar>
void trainer<Scalar>::load_checkpoint(const std::string& path) {
  const io::safetensors_file file = io::safetensors_file::read(path);
  const training_checkpoint_info info = read_training_checkpoint_info(file, g1_wuji_layout::name);
  model::check_config_matches(net_.config(), info.model);
  WBWAM_CHECK(info.config == config_, "training checkpoint '", path,
              "': its stage configuration differs from the trainer's (resume with the checkpoint's own, "
              "trainer(resume_from{path}, ...))");
  const auto tok = text_enc_.tokenizer();
  WBWAM_CHECK(info.tokenizer.vocab == tok.vocab && info.tokenizer.max_tokens == tok.max_tokens,
              "training checkpoint '", path, "': text tokenizer ", info.tokenizer.vocab, " x ",
              info.tokenizer.max_tokens, ", the trainer's is ", tok.vocab, " x ", tok.max_tokens);
  WBWAM_CHECK(info.seed == config_.seed, "training checkpoint '", path, "': RNG seed ", info.seed,
              ", the configuration's is ", config_.seed);
  data::mixture_sampler sampler = sampler_;
  sampler.restore(info.sampler);  // refuses other sources, weights or batch size
  const normalizer check_action(info.action_stats), check_state(info.state_stats);  // validated before the load
  load_training_tensors(file, info, reg_, text_reg_, opt_);  // all or nothing
  sampler_ = std::move(sampler);
  stats_.action = info.action_stats;
  stats_.state = info.state_stats;
  step_ = info.step;
  checkpoint_world_size_ = info.world_size;
  dp_started_ = false;  // the start-up check again, on the loaded state
  rebuild_normalizers();  // also re-encodes the texts with the loaded embedding
  csv_.reset();           // the next run continues (or starts) the log from this step
}

}  // namespace wbwam::train

#include "wbwam/train/detail/trainer_data_parallel.hpp"
