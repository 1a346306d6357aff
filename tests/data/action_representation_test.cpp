// SPDX-License-Identifier: BSD-3-Clause
// Action representations (data/action_representation.hpp): the reference's relative ranges, the
// encode → decode round trip, hand-computed windows (relative dims minus the chunk-start state,
// masked where that state is invalid), the batch and the stats of a representation against closed
// forms, and absolute as exactly the plain window, batch and stats.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "error_of.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/data/action_representation.hpp"
#include "wbwam/data/window_stats.hpp"
#include "wbwam/data/windows.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::data;
using wbwam::test::error_of;

std::vector<dim_range> ranges_of(std::string_view name) {
  const auto r = action_representation::from_name(name).relative_ranges();
  return {r.begin(), r.end()};
}

TEST(ActionRepresentation, TheReferencesRanges) {
  // bridge/wbwam/actions/representation.py relative_joint_ranges (relative_hands: true).
  EXPECT_TRUE(ranges_of("absolute").empty());
  EXPECT_EQ(ranges_of("relative"), (std::vector<dim_range>{{0, 72}}));
  EXPECT_EQ(ranges_of("relative_with_absolute_vyaw"), (std::vector<dim_range>{{0, 31}, {32, 72}}));
  EXPECT_EQ(ranges_of("absolute_with_relative_vyaw"), (std::vector<dim_range>{{31, 32}}));
  const action_representation d;
  EXPECT_EQ(d.name(), "absolute");  // the reference default
  EXPECT_TRUE(d.is_absolute());
  const auto v = action_representation::from_name("relative_with_absolute_vyaw");
  EXPECT_TRUE(v.is_relative(0) && v.is_relative(30) && !v.is_relative(31) && v.is_relative(32) && v.is_relative(71));
  EXPECT_FALSE(v.is_relative(72));
  EXPECT_EQ(action_representation(relative_actions{}), action_representation::from_name("relative"));
  EXPECT_EQ(error_of([] { (void)action_representation::from_name("delta"); }),
            "wbwam: action representation: expected one of absolute, relative, relative_with_absolute_vyaw, "
            "absolute_with_relative_vyaw, got 'delta'");
}

// A user-defined representation (the concept is the extension point): dims [1, 3) of 4 relative.
struct two_of_four {
  static constexpr std::array<dim_range, 1> r{{{1, 3}}};
  static constexpr std::string_view name() { return "two_of_four"; }
  static std::span<const dim_range> relative_ranges() { return r; }
};
static_assert(ActionRepresentation<two_of_four>);

TEST(ActionRepresentation, HandComputedEncodeAndDecode) {
  // 2 steps x 4 dims with relative dims [1, 3).
  Eigen::MatrixXd a(2, 4), m = Eigen::MatrixXd::Ones(2, 4);
  a << 1.0, 2.0, 3.0, 4.0,  //
      5.0, 6.0, 7.0, 8.0;
  m(1, 1) = 0;  // a masked action entry stays 0 and masked
  a(1, 1) = 0;
  Eigen::RowVectorXd s(4), sm = Eigen::RowVectorXd::Ones(4);
  s << 10.0, 0.5, 0.25, 40.0;
  encode_actions(two_of_four{}, a, m, s, sm);
  Eigen::MatrixXd want(2, 4);
  want << 1.0, 1.5, 2.75, 4.0,  //
      5.0, 0.0, 6.75, 8.0;
  EXPECT_EQ(a, want);
  EXPECT_EQ(m(1, 1), 0.0);
  EXPECT_EQ(m.sum(), 7.0);
  decode_actions(two_of_four{}, a, s);
  want << 1.0, 2.0, 3.0, 4.0,  //
      5.0, 0.5, 7.0, 8.0;  // the masked entry decodes to the state (its value was 0)
  EXPECT_EQ(a, want);
  // An invalid state dim: its relative targets are zeroed and masked.
  Eigen::MatrixXd b(2, 4), bm = Eigen::MatrixXd::Ones(2, 4);
  b << 1, 2, 3, 4, 5, 6, 7, 8;
  sm(2) = 0;
  encode_actions(two_of_four{}, b, bm, s, sm);
  EXPECT_EQ(b.col(2), Eigen::Vector2d::Zero());
  EXPECT_EQ(bm.col(2), Eigen::Vector2d::Zero());
  EXPECT_EQ(b.col(1), Eigen::Vector2d(1.5, 5.5));
  // Shapes.
  Eigen::RowVectorXd short_state(3);
  EXPECT_NE(error_of([&] { decode_actions(two_of_four{}, a, short_state); }).find("expected a state of 4 dims, got 3"),
            std::string::npos);
  Eigen::MatrixXd narrow(2, 2);
  Eigen::RowVectorXd s2(2);
  EXPECT_NE(error_of([&] { decode_actions(two_of_four{}, narrow, s2); }).find("relative dims [1, 3) outside a row of 2"),
            std::string::npos);
}

