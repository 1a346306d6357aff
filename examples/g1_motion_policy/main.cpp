// SPDX-License-Identifier: BSD-3-Clause
// A miniature WB-WAM Stage-III-style pipeline on the real G1 motion clips of data/g1_motions/:
//   1. read every clip (io/motion_csv.hpp) and its text label (clips.csv), resample to the 20 Hz
//      control rate by linear interpolation;
//   2. cut 32-step chunks of 96-D actions (g1_wuji_layout: body deltas in IsaacLab order, root roll,
//      pitch, yaw rate; hands and padding masked invalid — a "text + body, no video" source), the
//      96-D proprio at the chunk start, the label through the hashing tokenizer + a frozen embedding;
//      the last part of every clip is held out;
//   3. q01/q99 step-wise stats from the training windows (the reference default);
//   4. train a tiny MoT with flow matching (shifted σ, Gaussian-bump weight) + the Stage III FK loss,
//      AdamW + warmup-cosine + gradient clipping;
//   5. deploy on the held-out windows (inference mode no_video, 20 Euler steps, padded dims held at
//      exactly 0), un-normalize, rebuild absolute SDK joint angles, and compare joint RMSE and FK
//      link-position error over the 20 executed steps against the ground truth and a hold-the-pose
//      baseline.
// Run with --help for the options.
#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/time_sampler.hpp"
#include "wbwam/io/motion_csv.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/layout/g1_action.hpp"
#include "wbwam/masking/mask_builder.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/inference.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"
#include "wbwam/normalize.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#if defined(WBWAM_HAS_JSON)
#include "wbwam/model/checkpoint.hpp"
#endif

namespace {

using namespace wbwam;
using Scalar = float;  // the network's scalar (the FK loss runs in double on the compiled-in G1)
using mat = nn::matrix<Scalar>;
using L = g1_wuji_layout;
using robot = robots::g1_29dof_rev_1_0<double>;
using clock_type = std::chrono::steady_clock;

constexpr double control_rate = 20.0;  // Hz (reference action_publish_rate_hz)
constexpr index_t horizon = 32;        // actions per chunk
constexpr index_t executed = 20;       // executed steps per chunk (reference execute_chunk_steps)
constexpr index_t stats_dim = index_t(L::offset<"root"> + L::size<"root">);  // body + root = 32 annotated dims

// ---------------------------------------------------------------------------------------------
// Command line
// ---------------------------------------------------------------------------------------------

struct options {
  long steps = 3000;
  long batch = 16;
  double lr = 1e-3;
  long warmup = 100;
  double clip = 1.0;
  double lambda_fk = 1.0;
  long action_dim = 64;
  long layers = 2;
  long heads = 2;
  long head_dim = 16;
  long text_dim = 64;
  double text_std = 1.0;
  double eval_fraction = 0.2;
  long denoise_steps = 20;
  long log_every = 100;
  std::uint64_t seed = 1;
  std::string data_dir = std::string(WBWAM_DATA_DIR) + "/g1_motions";
  std::string out_dir;
  bool quick = false;
};

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: g1_motion_policy [options]\n"
               "  --steps N          optimiser steps (default 3000; --quick: 100)\n"
               "  --batch N          windows per step (default 16; --quick: 4)\n"
               "  --lr X             peak AdamW learning rate (default 1e-3)\n"
               "  --warmup N         linear warmup steps before the cosine decay (default 100; --quick: 10)\n"
               "  --clip X           gradient clipping by global norm (default 1.0)\n"
               "  --lambda-fk X      weight of the Stage III FK term (0 = off; default 1, i.e. 0.05 x FK loss)\n"
               "  --action-dim N     action expert width (default 64)\n"
               "  --layers N         MoT layers (default 2)\n"
               "  --heads N          attention heads (default 2)\n"
               "  --head-dim N       head width, a multiple of 6 or >= 6 for the 3-D video RoPE (default 16)\n"
               "  --text-dim N       text embedding width (default 64)\n"
               "  --text-std X       std of the frozen random token embeddings (default 1, as torch.nn.Embedding)\n"
               "  --eval-fraction X  held-out tail of every clip, in (0, 0.9] (default 0.2)\n"
               "  --denoise-steps N  Euler steps at deployment (default 20)\n"
               "  --log-every N      print the losses every N steps (default 100; --quick: 20)\n"
               "  --seed N           seed of every generator (default 1)\n"
               "  --data DIR         folder with clips.csv and the clip files (default: the shipped data)\n"
               "  --out DIR          also save the checkpoint (safetensors + stats) into DIR\n"
               "  --quick            a ~10 s smoke run (fewer steps; explicit options still win)\n"
               "  --help             this text\n");
}

