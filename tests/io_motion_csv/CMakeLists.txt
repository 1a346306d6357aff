# SPDX-License-Identifier: BSD-3-Clause
wbwam_sources_use_data(motion_csv_test.cpp)
wbwam_add_test(io_motion_csv_test SOURCES motion_csv_test.cpp)
