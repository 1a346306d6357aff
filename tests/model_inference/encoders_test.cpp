// SPDX-License-Identifier: BSD-3-Clause
// Encoder policies: the hashing tokenizer is deterministic and word-based, the learned embedding
// looks rows up and scatters gradients back, and the frozen patch encoder's decoder is the
// pseudo-inverse (decode∘encode is the orthogonal projection onto E's row space).
#include <gtest/gtest.h>

#include "wbwam/model/encoders.hpp"

using namespace wbwam;
using namespace wbwam::model;

TEST(HashingTokenizer, DeterministicCaseFoldedPaddedTruncated) {
  const hashing_tokenizer tok{1000, 7};
  std::vector<std::int32_t> a, b, c;
  tok.tokenize("Pick up the RED cup!", a);
  tok.tokenize("pick  up\tthe red cup !", b);
  ASSERT_EQ(a.size(), 7u);
  EXPECT_EQ(a, b);  // case and whitespace runs do not matter
  // Independent answer: FNV-1a-64 of "pick", spelled out here.
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (char ch : std::string("pick")) h = (h ^ static_cast<unsigned char>(ch)) * 0x100000001b3ULL;
  EXPECT_EQ(a[0], static_cast<std::int32_t>(1 + h % 999));
  EXPECT_EQ(a[1] == a[2], false);
  // "!" is its own (sixth) token; the seventh slot is padding.
  EXPECT_EQ(a[5], static_cast<std::int32_t>(1 + hashing_tokenizer::fnv1a("!") % 999));
  EXPECT_EQ(a[6], 0);
  for (int i = 0; i < 6; ++i) EXPECT_GE(a[static_cast<std::size_t>(i)], 1);
  tok.tokenize("one two three four five six seven eight", c);
  ASSERT_EQ(c.size(), 7u);
  std::vector<std::int32_t> d;
  tok.tokenize("one two three four five six seven", d);
  EXPECT_EQ(c, d);  // truncated after max_tokens words
  tok.tokenize("", d);
  EXPECT_EQ(d, std::vector<std::int32_t>(7, 0));
  EXPECT_THROW((hashing_tokenizer{1, 4}.tokenize("x", d)), wbwam::error);
}

TEST(EmbeddingTextEncoder, LooksUpRowsAndScattersGradients) {
  nn::parameter_registry<double> reg;
  const embedding_text_encoder<double> enc(reg, hashing_tokenizer{50, 4}, 3);
  pcg32 g(7);
  enc.init_default(g);
  ASSERT_TRUE(reg.contains("text_encoder.embedding"));
  const auto& table = reg.get("text_encoder.embedding");
  matrix<double> e1, e2;
  enc.encode("go go left", e1);
  ASSERT_EQ(e1.rows(), 4);
  ASSERT_EQ(e1.cols(), 3);
  const auto ids = enc.last_ids();
  EXPECT_EQ(ids[0], ids[1]);
  EXPECT_EQ(ids[3], 0);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(e1.row(i), table.value.row(ids[static_cast<std::size_t>(i)]));
  enc.encode("go go left", e2);
  EXPECT_EQ(e1, e2);
  // d(sum of out ⊙ W)/d table = Σ over positions with that id of W's row.
  matrix<double> w(4, 3);
  w << 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12;
  reg.zero_grad();
  enc.backward(w);
  EXPECT_EQ(table.grad.row(ids[0]), (w.row(0) + w.row(1)).eval());
  EXPECT_EQ(table.grad.row(ids[2]), w.row(2));
  EXPECT_EQ(table.grad.row(0), w.row(3));
  EXPECT_DOUBLE_EQ(table.grad.sum(), w.sum());
  EXPECT_THROW(enc.backward(matrix<double>::Zero(3, 3)), wbwam::error);
}

TEST(PatchLatentEncoder, SquareTilesReconstructExactly) {
  // 4×4 RGB tiles: P = 48 = latent channels, E is square and (almost surely) invertible.
  const patch_latent_encoder<double> enc({8, 12, 3, 4, 48, 11});
  EXPECT_EQ(enc.grid_height(), 2);
  EXPECT_EQ(enc.grid_width(), 3);
  pcg32 g(3);
  matrix<double> frame(8, 36);
  for (index_t i = 0; i < frame.size(); ++i) frame.data()[i] = uniform01(g);
  matrix<double> lat(6, 48), back(8, 36);
  enc.encode_frame(frame, lat);
  enc.decode_frame(lat, back);
  EXPECT_LT((back - frame).cwiseAbs().maxCoeff(), 1e-9);
  // Encoding is the fixed linear map on each tile: token (1, 2) from the tile rows 4..7, columns 24..35.
  Eigen::VectorXd tile(48);
  for (int y = 0; y < 4; ++y) tile.segment(y * 12, 12) = frame.row(4 + y).segment(24, 12).transpose();
  EXPECT_LT((enc.encoder_matrix() * tile - lat.row(5).transpose()).cwiseAbs().maxCoeff(), 1e-12);
  // Same seed → same map; different seed → different map.
  const patch_latent_encoder<double> same({8, 12, 3, 4, 48, 11}), other({8, 12, 3, 4, 48, 12});
  EXPECT_EQ(same.encoder_matrix(), enc.encoder_matrix());
  EXPECT_NE(other.encoder_matrix(), enc.encoder_matrix());
}

TEST(PatchLatentEncoder, WideTilesProjectOntoTheRowSpace) {
  // 8×8 RGB tiles: P = 192 > 48, decode∘encode = Q Qᵀ with Q an orthonormal basis of E's row space.
  const patch_latent_encoder<double> enc({16, 8, 3, 8, 48, 5});
  const Eigen::MatrixXd e = enc.encoder_matrix();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(e.transpose());
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(192, 48);
  const Eigen::MatrixXd proj = q * q.transpose();
  pcg32 g(9);
  matrix<double> frames(32, 24);  // two frames
  for (index_t i = 0; i < frames.size(); ++i) frames.data()[i] = standard_normal(g);
  matrix<double> lat(4, 48), back(32, 24);
  enc.encode_video(frames, lat);
  enc.decode_video(lat, back);
  for (int f = 0; f < 2; ++f)
    for (int t = 0; t < 2; ++t) {
      Eigen::VectorXd x(192), y(192);
      for (int r = 0; r < 8; ++r) {
        x.segment(r * 24, 24) = frames.row(f * 16 + t * 8 + r).transpose();
        y.segment(r * 24, 24) = back.row(f * 16 + t * 8 + r).transpose();
      }
      EXPECT_LT((proj * x - y).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_GT((x - y).norm(), 1e-3);  // a real projection, not the identity
    }
  // Idempotent: re-encoding the reconstruction gives the same latents.
  matrix<double> lat2(4, 48);
  enc.encode_video(back, lat2);
  EXPECT_LT((lat2 - lat).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(PatchLatentEncoder, BadShapesNameExpectedAndGot) {
  EXPECT_THROW((patch_latent_encoder<float>({10, 8, 3, 4, 48, 1})), wbwam::error);
  const patch_latent_encoder<float> enc({8, 8, 3, 4, 48, 1});
  matrix<float> frame(8, 24), lat(3, 48);
  try {
    enc.encode_frame(frame, lat);
    FAIL();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("expected [4, 48], got [3, 48]"), std::string::npos) << e.what();
  }
}