[[noreturn]] void bad_option(const std::string& message) {
  std::fprintf(stderr, "g1_motion_policy: %s (see --help)\n", message.c_str());
  std::exit(2);
}

long parse_long(std::string_view name, const std::string& v, long lo, long hi) {
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0)
    bad_option("option " + std::string(name) + ": expected an integer, got '" + v + "'");
  if (x < lo || x > hi)
    bad_option("option " + std::string(name) + ": expected an integer in [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "], got " + v);
  return x;
}

double parse_double(std::string_view name, const std::string& v, double lo, double hi, bool lo_open = false) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(x))
    bad_option("option " + std::string(name) + ": expected a finite number, got '" + v + "'");
  if ((lo_open ? x <= lo : x < lo) || x > hi)
    bad_option("option " + std::string(name) + ": expected a number in " + (lo_open ? "(" : "[") + std::to_string(lo) +
               ", " + std::to_string(hi) + "], got " + v);
  return x;
}

options parse_options(int argc, char** argv) {
  options o;
  std::vector<std::pair<std::string, std::string>> given;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      std::exit(0);
    }
    if (a == "--quick") {
      if (o.quick) bad_option("option --quick given twice (each option at most once)");
      o.quick = true;
      continue;
    }
    if (a.rfind("--", 0) != 0) bad_option("unexpected argument '" + a + "'");
    std::string value;
    const auto eq = a.find('=');
    if (eq != std::string::npos) {
      value = a.substr(eq + 1);
      a = a.substr(0, eq);
    } else {
      if (i + 1 >= argc) bad_option("option " + a + ": expected a value");
      value = argv[++i];
    }
    for (const auto& g : given)
      if (g.first == a) bad_option("option " + a + " given twice (each option at most once)");
    given.emplace_back(a, value);
  }
  if (o.quick) {
    o.steps = 100;
    o.batch = 4;
    o.warmup = 10;
    o.log_every = 20;
  }
  for (const auto& [a, v] : given) {
    if (a == "--steps")
      o.steps = parse_long(a, v, 1, 10'000'000);
    else if (a == "--batch")
      o.batch = parse_long(a, v, 1, 4096);
    else if (a == "--lr")
      o.lr = parse_double(a, v, 0, 1, true);
    else if (a == "--warmup")
      o.warmup = parse_long(a, v, 0, 10'000'000);
    else if (a == "--clip")
      o.clip = parse_double(a, v, 0, 1e9, true);
    else if (a == "--lambda-fk")
      o.lambda_fk = parse_double(a, v, 0, 1e6);
    else if (a == "--action-dim")
      o.action_dim = parse_long(a, v, 1, 4096);
    else if (a == "--layers")
      o.layers = parse_long(a, v, 1, 64);
    else if (a == "--heads")
      o.heads = parse_long(a, v, 1, 64);
    else if (a == "--head-dim")
      o.head_dim = parse_long(a, v, 6, 1024);
    else if (a == "--text-dim")
      o.text_dim = parse_long(a, v, 1, 4096);
    else if (a == "--text-std")
      o.text_std = parse_double(a, v, 0, 100, true);
    else if (a == "--eval-fraction")
      o.eval_fraction = parse_double(a, v, 0, 0.9, true);
    else if (a == "--denoise-steps")
      o.denoise_steps = parse_long(a, v, 1, 10'000);
    else if (a == "--log-every")
      o.log_every = parse_long(a, v, 1, 10'000'000);
    else if (a == "--seed")
      o.seed = static_cast<std::uint64_t>(parse_long(a, v, 0, 0x7fffffffL));
    else if (a == "--data")
      o.data_dir = v;
    else if (a == "--out")
      o.out_dir = v;
    else
      bad_option("unknown option '" + a + "'");
  }
  if (o.warmup > o.steps) bad_option("option --warmup: expected at most --steps (" + std::to_string(o.steps) + ")");
  return o;
}

