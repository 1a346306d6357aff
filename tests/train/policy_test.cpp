// SPDX-License-Identifier: BSD-3-Clause
// Stage-to-stage initialisation of the trainer (trainer::initialize_from) and the trained policy
// (train/policy.hpp) on the tiny MoT: the initialised weights are the checkpoint's tensors bit for
// bit, the stats are the new stage's (or kept), wrong checkpoints are refused by name; the policy's
// chunk equals the chunk of the pieces assembled by hand (normalise the state, embed the text, run
// the cached engine, un-normalise, add the state back on relative dims), and it is an
// eval::SeededChunkPredictor.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <tuple>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "error_of.hpp"
#include "tiny_episodes.hpp"
#include "tiny_mot.hpp"
#include "wbwam/eval/episode_windows.hpp"
#include "wbwam/eval/evaluate.hpp"
#include "wbwam/train/policy.hpp"
#include "wbwam/train/trainer.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;
namespace fs = std::filesystem;

static_assert(eval::SeededChunkPredictor<train::policy<float>>);

// tests/train/tiny_episodes.hpp, of another phase and amplitude for a second stage.
std::vector<data::episode> tiny_episodes(double phase = 0.0, double amplitude = 0.3) {
  return test::tiny_episodes({.phase = phase, .amplitude = amplitude});
}

model::mot_config tiny_model() {
  model::mot_config c = wbwam::test::tiny_mot_config(96);
  c.proprio_dim = 96;
  return c;
}

train::stage_config tiny_config(long steps, bool fk, const std::string& representation = "absolute") {
  train::stage_config c = train::reference_stage_config(train::stage_kind::posttrain);
  c.steps = steps;
  c.batch_size = 4;
  c.checkpoint_interval = 0;
  c.log_interval = 1000;
  c.optimizer.lr = 3e-3;
  c.fk_loss.enabled = fk;
  c.sources = {{"robot", 1.0}};
  c.actions.representation = representation;
  return c;
}

train::trainer_options quiet() {
  train::trainer_options o;
  o.progress = nullptr;
  return o;
}

std::string fresh_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("wbwam_policy_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p.string();
}

bool bitwise_equal(const nn::matrix<float>& a, const nn::matrix<float>& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())) == 0;
}

// A tensor of a checkpoint read straight from the file (not through the loaders under test).
nn::matrix<float> tensor_of(const io::safetensors_file& f, const std::string& name, index_t rows, index_t cols) {
  nn::matrix<float> m(rows, cols);
  const auto& t = f.tensor(name);
  f.copy_values(t, m.data());
  return m;
}

bool stats_equal(const normalization_stats& a, const normalization_stats& b) {
  return a.q01 == b.q01 && a.q99 == b.q99 && a.mean == b.mean && a.std == b.std && a.min == b.min && a.max == b.max;
}

TEST(StageInit, WeightsAreTheCheckpointsBitForBitWithAFreshOptimiser) {
  const std::string da = fresh_dir("init_a"), db = fresh_dir("init_b");
  train::trainer<float> a(tiny_config(4, false), tiny_model(), tiny_episodes(), da, quiet());
  a.run(4);
  const std::string ckpt = a.checkpoint_path(4);
  // Stage III after "Stage II": another configuration (FK on, another lr and length) and other episodes.
  auto next = tiny_config(6, true);
  next.optimizer.lr = 1e-3;
  next.seed = 7;
  train::trainer<float> b(train::trainer<float>::initialize_from{ckpt}, next, tiny_model(), tiny_episodes(0.5, 0.2),
                          db, quiet());
  EXPECT_EQ(b.step_count(), 0);
  EXPECT_EQ(b.total_steps(), 6);
  EXPECT_EQ(b.config(), next);
  const io::safetensors_file file = io::safetensors_file::read(ckpt);
  ASSERT_EQ(b.parameters().size(), a.parameters().size());
  for (const auto& p : b.parameters())
    EXPECT_TRUE(bitwise_equal(p.value, tensor_of(file, p.name, p.value.rows(), p.value.cols()))) << p.name;
  // The stats are the new stage's (a fresh trainer on the same episodes computes the same), not the file's.
  train::trainer<float> fresh(next, tiny_model(), tiny_episodes(0.5, 0.2), fresh_dir("init_fresh"), quiet());
  EXPECT_TRUE(stats_equal(b.action_stats(), fresh.action_stats()));
  EXPECT_TRUE(stats_equal(b.state_stats(), fresh.state_stats()));
  EXPECT_FALSE(stats_equal(b.action_stats(), a.action_stats()));
  // The optimiser starts fresh: b's checkpoint after its first step records one AdamW step.
  b.step();
  b.save_checkpoint(db + "/one.safetensors");
  const auto info = train::read_training_checkpoint_info(io::safetensors_file::read(db + "/one.safetensors"), "g1_wuji");
  EXPECT_EQ(info.adamw_steps, 1);
  EXPECT_EQ(info.step, 1);
  // keep_stats: the checkpoint's stats.
  train::trainer<float> k(train::trainer<float>::initialize_from{ckpt, true}, next, tiny_model(),
                          tiny_episodes(0.5, 0.2), fresh_dir("init_k"), quiet());
  EXPECT_TRUE(stats_equal(k.action_stats(), a.action_stats()));
  EXPECT_TRUE(stats_equal(k.state_stats(), a.state_stats()));
}