TEST(ActionRepresentation, RoundTripOfEveryRepresentation) {
  pcg32 g(11);
  for (std::string_view name : action_representation_names) {
    const auto rep = action_representation::from_name(name);
    Eigen::MatrixXf a(32, 96), m = Eigen::MatrixXf::Ones(32, 96);
    Eigen::RowVectorXf s(96), sm = Eigen::RowVectorXf::Ones(96);
    for (index_t i = 0; i < a.size(); ++i) a.data()[i] = static_cast<float>(uniform(g, -2.0, 2.0));
    for (index_t d = 0; d < 96; ++d) s(d) = static_cast<float>(uniform(g, -1.0, 1.0));
    const Eigen::MatrixXf original = a;
    encode_actions(rep, a, m, s, sm);
    for (index_t d = 0; d < 96; ++d) {
      const double moved = (a.col(d) - original.col(d)).cwiseAbs().maxCoeff();
      if (rep.is_relative(d))
        EXPECT_NEAR((original.col(d) - a.col(d)).mean(), s(d), 1e-6) << name << " dim " << d;
      else
        EXPECT_EQ(moved, 0.0) << name << " dim " << d;  // absolute dims untouched
    }
    decode_actions(rep, a, s);
    EXPECT_LE((a - original).cwiseAbs().maxCoeff(), 1e-6f) << name;  // (a − s) + s in float
  }
}

episode ramp_episode(index_t n, double base, std::vector<double> slope) {
  episode e;
  e.name = "ramp";
  e.source = "robot";
  e.text = "ramp";
  e.fps = 20;
  e.rows = episode::table::Zero(n, row_dim);
  e.mask = episode::mask_table::Zero(n, row_dim);
  for (index_t t = 0; t < n; ++t)
    for (index_t d = 0; d < 72; ++d) {
      e.rows(t, d) = static_cast<float>(base + slope[static_cast<std::size_t>(d % slope.size())] * double(t) + 0.01 * double(d));
      e.mask(t, d) = 1;
    }
  return e;
}

TEST(ActionRepresentation, WindowsAndBatchesInARepresentation) {
  std::vector<episode> eps{ramp_episode(40, 0.5, {0.25, -0.5, 0.125}), ramp_episode(36, -1.0, {0.5})};
  eps[0].mask(5, 5) = 0;  // an invalid state entry at the chunk start k = 5
  const relative_with_absolute_vyaw rep;
  Eigen::Matrix<float, 32, 96, Eigen::RowMajor> a, m, a_abs, m_abs;
  Eigen::Matrix<float, 1, 96> p, pm, p_abs, pm_abs;
  const index_t k = 5;  // rows k + 1 … k + 32 all inside the 40 rows
  assemble_window(eps[0], k, rep, a, m, p, pm);
  assemble_window(eps[0], k, a_abs, m_abs, p_abs, pm_abs);
  EXPECT_EQ(p, p_abs);  // the proprio stays the raw state
  EXPECT_EQ(pm, pm_abs);
  for (index_t j = 0; j < 32; ++j)
    for (index_t d = 0; d < 96; ++d) {
      if (d == 5) {  // relative, state invalid: masked
        EXPECT_EQ(m(j, d), 0.0f);
        EXPECT_EQ(a(j, d), 0.0f);
      } else if (d < 72 && d != 31) {  // rows[k + 1 + j] − rows[k]
        EXPECT_EQ(m(j, d), 1.0f);
        EXPECT_EQ(a(j, d), eps[0].rows(k + 1 + j, d) - eps[0].rows(k, d)) << j << ", " << d;
      } else {
        EXPECT_EQ(m(j, d), m_abs(j, d));
        EXPECT_EQ(a(j, d), a_abs(j, d));
      }
    }
  // Batches: absolute is exactly the plain batch; a representation equals its windows, normalized.
  const std::vector<window_ref> refs{{0, 3}, {1, 20}, {0, 38}};
  const auto stats = compute_window_stats(eps, {}, {}, rep);
  const normalizer an(stats.action), sn(stats.state);
  window_batch<float> plain, absolute, relative;
  assemble_batch<float>(eps, refs, &an, &sn, plain);
  assemble_batch<float>(eps, refs, absolute_actions{}, &an, &sn, absolute);
  EXPECT_EQ(plain.action, absolute.action);
  EXPECT_EQ(plain.mask, absolute.mask);
  EXPECT_EQ(plain.proprio, absolute.proprio);
  assemble_batch<float>(eps, refs, rep, &an, &sn, relative);
  for (index_t i = 0; i < 3; ++i) {
    const window_ref& w = refs[static_cast<std::size_t>(i)];
    assemble_window(eps[w.episode], w.k, rep, a, m, p, pm);
    an.normalize(a);
    a = (m.array() != 0.0f).select(a.array(), 0.0f).matrix();
    EXPECT_EQ(relative.action.middleRows(32 * i, 32), a) << i;
    EXPECT_EQ(relative.mask.middleRows(32 * i, 32), m) << i;
  }
  EXPECT_EQ(relative.proprio, plain.proprio);
}

