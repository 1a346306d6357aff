// SPDX-License-Identifier: BSD-3-Clause
// The data pipeline per training batch of 16, and the store reader's memory.
//
//  BM_batch16/...          mixture sampling (16 draws) + window assembly (33 rows each) + q01/q99
//                          step-wise normalization of actions and proprio, on the shipped G1 clips
//                          and the Wuji hand trajectory (on either hand; two sources, 1 : 1). Its parts are timed
//                          separately (sample only, assemble only) so the split is visible.
//  BM_stream_store/x       streams a store of x copies of the same data (x = 1, 10, 30) with the
//                          reader's for_each (one episode in memory) and reports the resident-memory
//                          growth while streaming (VmHWM after resetting it through
//                          /proc/self/clear_refs, minus the RSS before) — flat in x when the reader's
//                          memory does not grow with the store. BM_load_store/x loads the whole
//                          store into memory instead, as a contrast that does grow.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <unistd.h>

#include <array>
#include <utility>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/data/episode_store.hpp"
#include "wbwam/data/importers.hpp"
#include "wbwam/data/mixture_sampler.hpp"
#include "wbwam/normalize/compute_stats.hpp"

namespace {
using namespace wbwam;
using namespace wbwam::data;

struct pipeline {
  std::vector<episode> episodes;
  weighted_sources sources;
  std::unique_ptr<mixture_sampler> sampler;
  normalizer action_norm, state_norm;
  pipeline() {
    const std::string dir = std::string(WBWAM_DATA_DIR) + "/g1_motions";
    episodes = import_g1_clips(dir);
    const auto hand = load_hand_csv(dir + "/hands/wuji_wave.csv");
    episodes.push_back(hand_episode(hand));
    hand_import_options left;
    left.side = hand_side::left;
    left.name = "wuji/wave_left";
    episodes.push_back(hand_episode(hand, left));  // every hand dim then has data for the stats
    const auto windows = enumerate_windows(episodes);
    const std::vector<std::pair<std::string, double>> w{{"text_body", 1.0}, {"hand", 1.0}};
    sources = weigh_sources(group_by_source(episodes, windows), w);
    sampler = std::make_unique<mixture_sampler>(sources.sources, 16, 1);
    // Step-wise q01/q99 stats [32, 72] over every window, per-dim proprio stats [72].
    using B = eigen_backend<double>;
    const auto nw = static_cast<index_t>(windows.size());
    auto act = B::make({nw, action_horizon, 72}), am = B::make({nw, action_horizon, 72});
    auto st = B::make({nw, 1, 72}), sm = B::make({nw, 1, 72});
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> a(32, 96), m(32, 96), p(1, 96), pm(1, 96);
    for (index_t i = 0; i < nw; ++i) {
      const auto& r = windows[std::size_t(i)];
      assemble_window(episodes[r.episode], r.k, a, m, p, pm);
      for (index_t t = 0; t < 32; ++t)
        for (index_t d = 0; d < 72; ++d) {
          B::at(B::view_of(act), i, t, d) = a(t, d);
          B::at(B::view_of(am), i, t, d) = m(t, d);
        }
      for (index_t d = 0; d < 72; ++d) {
        B::at(B::view_of(st), i, 0, d) = p(0, d);
        B::at(B::view_of(sm), i, 0, d) = pm(0, d);
      }
    }
    stats_options so;
    so.step_wise = true;
    action_norm = normalizer(compute_stats<B>(B::view_of(std::as_const(act)), B::view_of(std::as_const(am)), so));
    so.step_wise = false;
    state_norm = normalizer(compute_stats<B>(B::view_of(std::as_const(st)), B::view_of(std::as_const(sm)), so));
  }
};

pipeline& shared() {
  static pipeline p;
  return p;
}

void BM_batch16(benchmark::State& state) {
  auto& p = shared();
  std::array<mixture_draw, 16> draws;
  std::array<window_ref, 16> refs;
  window_batch<float> batch;
  for (auto _ : state) {
    p.sampler->next(draws);
    for (std::size_t i = 0; i < 16; ++i) refs[i] = p.sources[draws[i]];
    assemble_batch<float>(p.episodes, refs, &p.action_norm, &p.state_norm, batch);
    benchmark::DoNotOptimize(batch.action.data());
    benchmark::ClobberMemory();
  }
  state.counters["windows/s"] = benchmark::Counter(16.0 * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_batch16)->Unit(benchmark::kMicrosecond);

void BM_sample16(benchmark::State& state) {
  auto& p = shared();
  std::array<mixture_draw, 16> draws;
  for (auto _ : state) {
    p.sampler->next(draws);
    benchmark::DoNotOptimize(draws.data());
  }
}
BENCHMARK(BM_sample16)->Unit(benchmark::kMicrosecond);

void BM_assemble16_raw(benchmark::State& state) {
  auto& p = shared();
  std::array<mixture_draw, 16> draws;
  std::array<window_ref, 16> refs;
  p.sampler->next(draws);
  for (std::size_t i = 0; i < 16; ++i) refs[i] = p.sources[draws[i]];
  window_batch<float> batch;
  for (auto _ : state) {
    assemble_batch<float>(p.episodes, refs, nullptr, nullptr, batch);
    benchmark::DoNotOptimize(batch.action.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_assemble16_raw)->Unit(benchmark::kMicrosecond);

// ------------------------------------------------------------------------------------------------

long status_kib(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::string k = std::string(key) + ":";
  while (std::getline(in, line))
    if (line.rfind(k, 0) == 0) return std::stol(line.substr(k.size()));
  return -1;
}
bool reset_peak() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return out.good();
}

std::map<int, std::string>& made_stores() {
  static std::map<int, std::string> m;
  return m;
}

std::string store_of(int copies) {
  auto& made = made_stores();
  if (auto it = made.find(copies); it != made.end()) return it->second;
  auto& p = shared();
  const auto dir = (std::filesystem::temp_directory_path() /
                    ("wbwam_bench_store_" + std::to_string(::getpid()) + "_" + std::to_string(copies)))
                       .string();
  std::filesystem::remove_all(dir);
  store_writer_options o;
  o.shard_bytes = 4ull << 20;
  episode_store_writer w(dir, o);
  for (int c = 0; c < copies; ++c)
    for (auto e : p.episodes) {
      e.name.append(1, '#').append(std::to_string(c));
      w.add(e);
    }
  w.finish();
  made[copies] = dir;
  return dir;
}

template <bool Stream>
void BM_store(benchmark::State& state) {
  const int copies = static_cast<int>(state.range(0));
  const std::string dir = store_of(copies);
  std::uint64_t bytes = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir)) bytes += f.file_size();
  double growth = 0, rows = 0;
  for (auto _ : state) {
    const long before = status_kib("VmRSS");
    const bool ok = reset_peak();
    episode_store_reader r(dir);
    rows = 0;
    if constexpr (Stream) {
      r.for_each([&](const episode& e) { rows += double(e.frames()); });
    } else {
      const auto all = read_episode_store(dir);
      for (const auto& e : all) rows += double(e.frames());
      benchmark::DoNotOptimize(all.data());
    }
    growth = ok ? double(status_kib("VmHWM") - before) / 1024.0 : -1.0;
  }
  state.counters["store_MiB"] = double(bytes) / (1 << 20);
  state.counters["episodes"] = double(copies) * double(shared().episodes.size());
  state.counters["rows"] = rows;
  state.counters["rss_growth_MiB"] = growth;
}
BENCHMARK(BM_store<true>)->Name("BM_stream_store")->Arg(1)->Arg(10)->Arg(30)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_store<false>)->Name("BM_load_store")->Arg(1)->Arg(10)->Arg(30)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  for (const auto& [copies, dir] : made_stores()) std::filesystem::remove_all(dir);
  return 0;
}
