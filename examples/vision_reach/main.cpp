// SPDX-License-Identifier: BSD-3-Clause
// The vision reach tasks end to end (docs/vision.md "Training and evaluation"):
//   1. demonstrations of "touch the red ball with the left / right hand" (vision/reach_task.hpp):
//      video + body + hand (training placements, seed S), video + hand (body and root masked, seed
//      S + 1), and the shipped G1 clips as text + body — the Stage I mixture 3 : 1 : 1;
//   2. one Stage I run of the trainer with the frozen patch encoder (trainer_options::video_encoder);
//   3. on held-out placements (seed S + 1000), one window per placement at row 0 (the ball visible in
//      frame 0, the reach ends at row 28 < 32): the chunk of each inference mode — first_frame (the
//      deployment default), no_video (text + proprio only), idm — and the distance of the touching
//      hand's frame to the ball at the chunk's last row; success at 50 mm; written to
//      <out>/evaluation.json ("reach" section) and printed;
//   4. rollout strips (video_rollout mode) for a few held-out windows: the truth's 3 latent frames
//      decoded (top) above the predicted ones (bottom), <out>/rollout_<i>.png, with the latent MSE
//      and PSNR of the decoded frames against copying the first frame.
// Usage: vision_reach [out_dir] [steps] [train_demos] [held_out] [seed] [latent_channels] [video|novideo]
// (latent_channels 192 = 8·8·3: the 8 × 8 patch encoder is lossless; "novideo" trains without frames:
// a text + proprio policy, evaluated in no_video mode only).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "wbwam/data/importers.hpp"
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
  const std::string out = argc > 1 ? argv[1] : "vision_reach_out";
  const long steps = argc > 2 ? std::atol(argv[2]) : 1500;
  const std::size_t n_train = argc > 3 ? std::size_t(std::atol(argv[3])) : 96;
  const std::size_t n_held = argc > 4 ? std::size_t(std::atol(argv[4])) : 40;
  const std::uint64_t seed = argc > 5 ? std::strtoull(argv[5], nullptr, 10) : 1;
  const long latent = argc > 6 ? std::atol(argv[6]) : 192;
  const bool use_video = !(argc > 7 && std::string(argv[7]) == "novideo");
  try {
    std::filesystem::create_directories(out);
    const auto t0 = std::chrono::steady_clock::now();
    // 1. Data.
    vision::reach_task_options ro;
    const auto train_demos = vision::generate_reach_demos(n_train, seed, "reach/", "video_body_hand", ro);
    const auto hand_demos = vision::generate_reach_demos(n_train / 3, seed + 1, "reach_hand/", "video_hand", ro);
    const auto held = vision::generate_reach_demos(n_held, seed + 1000, "held/", "video_body_hand", ro);
    std::vector<data::episode> episodes;
    for (const auto& d : train_demos) episodes.push_back(d.episode);
    for (const auto& d : hand_demos) episodes.push_back(d.episode);
    for (auto& e : data::import_g1_clips(std::string(WBWAM_DATA_DIR) + "/g1_motions")) episodes.push_back(std::move(e));
    const double gen_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("data: %zu video_body_hand + %zu video_hand reach demos, %zu text_body clips (%.1f s); %zu held out\n",
                train_demos.size(), hand_demos.size(), episodes.size() - train_demos.size() - hand_demos.size(),
                gen_s, held.size());

    // 2. Stage I training with video.
    train::stage_config cfg = train::reference_stage_config(train::stage_kind::pretrain);  // 3:1:1 sources
    cfg.steps = steps;
    cfg.batch_size = 16;
    cfg.seed = seed;
    cfg.checkpoint_interval = 0;
    cfg.log_interval = std::max(1L, steps / 10);
    cfg.optimizer.lr = 1e-3;
    model::mot_config m = model::mot_config_for<g1_wuji_layout>();
    m.video_dim = 64;
    m.video_ffn = 128;
    m.action_dim = 64;
    m.action_ffn = 128;
    m.layers = 2;
    m.heads = 4;
    m.head_dim = 16;
    m.text_dim = 32;
    m.freq_dim = 64;
    m.latent_channels = latent;
    model::patch_encoder_config pc;
    pc.height = pc.width = ro.image_size;  // 32 × 32 frames, 8 × 8 patches: a 4 × 4 grid, 16 tokens per frame
    pc.patch = 8;
    pc.latent_channels = m.latent_channels;
    train::trainer_options opt;
    opt.window_stride = 4;  // frames at one per 4 rows
    if (use_video) opt.video_encoder = pc;
    opt.tokenizer = model::hashing_tokenizer{512, 8};
    train::trainer<Scalar> t(cfg, m, episodes, out + "/train", opt);
    const auto t1 = std::chrono::steady_clock::now();
    t.run(steps);
    const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    std::printf("trained %ld steps in %.1f s (%.1f ms/step)\n", steps, train_s, 1000.0 * train_s / double(steps));

    // 3. Held-out evaluation per mode.
    const model::patch_latent_encoder<Scalar> enc(pc);  // the trainer's (same config and seed), also for novideo
    const normalizer action_norm(t.action_stats()), state_norm(t.state_stats());
    std::size_t text_left = 0, text_right = 0;  // training episodes with each instruction
    for (std::size_t i = 0; i < episodes.size(); ++i) {
      if (episodes[i].text == vision::reach_instruction(vision::reach_hand::left)) text_left = i;
      if (episodes[i].text == vision::reach_instruction(vision::reach_hand::right)) text_right = i;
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
    using G1 = robots::g1<double>;
    const G1 g1m{};
    G1::data_type fk(g1m);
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
      Eigen::Matrix<double, 29, 1> q;
      g1::body_sdk_from_action(d.episode.rows.row(32).cast<double>(), q);
      forward_kinematics(g1m, fk, q);
      demo_d.push_back((frame_pose(g1m, fk, g1m.frame_id(vision::reach_frame(d.hand))).p - d.ball_root).norm());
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
        Eigen::Matrix<double, 29, 1> q;
        g1::body_sdk_from_action(chunk.row(data::action_horizon - 1).cast<double>(), q);
        forward_kinematics(g1m, fk, q);
        dist.push_back((frame_pose(g1m, fk, g1m.frame_id(vision::reach_frame(d.hand))).p - d.ball_root).norm());
      }
      table.reach.push_back(eval::summarize_reach(use_video ? std::string(name) : "no_video (trained without frames)",
                                                  task, dist, 50.0));
    }
    table.reach.push_back(eval::summarize_reach("demonstration", task, demo_d, 50.0));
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
      std::vector<std::uint8_t> strip(std::size_t(2 * H * 3 * W * 3), 0);  // 2 rows × 3 frames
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
        for (int row = 0; row < 2; ++row) {
          const mat& src = row == 0 ? truth_px : pred_px;
          for (index_t y = 0; y < H; ++y)
            for (index_t x = 0; x < W * 3; ++x) {
              const double v = std::round(127.5 * (double(src(y, x)) + 1.0));
              strip[std::size_t(((row * H + y) * (3 * W)) * 3 + f * W * 3 + x)] =
                  std::uint8_t(std::clamp(v, 0.0, 255.0));
            }
        }
      }
      const std::string path = out + "/rollout_" + std::to_string(i) + ".png";
      io::write_png(path, strip, int(3 * W), int(2 * H), 3);
      std::printf("%s\n", path.c_str());
    }
    const double k = double(std::max<std::size_t>(n_strips, 1) * 2);
    std::printf("video prediction over %zu held-out windows, latent frames 1-2: latent MSE model %.4f vs copy-first-frame "
                "%.4f; PSNR of decoded frames model %.2f dB vs copy %.2f dB\n",
                n_strips, mse_model / k, mse_copy / k, psnr_model / k, psnr_copy / k);
  } catch (const wbwam::error& e) {
    std::fprintf(stderr, "vision_reach: %s\n", e.what());
    return 1;
  }
  return 0;
}
