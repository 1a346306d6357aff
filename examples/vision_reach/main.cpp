// SPDX-License-Identifier: BSD-3-Clause
// The vision reach tasks end to end (docs/vision.md "Training and evaluation"):
//   1. demonstrations of "touch the red ball with the left / right hand" (vision/reach_task.hpp):
//      video + body + hand (training placements, seed S); with a Stage I also video + hand (body and
//      root masked, seed S + 1) and the shipped G1 clips as text + body — the 3 : 1 : 1 mixture;
//   2. optionally `pretrain` Stage I steps on that mixture, then the reach post-training stage
//      (`post` steps, the posttrain preset with its FK term) on the video + body + hand reach
//      demonstrations alone, started from the Stage I weights (trainer::initialize_from) when there
//      was a Stage I, with the frozen patch encoder (trainer_options::video_encoder);
//   3. on held-out placements (seed S + 1000), one window per placement at row 0 (the ball visible in
//      frame 0, the reach ends at row 28 < 32): the chunk of each inference mode — first_frame (the
//      deployment default), no_video (text + proprio only), idm — and the distance of the touching
//      hand's frame to the ball at the chunk's last row (vision::reach_distance); success at 50 mm;
//      beside the demonstration itself and two blind baselines from the training placements
//      (eval::instruction_mean: the mean reach per hand; eval::nearest_neighbour by instruction);
//      written to <out>/evaluation.json ("reach" section) and printed;
//   4. rollout strips (video_rollout mode) for a few held-out windows: the rendered frames 0, 4, 8
//      (top), the truth's 3 latent frames decoded (middle) and the predicted ones (bottom),
//      <out>/rollout_<i>.png, with the latent MSE and PSNR of the decoded frames against copying the
//      first frame.
// Usage: vision_reach [out_dir] [--pretrain 0] [--post 10000] [--demos 1024] [--held 40] [--seed 1]
//   [--latent 48] [--width 64] [--threads 1] [--stride 4] [--batch 16] [--lr 1e-3] [--video 1]
// (the defaults are the documented preset; `--help` lists them; latent 192 = 8·8·3: the 8 × 8 patch
// encoder is lossless; --video 0 trains without frames: a text + proprio policy, evaluated in
// no_video mode only).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "wbwam/data/importers.hpp"
#include "wbwam/eval/baselines.hpp"
#include "wbwam/eval/evaluation_json.hpp"
#include "wbwam/io/png.hpp"
#include "wbwam/model/inference.hpp"
#include "wbwam/train/trainer.hpp"
#include "wbwam/vision/reach_task.hpp"

namespace {

using namespace wbwam;
using Scalar = float;
using mat = nn::matrix<Scalar>;

double psnr(const mat& a, const mat& b) {  // frames in [−1, 1]: peak-to-peak 2
  const double mse = (a - b).squaredNorm() / static_cast<double>(a.size());
  return mse > 0 ? 10.0 * std::log10(4.0 / mse) : 99.0;
}

}  // namespace

