// SPDX-License-Identifier: BSD-3-Clause
// Video rollout of a (randomly initialised) miniature MoT: a synthetic 28×28 RGB frame is encoded
// by the frozen patch encoder, video and actions are integrated in lock-step with frame 0 re-pinned,
// and every predicted latent frame is decoded and written as frame_<k>.png.
// Usage: video_rollout [output_dir] [frames] [steps]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "wbwam/io/png.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/inference.hpp"

int main(int argc, char** argv) {
  using namespace wbwam;
  using namespace wbwam::model;
  const std::string dir = argc > 1 ? argv[1] : ".";
  const index_t frames = argc > 2 ? std::atoi(argv[2]) : 3;
  const std::size_t steps = argc > 3 ? static_cast<std::size_t>(std::atoi(argv[3])) : 10;
  try {
    const patch_latent_encoder<float> enc(patch_encoder_config{});  // 28×28 RGB, 4×4 tiles → 7×7×48
    mot_config cfg;
    cfg.video_dim = 64;
    cfg.video_ffn = 128;
    cfg.action_dim = 32;
    cfg.action_ffn = 64;
    cfg.heads = 2;
    cfg.head_dim = 16;
    cfg.layers = 2;
    cfg.text_dim = 32;
    nn::parameter_registry<float> reg;
    const mot<float> net(reg, cfg);
    pcg32 g(1);
    net.init_default(g);
    const embedding_text_encoder<float> text_enc(reg, hashing_tokenizer{512, 8}, cfg.text_dim);
    text_enc.init_default(g);
    // A synthetic frame: a red-green gradient with a blue square.
    matrix<float> frame(28, 28 * 3);
    for (index_t y = 0; y < 28; ++y)
      for (index_t x = 0; x < 28; ++x) {
        frame(y, 3 * x) = static_cast<float>(x) / 27.0f;
        frame(y, 3 * x + 1) = static_cast<float>(y) / 27.0f;
        frame(y, 3 * x + 2) = (x > 9 && x < 18 && y > 9 && y < 18) ? 1.0f : 0.0f;
      }
    matrix<float> frame0(enc.tokens_per_frame(), 48), text, proprio = matrix<float>::Zero(1, cfg.proprio_dim);
    enc.encode_frame(frame, frame0);
    text_enc.encode("pick up the blue block", text);
    inference_engine<float> eng(net);
    inference_options opt;
    opt.action_steps = steps;
    inference_result<float> r;
    eng.run(inference_mode::video_rollout, {frame0, enc.grid(frames), text, proprio, 32}, opt, r);
    matrix<float> pixels(frames * 28, 28 * 3);
    enc.decode_video(r.video, pixels);
    for (index_t k = 0; k < frames; ++k) {
      const std::string path = dir + "/frame_" + std::to_string(k) + ".png";
      io::write_png(path, io::to_pixels8(pixels.middleRows(k * 28, 28)), 28, 28, 3);
      std::printf("%s\n", path.c_str());
    }
    std::printf("action chunk [%ld, %ld], |a|_max = %.4f\n", static_cast<long>(r.action.rows()),
                static_cast<long>(r.action.cols()), static_cast<double>(r.action.cwiseAbs().maxCoeff()));
  } catch (const wbwam::error& e) {
    std::fprintf(stderr, "video_rollout: %s\n", e.what());
    return 1;
  }
  return 0;
}
