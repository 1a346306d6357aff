// SPDX-License-Identifier: BSD-3-Clause
// The FK-loss term with actions learned relative to the chunk-start state (training_fk_term::
// set_joint_offsets, data/action_representation.hpp): on the same motion, the term on relative
// targets with the state added back equals the term on absolute targets (value and gradient), and
// zero offsets leave the absolute term bit for bit as it was.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "error_of.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

using namespace wbwam;
using namespace wbwam::model;

namespace {

using robot = robots::g1_29dof_rev_1_0<double>;
using mat = nn::matrix<double>;
constexpr index_t A = 96, T = 4, J = 29, D = 72;

mat random_matrix(pcg32& g, index_t r, index_t c, double scale) {
  mat m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = uniform(g, -scale, scale);
  return m;
}

// Per-dim q01/q99 stats; `shift` [D] is subtracted from both quantiles (the stats of a − s when the
// stats of a are the given ones: the same scale, the offset moved by scale·s).
normalization_stats q_stats(const mat& q01, const mat& q99, const mat& shift) {
  normalization_stats s;
  s.mode = norm_mode::q01_q99;
  s.horizon = 0;
  s.dim = D;
  s.q01 = q01 - shift;
  s.q99 = q99 - shift;
  return s;
}

struct motion {
  pcg32 g{71};
  mat q01 = random_matrix(g, 1, D, 0.2).array() - 0.6, q99 = random_matrix(g, 1, D, 0.2).array() + 0.6;
  mat state = random_matrix(g, 1, D, 0.3);          // raw chunk-start state (body deltas first)
  mat target_abs = random_matrix(g, T, J, 0.4);     // raw absolute body deltas of the chunk
  mat target_rel = target_abs.rowwise() - state.leftCols(J).row(0);
  mat va = random_matrix(g, T, A, 0.8), ya = random_matrix(g, T, A, 0.8);
  double sigma = 0.6, w = 0.8;
};

double term(training_fk_term<robot, double>& t, const mat& target, const mat* offset, const motion& m, mat& da) {
  const std::vector<nn::cref<double>> targets{target};
  t.set_targets(targets);
  if (offset) {
    const std::vector<nn::cref<double>> offsets{*offset};
    t.set_joint_offsets(offsets);
  }
  da = mat::Zero(T, A);
  const mat no_mask;
  const double v = t.sample_term(0, no_mask, m.va, m.ya, m.sigma, m.w, da, 1.0);
  t.consume_targets();
  return v;
}

TEST(TrainingFkRelative, RelativeWithTheStateAddedBackEqualsAbsolute) {
  const motion m;
  const mat zero = mat::Zero(1, D);
  const normalizer n_abs(q_stats(m.q01, m.q99, zero)), n_rel(q_stats(m.q01, m.q99, m.state));
  training_fk_term<robot, double> t_abs(fk_loss_model<robot>(robot{}, n_abs)), t_rel(fk_loss_model<robot>(robot{}, n_rel));
  mat da_abs, da_rel, da_plain;
  const mat offset = m.state.leftCols(J);
  const double l_abs = term(t_abs, m.target_abs, nullptr, m, da_abs);
  const double l_rel = term(t_rel, m.target_rel, &offset, m, da_rel);
  ASSERT_GT(l_abs, 1e-4);  // a real loss, not a trivially zero one
  EXPECT_NEAR(l_rel, l_abs, 1e-12 * l_abs);
  EXPECT_LE((da_rel - da_abs).cwiseAbs().maxCoeff(), 1e-12 * da_abs.cwiseAbs().maxCoeff());
  EXPECT_GT(da_abs.leftCols(J).cwiseAbs().maxCoeff(), 0.0);
  // Without the state added back, FK would see q̂ = a − s: another loss.
  const double l_forgot = term(t_rel, m.target_rel, nullptr, m, da_plain);
  EXPECT_GT(std::abs(l_forgot - l_abs), 1e-3 * l_abs);
}

TEST(TrainingFkRelative, ZeroOffsetsLeaveTheAbsoluteTermBitIdentical) {
  const motion m;
  const normalizer n(q_stats(m.q01, m.q99, mat::Zero(1, D)));
  training_fk_term<robot, double> t(fk_loss_model<robot>(robot{}, n));
  mat da0, da1;
  const mat zero = mat::Zero(1, J);
  const double l0 = term(t, m.target_abs, nullptr, m, da0);
  const double l1 = term(t, m.target_abs, &zero, m, da1);
  EXPECT_EQ(l0, l1);
  EXPECT_EQ(da0, da1);
  // The offsets are consumed with the targets: the next step without a call is absolute again.
  const double l2 = term(t, m.target_abs, nullptr, m, da1);
  EXPECT_EQ(l0, l2);
}

TEST(TrainingFkRelative, BadOffsetsAreRefused) {
  const motion m;
  const normalizer n(q_stats(m.q01, m.q99, mat::Zero(1, D)));
  training_fk_term<robot, double> t(fk_loss_model<robot>(robot{}, n));
  const mat wide = mat::Zero(1, 30);
  EXPECT_NE(test::error_of([&] { t.set_joint_offsets(std::vector<nn::cref<double>>{wide}); }).find("offset"),
            std::string::npos);
  mat nan = mat::Zero(1, J);
  nan(0, 2) = std::nan("");
  EXPECT_NE(test::error_of([&] { t.set_joint_offsets(std::vector<nn::cref<double>>{nan}); }).find("NaN or inf"),
            std::string::npos);
  // Offsets for another number of samples than targets.
  const mat z = mat::Zero(1, J);
  t.set_targets(std::vector<nn::cref<double>>{m.target_abs, m.target_abs});
  t.set_joint_offsets(std::vector<nn::cref<double>>{z});
  mat da = mat::Zero(T, A);
  const mat no_mask;
  EXPECT_NE(test::error_of([&] { (void)t.sample_term(0, no_mask, m.va, m.ya, m.sigma, m.w, da, 1.0); })
                .find("1 joint offsets for 2 targets"),
            std::string::npos);
}

}  // namespace
