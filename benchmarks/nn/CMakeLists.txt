# SPDX-License-Identifier: BSD-3-Clause
# Built for AVX2 + FMA (PyTorch dispatches to AVX2/AVX-512 kernels at run time); a library user
# chooses their own flags.
add_executable(bench_nn bench_nn.cpp)
target_link_libraries(bench_nn PRIVATE wbwam::wbwam benchmark::benchmark benchmark::benchmark_main)
target_compile_options(bench_nn PRIVATE -Wall -Wextra -Wpedantic -Werror -mavx2 -mfma)
add_executable(bench_mot bench_mot.cpp)
target_link_libraries(bench_mot PRIVATE wbwam::wbwam benchmark::benchmark benchmark::benchmark_main)
target_compile_options(bench_mot PRIVATE -Wall -Wextra -Wpedantic -Werror -mavx2 -mfma)