TEST(ActionRepresentation, StatsOfARepresentation) {
  // Linear rows x_t = c + v·t: the relative value of chunk index s is (s + 1)·v for every window
  // start, so every statistic of (s, d) equals it and the std is 0.
  std::vector<episode> eps{ramp_episode(50, 0.5, {0.25, -0.5, 0.125}), ramp_episode(45, -1.0, {0.25, -0.5, 0.125})};
  window_stats_options o;
  o.downsample = 3;
  const auto rel = compute_window_stats(eps, {}, o, relative_actions{});
  ASSERT_EQ(rel.action.horizon, 32);
  ASSERT_EQ(rel.action.dim, 72);
  const double slope[] = {0.25, -0.5, 0.125};
  for (index_t s = 0; s < 32; ++s)
    for (index_t d = 0; d < 72; ++d) {
      const double v = double(s + 1) * slope[d % 3];
      // the rows are floats: the differences carry their rounding
      EXPECT_NEAR(rel.action.q01(s, d), v, 1e-5) << s << ", " << d;
      EXPECT_NEAR(rel.action.q99(s, d), v, 1e-5);
      EXPECT_NEAR(rel.action.mean(s, d), v, 1e-5);
      EXPECT_NEAR(rel.action.std(s, d), 0.0, 1e-5);
    }
  // The state stats and an absolute representation are exactly the plain stats.
  const auto plain = compute_window_stats(eps, {}, o);
  EXPECT_EQ(rel.state.q01, plain.state.q01);
  EXPECT_EQ(rel.state.q99, plain.state.q99);
  const auto abs = compute_window_stats(eps, {}, o, action_representation{});
  EXPECT_EQ(abs.action.q01, plain.action.q01);
  EXPECT_EQ(abs.action.q99, plain.action.q99);
  EXPECT_EQ(abs.action.mean, plain.action.mean);
  // absolute_with_relative_vyaw changes dim 31 only.
  const auto vy = compute_window_stats(eps, {}, o, absolute_with_relative_vyaw{});
  for (index_t d = 0; d < 72; ++d) {
    if (d == 31) {
      EXPECT_NEAR(vy.action.q99(4, d), 5 * slope[31 % 3], 1e-5);
    } else {
      EXPECT_EQ(vy.action.q99.col(d), plain.action.q99.col(d)) << d;
      EXPECT_EQ(vy.action.q01.col(d), plain.action.q01.col(d)) << d;
    }
  }
  // A dim without valid data gets zero stats (it then passes through), as the reference.
  auto masked = eps;
  for (auto& e : masked) e.mask.col(7).setZero();
  const auto mz = compute_window_stats(masked, {}, o, relative_actions{});
  EXPECT_EQ(mz.action.q99.col(7).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(mz.action.min.col(7).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
