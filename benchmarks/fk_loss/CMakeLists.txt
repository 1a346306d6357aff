# SPDX-License-Identifier: BSD-3-Clause
add_executable(fk_loss_benchmark fk_loss_benchmark.cpp)
target_link_libraries(fk_loss_benchmark PRIVATE wbwam::wbwam benchmark::benchmark)
wbwam_target_defaults(fk_loss_benchmark)