int main(int argc, char** argv) {
  // Defaults: the documented preset (README.md).
  std::string out = "vision_reach_out";
  long pre_steps = 0, post_steps = 10000, latent = 48, width = 64, threads = 1, stride = 4, batch = 16;
  std::size_t n_train = 1024, n_held = 40;
  std::uint64_t seed = 1;
  double lr = 1e-3;
  int video = 1;
  CLI::App app{"vision_reach: the vision reach tasks end to end (docs/vision.md); writes <out>/evaluation.json and "
               "rollout strips"};
  app.option_defaults()->always_capture_default();
  app.add_option("out", out, "output folder");
  app.add_option("--pretrain", pre_steps, "Stage I steps on the 3:1:1 mixture (0: none)")->check(CLI::Range(0L, 10000000L));
  app.add_option("--post", post_steps, "reach post-training steps")->check(CLI::Range(0L, 10000000L));
  app.add_option("--demos", n_train, "training placements")->check(CLI::Range(std::size_t(1), std::size_t(1000000)));
  app.add_option("--held", n_held, "held-out placements (seed + 1000)")
      ->check(CLI::Range(std::size_t(1), std::size_t(100000)));
  app.add_option("--seed", seed, "seed of the training placements and of the training");
  app.add_option("--latent", latent, "latent channels of the patch encoder (192 = 8*8*3: lossless)")
      ->check(CLI::Range(1L, 4096L));
  app.add_option("--width", width, "video and action expert width")->check(CLI::Range(8L, 1024L));
  app.add_option("--threads", threads, "training threads (0: all cores)")->check(CLI::Range(0L, 256L));
  app.add_option("--stride", stride, "window stride of the post-training stage")->check(CLI::Range(1L, 64L));
  app.add_option("--batch", batch, "batch size of both stages")->check(CLI::Range(1L, 4096L));
  app.add_option("--lr", lr, "post-training learning rate")->check(CLI::Range(1e-8, 1.0));
  app.add_option("--video", video, "1: train with the frames; 0: a text + proprio policy, evaluated in no_video mode")
      ->check(CLI::IsMember({0, 1}));
  CLI11_PARSE(app, argc, argv);
  const bool use_video = video == 1;
  try {
    std::filesystem::create_directories(out);
    const auto t0 = std::chrono::steady_clock::now();
    // 1. Data.
    vision::reach_task_options ro;
    const auto train_demos = vision::generate_reach_demos(n_train, seed, "reach/", "video_body_hand", ro);
    const auto hand_demos = vision::generate_reach_demos(pre_steps > 0 ? n_train / 3 : 0, seed + 1, "reach_hand/", "video_hand", ro);
    const auto held = vision::generate_reach_demos(n_held, seed + 1000, "held/", "video_body_hand", ro);
    std::vector<data::episode> episodes;
    for (const auto& d : train_demos) episodes.push_back(d.episode);
    for (const auto& d : hand_demos) episodes.push_back(d.episode);
    if (pre_steps > 0)
      for (auto& e : data::import_g1_clips(std::string(WBWAM_DATA_DIR) + "/g1_motions")) episodes.push_back(std::move(e));
    const double gen_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("data: %zu video_body_hand + %zu video_hand reach demos, %zu text_body clips (%.1f s); %zu held out\n",
                train_demos.size(), hand_demos.size(), episodes.size() - train_demos.size() - hand_demos.size(),
                gen_s, held.size());

    // 2. Stage I (the 3 : 1 : 1 mixture, `pretrain` steps, optional), then the reach post-training
    //    stage (`post` steps) on the video + body + hand reach demonstrations alone, started from the
    //    Stage I weights (trainer::initialize_from) when there was a Stage I.
    model::mot_config m = model::mot_config_for<g1_wuji_layout>();
    m.video_dim = width;
    m.video_ffn = 2 * width;
    m.action_dim = width;
    m.action_ffn = 2 * width;
    m.layers = 2;
    m.heads = 4;
    m.head_dim = width / 4;
    m.text_dim = 32;
    m.freq_dim = 64;
    m.latent_channels = latent;
    model::patch_encoder_config pc;
    pc.height = pc.width = ro.image_size;  // 32 × 32 frames, 8 × 8 patches: a 4 × 4 grid, 16 tokens per frame
    pc.patch = 8;
    pc.latent_channels = m.latent_channels;
    train::trainer_options opt;
    opt.window_stride = stride;  // a multiple of the frames' one per 4 rows
    if (use_video) opt.video_encoder = pc;
    opt.tokenizer = model::hashing_tokenizer{512, 8};
    opt.threads = unsigned(threads);
    std::string init_checkpoint;
    double pre_s = 0;
    if (pre_steps > 0) {
      train::stage_config cfg = train::reference_stage_config(train::stage_kind::pretrain);  // 3:1:1 sources
      cfg.steps = pre_steps;
      cfg.batch_size = int(batch);
      cfg.seed = seed;
      cfg.checkpoint_interval = 0;
      cfg.log_interval = std::max(1L, pre_steps / 10);
      cfg.optimizer.lr = lr;
      train::trainer<Scalar> t1(cfg, m, episodes, out + "/stage1", opt);
      const auto ts = std::chrono::steady_clock::now();
      t1.run(pre_steps);
      pre_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
      init_checkpoint = t1.checkpoint_path(pre_steps);
      std::printf("stage I: %ld steps in %.1f s (%.1f ms/step)\n", pre_steps, pre_s, 1000.0 * pre_s / double(pre_steps));
    }
    std::vector<data::episode> reach_episodes;
    for (const auto& d : train_demos) reach_episodes.push_back(d.episode);
    train::stage_config pcfg = train::reference_stage_config(train::stage_kind::posttrain);  // FK term on
    pcfg.sources = {{"video_body_hand", 1.0}};
    pcfg.steps = post_steps;
    pcfg.batch_size = int(batch);
    pcfg.seed = seed + 100;
    pcfg.checkpoint_interval = 0;
    pcfg.log_interval = std::max(1L, post_steps / 20);
    pcfg.eval.interval = 0;
    pcfg.optimizer.lr = lr;
    std::optional<train::trainer<Scalar>> tp;
    if (init_checkpoint.empty())
      tp.emplace(pcfg, m, reach_episodes, out + "/reach", opt);
    else
      tp.emplace(train::trainer<Scalar>::initialize_from{init_checkpoint}, pcfg, m, reach_episodes, out + "/reach", opt);
    train::trainer<Scalar>& t = *tp;
    const auto t1 = std::chrono::steady_clock::now();
    t.run(post_steps);
    const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    std::printf("reach post-training: %ld steps in %.1f s (%.1f ms/step); stage I %.1f s\n", post_steps, train_s,
                1000.0 * train_s / double(std::max(1L, post_steps)), pre_s);

    // 3. Held-out evaluation per mode.
    const model::patch_latent_encoder<Scalar> enc(pc);  // the trainer's (same config and seed), also for novideo
    const normalizer action_norm(t.action_stats()), state_norm(t.state_stats());
    std::size_t text_left = 0, text_right = 0;  // training episodes with each instruction
    for (std::size_t i = 0; i < reach_episodes.size(); ++i) {
      if (reach_episodes[i].text == vision::reach_instruction(vision::reach_hand::left)) text_left = i;
      if (reach_episodes[i].text == vision::reach_instruction(vision::reach_hand::right)) text_right = i;
    }
    mat amask = mat::Zero(data::action_horizon, data::row_dim);
    amask.leftCols(index_t(g1_wuji_layout::semantic_dim)).setOnes();
    model::inference_engine<Scalar> engine(t.net());
    model::inference_options iopt;
    iopt.action_steps = 20;
    iopt.seed = 42;  // the reference deploys one fixed seed
    model::inference_result<Scalar> res;
    const model::video_grid grid = train::window_latent_grid(enc);
    const index_t tpf = enc.tokens_per_frame();
    mat lat(grid.tokens(), m.latent_channels), scratch, proprio(1, data::row_dim);
    const std::vector<std::pair<const char*, model::inference_mode>> modes{
        {"first_frame", model::inference_mode::first_frame},
        {"no_video", model::inference_mode::no_video},
        {"idm", model::inference_mode::idm}};
    eval::evaluation_table table;
    table.fk_model = "g1_29dof_rev_1_0";
    table.split = "held-out ball placements (seed " + std::to_string(seed + 1000) + "), window at row 0";
    const std::string task = "touch the red ball with the left/right hand: hand frame to ball centre at chunk row 32";
    std::vector<double> demo_d;
    for (const auto& d : held) {
      demo_d.push_back(vision::reach_distance(d, d.episode.rows.row(data::action_horizon).cast<double>()));
    }
    for (const auto& [name, mode] : modes) {
      if (!use_video && mode != model::inference_mode::no_video) continue;
      std::vector<double> dist;
      for (const auto& d : held) {
        const auto& e = d.episode;
        train::encode_window_video(enc, e, 0, scratch, lat);
        proprio = e.rows.row(0).cast<Scalar>();
        state_norm.normalize(proprio);
        for (index_t c = 0; c < data::row_dim; ++c)
          if (e.mask(0, c) == 0) proprio(0, c) = 0;
        const mat& text = t.text_embedding(d.hand == vision::reach_hand::left ? text_left : text_right);
        const model::inference_inputs<Scalar> in{lat.topRows(tpf), grid, text, proprio, data::action_horizon, &amask};
        engine.run(mode, in, iopt, res);
        mat chunk = res.action;
        action_norm.unnormalize(chunk);
        dist.push_back(vision::reach_distance(d, chunk.row(data::action_horizon - 1).cast<double>()));
      }
      table.reach.push_back(eval::summarize_reach(use_video ? std::string(name) : "no_video (trained without frames)",
                                                  task, dist, 50.0));
    }
    table.reach.push_back(eval::summarize_reach("demonstration", task, demo_d, 50.0));
    // Blind baselines from the training placements' row-0 windows: the mean reach per hand
    // (eval::instruction_mean) and the nearest neighbour by instruction and state (all row-0 states
    // are the default pose, so it returns the first training reach of that hand).
    std::vector<eval::demo_window> train_windows;
    for (const auto& d : train_demos) {
      eval::demo_window w;
      w.state = d.episode.rows.row(0).cast<double>();
      w.previous = w.state;
      w.future = d.episode.rows.middleRows(1, data::action_horizon).cast<double>();
      w.text = d.episode.text;
      train_windows.push_back(std::move(w));
    }
    const eval::instruction_mean blind_mean(train_windows, data::action_horizon);
    const eval::nearest_neighbour blind_nn(train_windows);
    for (int b = 0; b < 2; ++b) {
      std::vector<double> dist;
      for (std::size_t i = 0; i < held.size(); ++i) {
        const auto& d = held[i];
        const Eigen::RowVectorXd st = d.episode.rows.row(0).cast<double>();
        const eval::observation o{st, st, d.episode.text, i};
        const Eigen::MatrixXd chunk = b == 0 ? blind_mean(o) : blind_nn(o);
        dist.push_back(vision::reach_distance(d, chunk.row(data::action_horizon - 1)));
      }
      table.reach.push_back(eval::summarize_reach(b == 0 ? "blind: mean reach per hand (instruction_mean)"
                                                         : "blind: nearest neighbour by instruction",
                                                  task, dist, 50.0));
    }
    eval::write_evaluation_json(out + "/evaluation.json", table);
    std::printf("\n| mode | windows | mean distance [mm] | median [mm] | max [mm] | success (<= 50 mm) |\n|---|---|---|---|---|---|\n");
    for (const auto& r : table.reach)
      std::printf("| %s | %ld | %.1f | %.1f | %.1f | %.3f (%ld) |\n", r.mode.c_str(), long(r.windows), r.mean_distance_mm,
                  r.median_distance_mm, r.max_distance_mm, r.success_rate, long(r.successes));

    // 4. Rollout strips and the video prediction error against copying the first frame.
    const index_t H = pc.height, W = pc.width;
    double mse_model = 0, mse_copy = 0, psnr_model = 0, psnr_copy = 0;
    const std::size_t n_strips = use_video ? std::min<std::size_t>(4, held.size()) : 0;
    mat truth_px(H, W * 3), pred_px(H, W * 3), copy_px(H, W * 3);
    for (std::size_t i = 0; i < n_strips; ++i) {
      const auto& d = held[i];
      train::encode_window_video(enc, d.episode, 0, scratch, lat);
      proprio = d.episode.rows.row(0).cast<Scalar>();
      state_norm.normalize(proprio);
      const mat& text = t.text_embedding(d.hand == vision::reach_hand::left ? text_left : text_right);
      engine.run(model::inference_mode::video_rollout, {lat.topRows(tpf), grid, text, proprio, data::action_horizon, &amask},
                 iopt, res);
      // 3 rows × 3 columns: the rendered frames 0, 4, 8 (rows 0, 16, 32: the last frame of each
      // latent frame's group), the truth's latent frames decoded, the predicted ones decoded.
      std::vector<std::uint8_t> strip(std::size_t(3 * H * 3 * W * 3), 0);
      const auto& v = d.episode.video;
      for (index_t f = 0; f < grid.frames; ++f)
        for (index_t y = 0; y < H; ++y)
          for (index_t x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c)
              strip[std::size_t((y * (3 * W) + f * W + x) * 3 + c)] =
                  v.pixels[std::size_t((((4 * f) * H + y) * W + x) * 3 + c)];
      enc.decode_frame(lat.topRows(tpf), copy_px);
      for (index_t f = 0; f < grid.frames; ++f) {
        enc.decode_frame(lat.middleRows(f * tpf, tpf), truth_px);
        enc.decode_frame(res.video.middleRows(f * tpf, tpf), pred_px);
        if (f >= 1) {
          const auto n = double(tpf * m.latent_channels);
          mse_model += (res.video.middleRows(f * tpf, tpf) - lat.middleRows(f * tpf, tpf)).squaredNorm() / n;
          mse_copy += (lat.topRows(tpf) - lat.middleRows(f * tpf, tpf)).squaredNorm() / n;
          psnr_model += psnr(pred_px, truth_px);
          psnr_copy += psnr(copy_px, truth_px);
        }
        for (int row = 1; row < 3; ++row) {
          const mat& src = row == 1 ? truth_px : pred_px;
          for (index_t y = 0; y < H; ++y)
            for (index_t x = 0; x < W * 3; ++x) {
              const double px = std::round(127.5 * (double(src(y, x)) + 1.0));
              strip[std::size_t(((row * H + y) * (3 * W)) * 3 + f * W * 3 + x)] =
                  std::uint8_t(std::clamp(px, 0.0, 255.0));
            }
        }
      }
      const std::string path = out + "/rollout_" + std::to_string(i) + ".png";
      io::write_png(path, strip, int(3 * W), int(3 * H), 3);
      std::printf("%s\n", path.c_str());
    }
    const double k = double(std::max<std::size_t>(n_strips, 1) * 2);
    if (n_strips > 0)
      std::printf("video prediction over %zu held-out windows, latent frames 1-2: latent MSE model %.4f vs copy-first-frame "
                "%.4f; PSNR of decoded frames model %.2f dB vs copy %.2f dB\n",
                n_strips, mse_model / k, mse_copy / k, psnr_model / k, psnr_copy / k);
  } catch (const wbwam::error& e) {
    std::fprintf(stderr, "vision_reach: %s\n", e.what());
    return 1;
  }
  return 0;
}