// ---------------------------------------------------------------------------------------------
// Data: clips at 20 Hz, 96-D rows, windows
// ---------------------------------------------------------------------------------------------

struct clip_data {
  std::string file, label;
  io::motion_clip c20;  ///< the clip at 20 Hz (absolute SDK joints, root, position)
  mat rows;             ///< [frames, 96] the 96-D action/state row of every frame (unnormalized)
  mat text;             ///< [max_tokens, text_dim] the label's embeddings
  index_t split = 0;    ///< frames < split: training; frames >= split: held out
};

/// A window: clip `clip`, chunk start (current state) at frame k, actions = rows k+1 .. k+32.
struct window {
  std::size_t clip;
  index_t k;
};

struct sample_slot {
  mat action, target, proprio;  // [32, 96] normalized, [32, 29] unnormalized body deltas, [1, 96]
};

double seconds_since(clock_type::time_point t0) {
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

// Error accumulators for the evaluation table.
struct error_sums {
  double joint_sq = 0;
  long joint_n = 0;
  double link_mm = 0, link_sq_mm = 0;
  long link_n = 0;
  std::array<double, 4> joint_sq_q{}, link_mm_q{};  // per quarter of the executed steps
  std::array<long, 4> joint_n_q{}, link_n_q{};
};

/// Creates the output folder and checks that a file can be written into it, before any work.
void check_output_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  WBWAM_CHECK(!ec, "g1_motion_policy --out '", dir, "': cannot create the folder (", ec.message(), ")");
  WBWAM_CHECK(std::filesystem::is_directory(dir, ec), "g1_motion_policy --out '", dir,
              "': expected a folder, got something else");
  const std::string probe = dir + "/.g1_motion_policy_write_test";
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  WBWAM_CHECK(f != nullptr, "g1_motion_policy --out '", dir, "': cannot write into the folder (",
              std::strerror(errno), ")");
  std::fclose(f);
  std::remove(probe.c_str());
}

