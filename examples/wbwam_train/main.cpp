// SPDX-License-Identifier: BSD-3-Clause
// wbwam_train: one WB-WAM training stage (train/trainer.hpp) on the shipped G1 clips (or a folder of
// clips in the same format), from a stage configuration (configs/*.yaml, docs/trainer.md) with
// single-key overrides, or resumed from a training checkpoint. Writes the checkpoints, the CSV log
// (train.csv) and the loss curves (loss.svg) into --out. Run with --help for the options.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "wbwam/data/importers.hpp"
#include "wbwam/train/trainer.hpp"
#if defined(WBWAM_HAS_MPI)
#include <memory>

#include "wbwam/train/mpi_communicator.hpp"
#endif

int main(int argc, char** argv) {
  using namespace wbwam;
  CLI::App app{"wbwam_train: one WB-WAM training stage (docs/trainer.md)"};
  app.option_defaults()->always_capture_default();
  std::string config_path, out_dir, resume, source, data_dir = std::string(WBWAM_DATA_DIR) + "/g1_motions";
  std::vector<std::string> overrides;
  long max_steps = -1;
  long action_dim = 64, layers = 2, heads = 2, head_dim = 16, text_dim = 64;
  auto* cfg_opt = app.add_option("--config", config_path, "stage configuration (YAML, e.g. configs/stage3_posttrain.yaml)")
                      ->check(CLI::ExistingFile);
  app.add_option("--out", out_dir, "output folder: checkpoints, train.csv, loss.svg")->required();
  auto* resume_opt = app.add_option("--resume", resume, "continue from this training checkpoint (its configuration and model)")
                         ->check(CLI::ExistingFile)
                         ->excludes(cfg_opt);
  auto* set_opt = app.add_option("--set", overrides, "override one configuration key, key=value (repeatable)")
                      ->excludes(resume_opt);
  (void)set_opt;
  app.add_option("--data", data_dir, "folder with clips.csv and the G1 clips");
  app.add_option("--source", source,
                 "source name of the imported clips (default: the configuration's only source, else text_body)");
  app.add_option("--steps", max_steps, "run at most this many steps now (-1: to the end of the stage)")
      ->check(CLI::Range(-1L, 1000000000L));
  app.add_option("--action-dim", action_dim, "action expert width (new runs)")->check(CLI::Range(1L, 4096L));
  app.add_option("--layers", layers, "MoT layers (new runs)")->check(CLI::Range(1L, 64L));
  app.add_option("--heads", heads, "attention heads (new runs)")->check(CLI::Range(1L, 64L));
  app.add_option("--head-dim", head_dim, "head width, >= 6 for the 3-D RoPE (new runs)")->check(CLI::Range(6L, 1024L));
  app.add_option("--text-dim", text_dim, "text embedding width (new runs)")->check(CLI::Range(1L, 4096L));
  bool proprio_to_actions = false;
  app.add_flag("--proprio-to-actions", proprio_to_actions,
               "also add the proprio embedding to every action token (new runs; docs/model.md)");
  std::string keys;
  for (const auto& k : train::config_keys()) keys += " " + k;
  app.footer("Keys for --set (dotted, value in YAML flow syntax, e.g. optimizer.lr=2e-4, sources={text_body: 1}):\n" +
             keys);
  CLI11_PARSE(app, argc, argv);
  // Data-parallel under mpirun (docs/trainer.md "Data-parallel training"): every rank runs this
  // command with the same arguments; rank 0 alone prints and writes. Without an MPI launch (or in a
  // build without MPI) one process; a build without MPI refuses to run as one of several.
  train::communicator_ref comm;
#if defined(WBWAM_HAS_MPI)
  std::unique_ptr<train::mpi_communicator> mpi;
  if (train::mpi_communicator::launched()) {
    mpi = std::make_unique<train::mpi_communicator>(&argc, &argv);
    comm = *mpi;
  }
#endif
  const bool rank0 = comm.rank() == 0;
  try {
    WBWAM_CHECK(!config_path.empty() || !resume.empty(), "wbwam_train: expected --config FILE.yaml or --resume CKPT");
    train::stage_config config;
    if (resume.empty()) {
      config = train::load_stage_config(config_path);
      train::apply_overrides(config, overrides);
    } else {
      config = train::read_training_checkpoint_info(io::safetensors_file::read(resume), g1_wuji_layout::name).config;
    }
    data::g1_clip_import_options imp;
    imp.source = !source.empty() ? source : config.sources.size() == 1 ? config.sources.begin()->first : "text_body";
    std::vector<data::episode> episodes = data::import_g1_clips(data_dir, imp);
    if (rank0)
      std::printf("data: %zu clips from %s as source '%s'\n", episodes.size(), data_dir.c_str(), imp.source.c_str());
    model::mot_config m = model::mot_config_for<g1_wuji_layout>();
    m.video_dim = 16;  // no video yet: the video expert never runs; kept small
    m.video_ffn = 32;
    m.latent_channels = 4;
    m.action_dim = action_dim;
    m.action_ffn = 4 * action_dim;
    m.layers = layers;
    m.heads = heads;
    m.head_dim = head_dim;
    m.text_dim = text_dim;
    m.freq_dim = 64;
    m.proprio_to_actions = proprio_to_actions;
    const auto run = [&](train::trainer<float>& t) {
      if (!rank0) {
        t.run(max_steps < 0 ? t.total_steps() : max_steps);
        return;
      }
      std::printf("stage %s: step %ld of %ld, batch %d, %ld parameters\n", std::string(to_string(config.stage)).c_str(),
                  t.step_count(), t.total_steps(), config.batch_size, static_cast<long>(t.parameters().numel()));
      t.run(max_steps < 0 ? t.total_steps() : max_steps);
      std::printf("done at step %ld; checkpoints, train.csv%s in %s\n", t.step_count(),
                  t.step_count() == t.total_steps() ? ", loss.svg" : "", t.out_dir().c_str());
    };
    train::trainer_options o;
    o.data_parallel = comm;
    if (resume.empty()) {
      train::trainer<float> t(config, m, std::move(episodes), out_dir, o);
      run(t);
    } else {
      train::trainer<float> t(train::trainer<float>::resume_from{resume}, std::move(episodes), out_dir, o);
      run(t);
    }
  } catch (const train::data_parallel_error& e) {  // raised on every rank together: each may exit
    if (rank0) std::fprintf(stderr, "wbwam_train: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    // One rank's error while the others may wait in a collective: stop them all, naming this rank.
    if (comm.size() > 1) comm.abort("wbwam_train: rank " + std::to_string(comm.rank()) + ": " + e.what());
    std::fprintf(stderr, "wbwam_train: %s\n", e.what());
    return 1;
  }
  return 0;
}
