# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_fuzzer(fuzz_motion_csv SOURCES fuzz_motion_csv.cpp CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
