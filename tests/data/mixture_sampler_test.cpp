// SPDX-License-Identifier: BSD-3-Clause
// The mixture sampler (data/mixture_sampler.hpp): frequencies (chi-square bounds with a failure
// probability below 1e-6), determinism, exact resume, rank sharding, errors.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "test_dir.hpp"
#include "wbwam/data/mixture_sampler.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::data;
using wbwam_test::tiny_episode;

template <class F>
void expect_error(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "expected a wbwam::error containing '" << part << "'";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

/// P(X > x) for X ~ chi-square with an even number 2m of degrees of freedom (closed form):
/// exp(−x/2) Σ_{i<m} (x/2)^i / i!.
double chi2_tail_even(double x, int dof) {
  double term = 1, sum = 0;
  for (int i = 0; i < dof / 2; ++i) {
    if (i > 0) term *= (x / 2) / i;
    sum += term;
  }
  return std::exp(-x / 2) * sum;
}
/// The x with P(X > x) = alpha, by bisection.
double chi2_bound(int dof, double alpha) {
  double lo = 0, hi = 1000;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (chi2_tail_even(mid, dof) > alpha ? lo : hi) = mid;
  }
  return hi;
}

TEST(MixtureSampler, ChiSquareBoundIsTheClosedForm) {
  EXPECT_NEAR(chi2_bound(2, 1e-6), 2 * std::log(1e6), 1e-9);  // 2 dof: exp(−x/2)
  EXPECT_NEAR(chi2_tail_even(9.342, 10), 0.5, 2e-3);         // the median of chi-square(10) is 9.342
}

TEST(MixtureSampler, Stage1FrequenciesAre311) {
  const auto w = stage1_mixture_weights();
  std::vector<mixture_source> src;
  for (const auto& [name, weight] : w) src.push_back({name, weight, 1000});
  mixture_sampler s(src, 16, 2026);
  EXPECT_NEAR(s.probabilities()[0], 0.6, 1e-15);
  EXPECT_NEAR(s.probabilities()[1], 0.2, 1e-15);
  EXPECT_NEAR(s.probabilities()[2], 0.2, 1e-15);
  const int steps = 12500;  // 200000 draws
  std::array<double, 3> count{};
  std::vector<mixture_draw> out(16);
  for (int t = 0; t < steps; ++t) {
    s.next(out);
    for (const auto& d : out) {
      ASSERT_LT(d.source, 3u);
      ASSERT_LT(d.window, 1000u);
      ++count[d.source];
    }
  }
  const double n = 16.0 * steps;
  double x2 = 0;
  for (int i = 0; i < 3; ++i) {
    const double e = n * s.probabilities()[std::size_t(i)];
    x2 += (count[std::size_t(i)] - e) * (count[std::size_t(i)] - e) / e;
  }
  EXPECT_LT(x2, chi2_bound(2, 1e-6)) << count[0] << " " << count[1] << " " << count[2];
}

TEST(MixtureSampler, WindowsUniformWithinASource) {
  // Two sources (1 : 1); the 11 windows of source 1 drawn uniformly (chi-square, 10 dof).
  mixture_sampler s({{"a", 1, 5}, {"b", 1, 11}}, 8, 7);
  std::array<double, 11> count{};
  double nb = 0;
  for (std::uint64_t t = 0; t < 20000; ++t)
    for (std::uint64_t p = 0; p < 8; ++p) {
      const auto d = s.draw(t, p);
      if (d.source == 1) {
        ++count[d.window];
        ++nb;
      }
    }
  double x2 = 0;
  for (double c : count) x2 += (c - nb / 11) * (c - nb / 11) / (nb / 11);
  EXPECT_LT(x2, chi2_bound(10, 1e-6));
  // and the source split itself (1 dof is odd: use the 2-dof bound, which is larger, so weaker)
  const double n = 160000;
  EXPECT_LT((nb - n / 2) * (nb - n / 2) / (n / 2) * 2, chi2_bound(2, 1e-6));
}

TEST(MixtureSampler, PerWindowWeightingIsTheReferenceNormalisation) {
  // P(i) ∝ n_i w_i: 100·1 : 300·1 : 100·2 -> 1/6, 1/2, 1/3.
  mixture_sampler s({{"a", 1, 100}, {"b", 1, 300}, {"c", 2, 100}}, 4, 1, mixture_weighting::per_window);
  EXPECT_NEAR(s.probabilities()[0], 1.0 / 6, 1e-15);
  EXPECT_NEAR(s.probabilities()[1], 0.5, 1e-15);
  EXPECT_NEAR(s.probabilities()[2], 1.0 / 3, 1e-15);
  // A zero weight is never drawn.
  mixture_sampler z({{"a", 1, 3}, {"b", 0, 3}, {"c", 1, 3}}, 4, 1);
  for (std::uint64_t t = 0; t < 5000; ++t) EXPECT_NE(z.draw(t, t % 4).source, 1u);
}