int run(const options& o) {
  const auto t_start = clock_type::now();
#if defined(WBWAM_HAS_JSON)
  if (!o.out_dir.empty()) check_output_dir(o.out_dir);  // before the data is read and the model trained
#endif
  // 1. Clips and labels.
  const auto index = io::load_motion_index(o.data_dir + "/clips.csv");
  model::hashing_tokenizer tok{512, 8};
  nn::parameter_registry<Scalar> text_reg;  // frozen (like WB-WAM's frozen UMT5): not in the optimiser
  const model::embedding_text_encoder<Scalar> text_enc(text_reg, tok, o.text_dim);
  pcg32 g_init(o.seed, 1);
  text_enc.init_default(g_init, o.text_std);
  std::vector<clip_data> clips;
  long native_frames = 0;
  for (const auto& e : index) {
    clip_data cd;
    cd.file = e.file;
    cd.label = e.label;
    const io::motion_clip native = io::load_motion_clip(o.data_dir, e);
    native_frames += native.frames();
    cd.c20 = io::resample_linear(native, control_rate);
    const index_t n = cd.c20.frames();
    cd.rows.resize(n, index_t(L::dim));
    for (index_t f = 0; f < n; ++f)
      g1::assemble_action(cd.c20.joints.row(f).transpose(), cd.c20.root.row(f).transpose(), cd.rows.row(f));
    cd.split = static_cast<index_t>(std::floor((1.0 - o.eval_fraction) * static_cast<double>(n)));
    text_enc.encode(cd.label, cd.text);
    clips.push_back(std::move(cd));
  }
  // 2. Windows. Training: every start k whose 33 frames lie before the split. Held out: chunk starts
  // at the split and then every 20 steps (the executed part of a chunk), while 20 executed steps fit.
  std::vector<window> train, eval, seen;  // seen: a subset of the training windows, evaluated the same way
  for (std::size_t c = 0; c < clips.size(); ++c) {
    const index_t n = clips[c].c20.frames(), s = clips[c].split;
    for (index_t k = 0; k + horizon <= s - 1; ++k) train.push_back({c, k});
    for (index_t k = s; k + executed <= n - 1; k += executed) eval.push_back({c, k});
    for (index_t k = 0; k + horizon <= s - 1; k += 4 * executed) seen.push_back({c, k});
  }
  WBWAM_CHECK(!train.empty() && !eval.empty(), "g1_motion_policy: expected training and held-out windows, got ",
              train.size(), " and ", eval.size(), " (change --eval-fraction)");
  // The validity mask of a "text + body" source: body and root valid, hands and padding invalid.
  mat mask(horizon, index_t(L::dim));
  {
    const std::array<sample_annotation<L>, 1> ann{g1_annotation(g1_source::text_body)};
    build_action_mask<L, eigen_backend<Scalar>>(eigen_backend<Scalar>::map_chunk(mask), ann);
  }
  std::printf(
      "data: %zu clips (%ld frames at 30/60 Hz) -> %.1f s at %.0f Hz (linear interpolation)\n", clips.size(),
      native_frames,
      [&] {
        double s = 0;
        for (const auto& c : clips) s += c.c20.duration();
        return s;
      }(),
      control_rate);
  std::printf(
      "windows: %zu training (32-step chunks, stride 1, first %.0f%% of each clip), %zu held out (last %.0f%%, "
      "chunk starts every %ld steps)\n",
      train.size(), 100 * (1 - o.eval_fraction), eval.size(), 100 * o.eval_fraction, long(executed));

  // 3. Normalization: q01/q99 step-wise stats over the training windows' annotated dims (body + root,
  // mask-aware: the hands and padding have no valid entry and pass through as 0), and per-dim stats
  // of the proprio state at the chunk starts.
  normalization_stats action_stats, state_stats;
  {
    using B = eigen_backend<double>;
    const auto nw = static_cast<index_t>(train.size());
    std::vector<double> data(static_cast<std::size_t>(nw * horizon * stats_dim)), m(data.size());
    std::vector<double> sdata(static_cast<std::size_t>(nw * stats_dim)), sm(sdata.size(), 1.0);
    for (index_t w = 0; w < nw; ++w) {
      const auto& win = train[std::size_t(w)];
      const auto& rows = clips[win.clip].rows;
      for (index_t t = 0; t < horizon; ++t)
        for (index_t d = 0; d < stats_dim; ++d) {
          const auto i = static_cast<std::size_t>((w * horizon + t) * stats_dim + d);
          data[i] = static_cast<double>(rows(win.k + 1 + t, d));
          m[i] = static_cast<double>(mask(t, d));
        }
      for (index_t d = 0; d < stats_dim; ++d)
        sdata[static_cast<std::size_t>(w * stats_dim + d)] = static_cast<double>(rows(win.k, d)) * mask(0, d);
    }
    stats_options so;
    so.layout = "g1_wuji";
    so.dim = stats_dim;
    action_stats = compute_stats<B>(B::map(data.data(), shape3{nw, horizon, stats_dim}),
                                    B::map(m.data(), shape3{nw, horizon, stats_dim}), so);
    so.step_wise = false;
    state_stats = compute_stats<B>(B::map(sdata.data(), shape3{nw, 1, stats_dim}),
                                   B::map(sm.data(), shape3{nw, 1, stats_dim}), so);
  }
  const normalizer action_norm(action_stats), state_norm(state_stats);

  // 4. The network and the training loop.
  model::mot_config cfg;
  cfg.video_dim = 16;  // the video expert never runs (no video in these sources); kept small
  cfg.video_ffn = 32;
  cfg.action_dim = o.action_dim;
  cfg.action_ffn = 4 * o.action_dim;
  cfg.heads = o.heads;
  cfg.head_dim = o.head_dim;
  cfg.layers = o.layers;
  cfg.latent_channels = 4;
  cfg.action_channels = index_t(L::dim);
  cfg.proprio_dim = index_t(L::dim);
  cfg.text_dim = o.text_dim;
  cfg.freq_dim = 64;
  nn::parameter_registry<Scalar> reg;
  const model::mot<Scalar> net(reg, cfg);
  net.init_default(g_init);
  long n_params = 0;
  for (const auto& p : reg) n_params += static_cast<long>(p.value.size());
  std::printf("model: MoT %ld layers, action expert %ld (FFN %ld), %ld heads x %ld, text %ld; %ld parameters\n",
              long(cfg.layers), long(cfg.action_dim), long(cfg.action_ffn), long(cfg.heads), long(cfg.head_dim),
              long(cfg.text_dim), n_params);

  // No video in these sources (has_video = false): every sample takes an empty video, and the MoT
  // runs its actions alone (zero video tokens); the video expert is never reached, so the step marks
  // it idle and AdamW neither decays nor moves it.
  const mat no_video(0, cfg.latent_channels);
  const fk_loss_model<robot> fk_model(robot{}, action_norm, fk_loss_parameters{});
  std::vector<sample_slot> slots(static_cast<std::size_t>(o.batch));
  std::vector<model::training_sample<Scalar>> batch;
  std::vector<nn::cref<Scalar>> targets;
  model::training_fk_term<robot, Scalar> fk(fk_model, o.lambda_fk);  // owns a copy and its workspace
  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  model::training_workspace<Scalar> ws;
  nn::adamw<Scalar> opt(reg);
  const nn::warmup_cosine_schedule lr{o.lr, 0.1 * o.lr, o.warmup, o.steps};
  pcg32 g_data(o.seed, 2), g_flow(o.seed, 3);

  auto fill_slot = [&](sample_slot& s, const window& w) {
    const clip_data& c = clips[w.clip];
    s.action = c.rows.middleRows(w.k + 1, horizon);
    s.target = s.action.leftCols(index_t(g1::body_dof));  // FK target: unnormalized deltas, IsaacLab order
    action_norm.normalize(s.action);
    s.action.array() *= mask.array();
    s.proprio = c.rows.row(w.k);
    state_norm.normalize(s.proprio);
    s.proprio.array() *= mask.row(0).array();  // padded / invalid state dims zeroed
  };

  std::printf(
      "training: %ld steps, batch %ld, AdamW lr %.1e (warmup %ld, cosine to %.1e), clip %.1f, "
      "lambda_fk %.2f (FK weight 0.05 inside)\n",
      o.steps, o.batch, o.lr, o.warmup, 0.1 * o.lr, o.clip, o.lambda_fk);
  std::printf("%8s %12s %12s %10s %9s\n", "step", "loss_action", "loss_fk", "grad_norm", "time_s");
  const auto t_train = clock_type::now();
  double avg_action = 0, avg_fk = 0, avg_norm = 0;
  long avg_n = 0;
  for (long step = 0; step < o.steps; ++step) {
    batch.clear();
    targets.clear();
    for (auto& s : slots) {
      const auto pick = std::min(train.size() - 1, static_cast<std::size_t>(uniform01(g_data) * double(train.size())));
      const window& w = train[pick];
      fill_slot(s, w);
      batch.push_back({no_video, {}, false, s.action, mask, clips[w.clip].text, s.proprio});
      targets.emplace_back(s.target);
    }
    reg.zero_grad();
    model::training_result r;
    if (o.lambda_fk > 0) {
      fk.set_targets(targets);  // this step's FK targets
      r = model::mot_training_step(net, ws, std::span<const model::training_sample<Scalar>>(batch), sampler, sampler,
                                   weight, g_flow, model::training_config{}, fk);
    } else {
      r = model::mot_training_step(net, ws, std::span<const model::training_sample<Scalar>>(batch), sampler, sampler,
                                   weight, g_flow);
    }
    const double gnorm = nn::clip_grad_norm(reg, o.clip);
    opt.step(reg, lr(step));
    avg_action += r.action;
    avg_fk += r.fk;
    avg_norm += gnorm;
    ++avg_n;
    if ((step + 1) % o.log_every == 0 || step + 1 == o.steps) {
      std::printf("%8ld %12.5f %12.6f %10.3f %9.1f\n", step + 1, avg_action / double(avg_n), avg_fk / double(avg_n),
                  avg_norm / double(avg_n), seconds_since(t_train));
      std::fflush(stdout);
      avg_action = avg_fk = avg_norm = 0;
      avg_n = 0;
    }
  }
  const double train_s = seconds_since(t_train);

  // 5. Deployment on the held-out windows.
  const auto t_eval = clock_type::now();
  model::inference_engine<Scalar> engine(net);
  model::inference_options iopt;
  iopt.action_steps = static_cast<std::size_t>(o.denoise_steps);
  iopt.action_shift = 5.0;
  iopt.seed = 42;  // reference deploy.yaml: the same fixed noise on every call
  model::inference_result<Scalar> out;
  // The no_video inference mode reads neither the frame nor the grid: the smallest ones.
  const model::video_grid dummy_grid{2, 1, 1};
  const mat frame0 = mat::Zero(1, cfg.latent_channels);
  const robot g1{};
  robot::data_type fk_pred(g1), fk_true(g1), fk_hold(g1);
  error_sums model_err, hold_err, seen_model_err, seen_hold_err;
  double max_padding = 0;
  sample_slot s;
  Eigen::Matrix<double, 29, 1> q_pred, q_true, q_hold;
  mat chunk;
  auto add = [&](error_sums& e, const Eigen::Matrix<double, 29, 1>& q, robot::data_type& d, index_t j) {
    const std::size_t quarter = static_cast<std::size_t>(j * 4 / executed);
    const double sq = (q - q_true).squaredNorm();
    e.joint_sq += sq;
    e.joint_n += 29;
    e.joint_sq_q[quarter] += sq;
    e.joint_n_q[quarter] += 29;
    forward_kinematics(g1, d, q, fk_model.frames());
    for (std::size_t l = 0; l < fk_link_count; ++l) {
      const int f = fk_model.link_frame(l);
      const double mm = 1000.0 * (frame_pose(g1, d, f).p - frame_pose(g1, fk_true, f).p).norm();
      e.link_mm += mm;
      e.link_sq_mm += mm * mm;
      ++e.link_n;
      e.link_mm_q[quarter] += mm;
      ++e.link_n_q[quarter];
    }
  };
  auto evaluate = [&](const std::vector<window>& windows, error_sums& model_err, error_sums& hold_err) {
    for (const window& w : windows) {
      const clip_data& c = clips[w.clip];
      s.proprio = c.rows.row(w.k);  // the observation: the state at the chunk start (and the label)
      state_norm.normalize(s.proprio);
      s.proprio.array() *= mask.row(0).array();
      const model::inference_inputs<Scalar> in{frame0, dummy_grid, c.text, s.proprio, horizon, &mask};
      engine.run(model::inference_mode::no_video, in, iopt, out);
      max_padding =
          std::max(max_padding, static_cast<double>((out.action.array() * (1 - mask.array())).abs().maxCoeff()));
      chunk = out.action;
      action_norm.unnormalize(chunk);
      q_hold = c.c20.joints.row(w.k).transpose();
      for (index_t j = 0; j < executed; ++j) {
        g1::body_sdk_from_action(chunk.row(j).cast<double>(), q_pred);
        q_true = c.c20.joints.row(w.k + 1 + j).transpose();
        forward_kinematics(g1, fk_true, q_true, fk_model.frames());
        add(model_err, q_pred, fk_pred, j);
        add(hold_err, q_hold, fk_hold, j);
      }
    }
  };
  evaluate(eval, model_err, hold_err);
  evaluate(seen, seen_model_err, seen_hold_err);
  const double eval_s = seconds_since(t_eval);

  std::printf(
      "\nheld-out evaluation: %zu chunks x %ld executed steps (%.0f Hz), %ld denoising steps, no_video; "
      "max |padded/invalid dim| = %g\n",
      eval.size(), long(executed), control_rate, o.denoise_steps, max_padding);
  std::printf("FK error: position of the %zu FK-loss links in the pelvis frame (G1 rev_1_0)\n", fk_link_count);
  std::printf("| %-34s | %16s | %19s | %18s |\n", "policy", "joint RMSE [rad]", "FK mean error [mm]",
              "FK RMS error [mm]");
  std::printf("|%s|%s|%s|%s|\n", std::string(36, '-').c_str(), std::string(18, '-').c_str(),
              std::string(21, '-').c_str(), std::string(20, '-').c_str());
  auto line = [&](const char* name, const error_sums& e) {
    std::printf("| %-34s | %16.4f | %19.1f | %18.1f |\n", name, std::sqrt(e.joint_sq / double(e.joint_n)),
                e.link_mm / double(e.link_n), std::sqrt(e.link_sq_mm / double(e.link_n)));
  };
  line("held out: MoT (this run)", model_err);
  line("held out: hold chunk-start pose", hold_err);
  line("seen in training: MoT", seen_model_err);
  line("seen in training: hold pose", seen_hold_err);
  std::printf("(\"seen in training\": %zu training windows, chunk starts every %ld steps, for comparison only)\n",
              seen.size(), long(4 * executed));
  std::printf("\nheld out, by executed step (joint RMSE [rad] / FK mean error [mm]):\n");
  std::printf("| %-34s |", "policy");
  for (int q = 0; q < 4; ++q) std::printf("     steps %2d-%-2d     |", q * 5 + 1, q * 5 + 5);
  std::printf("\n|%s|", std::string(36, '-').c_str());
  for (int q = 0; q < 4; ++q) std::printf("%s|", std::string(21, '-').c_str());
  std::printf("\n");
  auto quarters = [&](const char* name, const error_sums& e) {
    std::printf("| %-34s |", name);
    for (std::size_t q = 0; q < 4; ++q)
      std::printf(" %8.4f / %8.1f |", std::sqrt(e.joint_sq_q[q] / double(e.joint_n_q[q])),
                  e.link_mm_q[q] / double(e.link_n_q[q]));
    std::printf("\n");
  };
  quarters("held out: MoT (this run)", model_err);
  quarters("held out: hold chunk-start pose", hold_err);
  const bool beats = model_err.joint_sq < hold_err.joint_sq && model_err.link_mm < hold_err.link_mm;
  std::printf("\nverdict (held out): the model %s the hold-pose baseline on both metrics\n",
              beats ? "beats" : "does NOT beat");

#if defined(WBWAM_HAS_JSON)
  if (!o.out_dir.empty()) {
    model::checkpoint_info info;
    info.layout = "g1_wuji";
    info.action_stats = action_stats;
    const std::string path = o.out_dir + "/g1_motion_policy.safetensors";
    model::save_checkpoint(path, reg, net, info);
    save_stats_json(o.out_dir + "/state_stats.json", state_stats);
    std::printf("saved %s (+ state_stats.json)\n", path.c_str());
  }
#else
  if (!o.out_dir.empty()) std::printf("--out ignored: built without nlohmann-json (wbwam::json)\n");
#endif
  std::printf("time: training %.1f s, evaluation %.1f s, total %.1f s\n", train_s, eval_s, seconds_since(t_start));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const options o = parse_options(argc, argv);
    return run(o);
  } catch (const wbwam::error& e) {
    std::fprintf(stderr, "g1_motion_policy: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {  // std::bad_alloc, std::filesystem::filesystem_error, ...
    std::fprintf(stderr, "g1_motion_policy: unexpected error: %s\n", e.what());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "g1_motion_policy: unexpected error (not a std::exception)\n");
    return 1;
  }
}