TEST(StageInit, RefusesAnotherModelSizeLayoutOrRepresentationOfKeptStats) {
  const std::string d = fresh_dir("init_refuse");
  train::trainer<float> a(tiny_config(2, false), tiny_model(), tiny_episodes(), d, quiet());
  a.run(2);
  const std::string ckpt = a.checkpoint_path(2);
  model::mot_config bigger = tiny_model();
  bigger.action_dim = 12;
  bigger.action_ffn = 9;
  std::string msg = error_of([&] {
    train::trainer<float> b(train::trainer<float>::initialize_from{ckpt}, tiny_config(2, false), bigger,
                            tiny_episodes(), fresh_dir("init_r1"), quiet());
  });
  EXPECT_NE(msg.find("model config mismatch in 'action_dim'"), std::string::npos) << msg;
  // Another layout, renamed in the header as in trainer_test.
  std::ifstream in(ckpt, std::ios::binary);
  std::vector<char> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const std::string header(bytes.begin(), bytes.begin() + static_cast<long>(std::min<std::size_t>(bytes.size(), 1 << 20)));
  for (std::size_t at = header.find("\"g1_wuji\""); at != std::string::npos; at = header.find("\"g1_wuji\"", at + 1))
    bytes[at + 7] = 'X';
  const std::string other = d + "/other_layout.safetensors";
  std::ofstream(other, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  msg = error_of([&] {
    train::trainer<float> b(train::trainer<float>::initialize_from{other}, tiny_config(2, false), tiny_model(),
                            tiny_episodes(), fresh_dir("init_r2"), quiet());
  });
  EXPECT_NE(msg.find("the file was made for layout 'g1_wujX'"), std::string::npos) << msg;
  msg = error_of([&] { train::policy<float> p(other); });
  EXPECT_NE(msg.find("the file was made for layout 'g1_wujX'"), std::string::npos) << msg;
  // Kept stats of another representation would normalize the wrong quantity.
  msg = error_of([&] {
    train::trainer<float> b(train::trainer<float>::initialize_from{ckpt, true}, tiny_config(2, false, "relative"),
                            tiny_model(), tiny_episodes(), fresh_dir("init_r3"), quiet());
  });
  EXPECT_NE(msg.find("keep_stats: its stats are of action representation 'absolute', the stage's is 'relative'"),
            std::string::npos)
      << msg;
  // Recomputed stats: another representation is fine.
  EXPECT_NO_THROW(train::trainer<float>(train::trainer<float>::initialize_from{ckpt}, tiny_config(2, false, "relative"),
                                        tiny_model(), tiny_episodes(), fresh_dir("init_r4"), quiet()));
}

// The chunk of the pieces by hand: the trainer's own network and stats, the text embedding read from
// the file, the engine, un-normalise, then the state back on the relative dims.
Eigen::MatrixXd hand_chunk(const train::trainer<float>& t, const io::safetensors_file& file,
                           const Eigen::RowVectorXd& state, const std::string& text, std::uint64_t seed) {
  const index_t w = 96;
  nn::matrix<float> mask = nn::matrix<float>::Zero(32, w), proprio = nn::matrix<float>::Zero(1, w);
  mask.leftCols(72).setOnes();  // the episodes' valid dims
  for (index_t d = 0; d < 72; ++d) proprio(0, d) = static_cast<float>(state(d));
  normalizer(t.state_stats()).normalize(proprio);
  proprio.rightCols(w - 72).setZero();
  const model::hashing_tokenizer tok{512, 8};  // trainer_options' default
  const nn::matrix<float> table = tensor_of(file, "text_encoder.embedding", tok.vocab, t.net().config().text_dim);
  std::vector<std::int32_t> ids;
  tok.tokenize(text, ids);
  nn::matrix<float> emb(tok.max_tokens, t.net().config().text_dim);
  for (index_t i = 0; i < tok.max_tokens; ++i) emb.row(i) = table.row(ids[static_cast<std::size_t>(i)]);
  model::inference_engine<float> engine(t.net());
  const nn::matrix<float> frame0 = nn::matrix<float>::Zero(1, t.net().config().latent_channels);
  const model::inference_inputs<float> in{frame0, model::video_grid{2, 1, 1}, emb, proprio, 32, &mask};
  model::inference_options o;
  o.action_steps = 20;
  o.action_shift = 5.0;
  o.seed = seed;
  model::inference_result<float> out;
  engine.run(model::inference_mode::no_video, in, o, out);
  normalizer(t.action_stats()).unnormalize(out.action);
  Eigen::MatrixXd chunk = out.action.cast<double>();
  for (const data::dim_range& r : t.representation().relative_ranges())
    for (index_t d = r.first; d < r.last; ++d) chunk.col(d).array() += state(d);
  return chunk;
}

class PolicyHandAssembly : public ::testing::TestWithParam<std::string> {};

TEST_P(PolicyHandAssembly, EqualsThePiecesRunByHand) {
  // "<representation>" or "<representation>+proprio" (mot_config::proprio_to_actions)
  const std::string param = GetParam();
  const bool proprio = param.ends_with("+proprio");
  const std::string rep = proprio ? param.substr(0, param.size() - 8) : param;
  const auto episodes = tiny_episodes();
  model::mot_config mc = tiny_model();
  mc.proprio_to_actions = proprio;
  train::trainer<float> t(tiny_config(5, true, rep), mc, episodes, fresh_dir("hand_" + rep + (proprio ? "_p" : "")),
                          quiet());
  t.run(5);
  const std::string ckpt = t.checkpoint_path(5);
  train::policy<float> p(ckpt);
  EXPECT_EQ(p.representation().name(), rep);
  EXPECT_EQ(p.model_config().proprio_to_actions, proprio);  // stored in the checkpoint's model config
  EXPECT_EQ(p.horizon(), 32);
  // The masks from the stats: the 72 dims of the episodes, not the padding.
  EXPECT_EQ(p.action_mask().leftCols(72).minCoeff(), 1.0f);
  EXPECT_EQ(p.action_mask().rightCols(24).maxCoeff(), 0.0f);
  EXPECT_EQ(p.state_mask().leftCols(72).minCoeff(), 1.0f);
  const io::safetensors_file file = io::safetensors_file::read(ckpt);
  for (const auto& [e, k, seed] : {std::tuple{0, 3, 42ull}, std::tuple{2, 20, 7ull}, std::tuple{1, 40, 42ull}}) {
    Eigen::RowVectorXd state = episodes[std::size_t(e)].rows.row(k).cast<double>();
    state.tail(24).setConstant(0.25);  // the padding of the state row is masked, whatever it holds
    const Eigen::MatrixXd want = hand_chunk(t, file, state, episodes[std::size_t(e)].text, seed);
    const Eigen::MatrixXd got = p.predict(state, episodes[std::size_t(e)].text, seed);
    ASSERT_EQ(got.rows(), 32);
    ASSERT_EQ(got.cols(), 96);
    EXPECT_EQ((got - want).cwiseAbs().maxCoeff(), 0.0) << rep << " episode " << e << " k " << k;
    EXPECT_EQ(got.rightCols(24).cwiseAbs().maxCoeff(), 0.0);  // padding exactly 0
    // The same call again (cached text) and the eval interface give the same chunk.
    Eigen::MatrixXd again;
    p.predict(state, episodes[std::size_t(e)].text, seed, again);
    EXPECT_EQ(again, got);
    const Eigen::RowVectorXd prev = state;
    const eval::observation o{prev, state, episodes[std::size_t(e)].text, 0};
    EXPECT_EQ(p(o, seed), got);
  }
  // After the first call with a text, the chunk& call with that text allocates nothing.
  {
    const Eigen::RowVectorXd s = episodes[1].rows.row(7).cast<double>();
    Eigen::MatrixXd c;
    p.predict(s, "wave", 3, c);
    const long n = wbwam::test::allocations_during([&] { p.predict(s, "wave", 4, c); });
    EXPECT_EQ(n, 0) << rep;
  }
  // Another seed, another chunk.
  const Eigen::RowVectorXd s0 = episodes[0].rows.row(5).cast<double>();
  EXPECT_GT((p.predict(s0, "wave", 1) - p.predict(s0, "wave", 2)).cwiseAbs().maxCoeff(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(Representations, PolicyHandAssembly,
                         ::testing::Values("absolute", "relative", "relative_with_absolute_vyaw",
                                           "absolute_with_relative_vyaw", "absolute+proprio", "relative+proprio"));

TEST(Policy, EvaluatesThroughTheEvaluatorAndRefusesBadInput) {
  const auto episodes = tiny_episodes();
  train::trainer<float> t(tiny_config(2, false, "relative"), tiny_model(), episodes, fresh_dir("eval"), quiet());
  t.run(2);
  train::policy<float> p(t.checkpoint_path(2));
  const std::vector<data::window_ref> refs{{1, 4}, {1, 9}};
  const auto windows = eval::demo_windows(episodes, refs, 32);
  eval::evaluation_options eo;
  eo.samples = 2;
  eval::evaluator<> ev(eo);
  const eval::sampled_metrics m = ev.evaluate_sampled(windows, p, "tiny policy");
  EXPECT_EQ(m.single.windows, 2);
  EXPECT_TRUE(std::isfinite(m.single.joint_rmse_rad));
  EXPECT_NE(error_of([&] { (void)p.predict(Eigen::RowVectorXd::Zero(72), "wave", 1); }).find("expected a state row of 96 dims"),
            std::string::npos);
  Eigen::RowVectorXd bad = Eigen::RowVectorXd::Zero(96);
  bad(3) = std::nan("");
  EXPECT_NE(error_of([&] { (void)p.predict(bad, "wave", 1); }).find("NaN or inf"), std::string::npos);
  train::policy_options o;
  o.denoise_steps = 0;
  EXPECT_NE(error_of([&] { train::policy<float> q(t.checkpoint_path(2), o); }).find("denoise_steps >= 1"),
            std::string::npos);
  o = {};
  o.noise_scale = -1;
  EXPECT_NE(error_of([&] { train::policy<float> q(t.checkpoint_path(2), o); }).find("noise_scale >= 0, got -1"),
            std::string::npos);
  o = {};
  o.samples = 0;
  EXPECT_NE(error_of([&] { train::policy<float> q(t.checkpoint_path(2), o); }).find("samples >= 1, got 0"),
            std::string::npos);
}

// policy_options::samples = K: the chunk is the mean of the K single-seed chunks, bit for bit as the
// evaluator's "mean of K chunks" row, and the deployment call stays allocation-free.
TEST(Policy, MeanOfKSamplesIsTheEvaluatorsChunkMean) {
  const auto episodes = tiny_episodes();
  train::trainer<float> t(tiny_config(2, false, "relative"), tiny_model(), episodes, fresh_dir("samples"), quiet());
  t.run(2);
  train::policy<float> one(t.checkpoint_path(2));
  train::policy_options o;
  o.samples = 3;
  train::policy<float> three(t.checkpoint_path(2), o);
  const Eigen::RowVectorXd s = episodes[1].rows.row(6).cast<double>();
  Eigen::MatrixXd by_hand = Eigen::MatrixXd::Zero(one.horizon(), 96);
  for (std::uint64_t seed : {11u, 12u, 13u}) by_hand += one.predict(s, "wave", seed);
  by_hand /= 3.0;
  Eigen::MatrixXd c;
  three.predict(s, "wave", 11, c);
  EXPECT_EQ(c, by_hand);
  EXPECT_GT((c - one.predict(s, "wave", 11)).cwiseAbs().maxCoeff(), 0.0);  // not the first draw alone
  const long n = wbwam::test::allocations_during([&] { three.predict(s, "wave", 20, c); });
  EXPECT_EQ(n, 0);

  // The K = 3 policy as a deterministic predictor scores exactly the evaluator's chunk-mean row.
  const std::vector<data::window_ref> refs{{1, 4}, {1, 8}, {1, 12}};
  const auto windows = eval::demo_windows(episodes, refs, 32);
  eval::evaluation_options eo;
  eo.samples = 3;
  eval::evaluator<> ev(eo);
  const eval::sampled_metrics m = ev.evaluate_sampled(windows, one, "K=1");
  const eval::policy_metrics mean3 =
      ev.evaluate(windows, [&](const eval::observation& ob) { return three.predict(ob.state, ob.text, eo.seed); }, "K=3");
  EXPECT_EQ(mean3.joint_rmse_rad, m.chunk_mean.joint_rmse_rad);
  EXPECT_EQ(mean3.link_error_mm, m.chunk_mean.link_error_mm);
  EXPECT_EQ(mean3.success_rate, m.chunk_mean.success_rate);
}

}  // namespace
