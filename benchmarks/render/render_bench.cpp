// SPDX-License-Identifier: BSD-3-Clause
// The head-camera frames of one 33-row window (9 frames) at 32 × 32 and 64 × 64, supersample 2:
// robot links, floor and a red ball, a turning squat so every frame differs.
#include <benchmark/benchmark.h>

#include "wbwam/render/window.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;
using G1 = robots::g1<double>;

Eigen::MatrixXd window_rows() {
  using L = g1_wuji_layout;
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(33, 96);
  for (Eigen::Index r = 0; r < 33; ++r) {
    rows(r, Eigen::Index(L::offset<"body">) + g1::isaaclab_from_sdk[3]) = 0.02 * double(r);
    rows(r, Eigen::Index(L::offset<"body">) + g1::isaaclab_from_sdk[9]) = 0.02 * double(r);
    rows(r, Eigen::Index(L::offset<"body">) + g1::isaaclab_from_sdk[22]) = -0.03 * double(r);  // right arm up
    rows(r, Eigen::Index(L::offset<"root">) + 2) = 0.5;
  }
  return rows;
}

void BM_render_window(benchmark::State& state) {
  const int size = int(state.range(0));
  G1 model;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(size, size));
  render::scene s;
  s.spheres.push_back({Eigen::Vector3d(0.5, -0.15, 0.35), 0.06, {0.9, 0.1, 0.1}});
  const Eigen::MatrixXd rows = window_rows();
  std::vector<std::uint8_t> frames(9 * r.raster().frame_bytes());
  for (auto _ : state) {
    render::render_window(r, rows, s, frames);
    benchmark::DoNotOptimize(frames.data());
    benchmark::ClobberMemory();
  }
  state.counters["frames/s"] = benchmark::Counter(9.0 * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_render_window)->Arg(32)->Arg(64)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
