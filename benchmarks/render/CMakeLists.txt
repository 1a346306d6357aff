# SPDX-License-Identifier: BSD-3-Clause
# Rendering the 9 head-camera frames of a 33-row window (docs/render.md §5). Default flags: the
# rasteriser is scalar code.
add_executable(bench_render render_bench.cpp)
target_link_libraries(bench_render PRIVATE wbwam::wbwam benchmark::benchmark)
wbwam_target_defaults(bench_render)