TEST(MixtureSampler, ResumesExactlyFromItsJsonState) {
  const std::vector<mixture_source> src{{"video_body_hand", 3, 50}, {"video_hand", 1, 7}, {"text_body", 1, 123}};
  mixture_sampler a(src, 6, 99);
  std::vector<mixture_draw> out(6);
  std::vector<std::vector<mixture_draw>> reference;
  for (int t = 0; t < 10; ++t) {
    a.next(out);
    reference.push_back(out);
  }
  mixture_sampler b(src, 6, 99);
  for (int t = 0; t < 4; ++t) b.next(out);
  const std::string saved = to_json(b.state());
  mixture_sampler c(src, 6, 12345);  // another seed: restore replaces it
  c.restore(sampler_state_from_json(saved));
  EXPECT_EQ(c.state(), b.state());
  for (int t = 4; t < 10; ++t) {
    c.next(out);
    EXPECT_EQ(out, reference[std::size_t(t)]) << "step " << t;
  }
  EXPECT_EQ(c.step(), 10u);
  // Another seed gives other draws (the seed matters).
  mixture_sampler d(src, 6, 100);
  d.next(out);
  EXPECT_NE(out, reference[0]);
  // A state of other sources is refused.
  mixture_sampler e({{"video_body_hand", 3, 50}, {"video_hand", 1, 8}, {"text_body", 1, 123}}, 6, 99);
  expect_error([&] { e.restore(b.state()); }, "'video_hand'");
  mixture_sampler f(src, 12, 99);
  expect_error([&] { f.restore(b.state()); }, "global_batch");
  // Malformed JSON states name the key.
  expect_error([&] { sampler_state_from_json("{\"seed\": 1}"); }, "missing key 'step'");
  std::string extra = saved;
  extra.insert(1, "\"epoch\": 3, ");
  expect_error([&] { sampler_state_from_json(extra); }, "unknown key 'epoch'");
  expect_error([&] { sampler_state_from_json("[1"); }, "malformed JSON");
}

TEST(MixtureSampler, RanksPartitionTheGlobalBatch) {
  const std::vector<mixture_source> src{{"a", 3, 40}, {"b", 1, 9}, {"c", 1, 77}};
  const std::uint64_t B = 16;
  mixture_sampler single(src, B, 5);
  std::vector<mixture_draw> global(B);
  for (std::uint32_t world : {1u, 2u, 4u, 8u, 16u}) {
    std::vector<mixture_sampler> ranks(world, mixture_sampler(src, B, 5));
    mixture_sampler one(src, B, 5);
    for (int t = 0; t < 5; ++t) {
      one.next(global);
      std::vector<mixture_draw> joined;
      for (std::uint32_t r = 0; r < world; ++r) {
        std::vector<mixture_draw> local(B / world);
        ranks[r].next(local, r, world);
        joined.insert(joined.end(), local.begin(), local.end());
      }
      EXPECT_EQ(joined, global) << "world " << world << " step " << t;
    }
  }
  std::vector<mixture_draw> bad(5);
  expect_error([&] { single.next(bad, 0, 3); }, "does not divide into 3 ranks");
  std::vector<mixture_draw> local(8);
  expect_error([&] { single.next(local, 2, 2); }, "rank < world");
  expect_error([&] { single.next(local, 0, 1); }, "expected 16 draws per rank");
  // next() allocates nothing.
  EXPECT_EQ(wbwam::test::allocations_during([&] { single.next(global); }), 0);
}

TEST(MixtureSampler, Errors) {
  expect_error([] { mixture_sampler s({{"a", 1, 3}, {"video_hand", 1, 0}}, 4, 1); }, "source 'video_hand' is empty");
  expect_error([] { mixture_sampler s({{"a", -1, 3}}, 4, 1); }, "source 'a' weight");
  expect_error([] { mixture_sampler s({{"a", NAN, 3}}, 4, 1); }, "source 'a' weight");
  expect_error([] { mixture_sampler s({{"a", 0, 3}}, 4, 1); }, "every source weight is 0");
  expect_error([] { mixture_sampler s({{"a", 1, 3}, {"a", 1, 3}}, 4, 1); }, "'a' is listed twice");
  expect_error([] { mixture_sampler s({}, 4, 1); }, "at least one source");
  expect_error([] { mixture_sampler s({{"a", 1, 3}}, 0, 1); }, "global_batch");
}

TEST(MixtureSampler, SourcesFromEpisodes) {
  const std::vector<episode> eps{tiny_episode("a", 4, 0, "text_body"), tiny_episode("b", 3, 0, "video_body_hand"),
                                 tiny_episode("c", 5, 0, "text_body")};
  const auto windows = enumerate_windows(eps);
  const auto groups = group_by_source(eps, windows);
  ASSERT_EQ(groups.size(), 2u);
  EXPECT_EQ(groups[0].name, "text_body");
  EXPECT_EQ(groups[0].windows.size(), 3u + 4u);
  const std::vector<std::pair<std::string, double>> w{{"video_body_hand", 3}, {"text_body", 1}};
  const auto ws = weigh_sources(groups, w);
  EXPECT_EQ(ws.sources[0].name, "video_body_hand");
  EXPECT_EQ(ws.sources[0].windows, 2u);
  EXPECT_EQ(ws[(mixture_draw{1, 4})], (window_ref{2, 1}));  // text_body's 5th window: c, k = 1
  // Stage I weights name a source that has no data: an error naming it.
  const auto s1 = stage1_mixture_weights();
  expect_error([&] { weigh_sources(groups, s1); }, "empty source 'video_hand'");
  // Data of a source without a weight is not dropped silently.
  const std::vector<std::pair<std::string, double>> only{{"text_body", 1}};
  expect_error([&] { weigh_sources(groups, only); }, "source 'video_body_hand' of the data");
}

}  // namespace
