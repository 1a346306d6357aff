# SPDX-License-Identifier: BSD-3-Clause
wbwam_sources_use_data(motion_stats_test.cpp)
wbwam_add_test(test_normalize SOURCES normalizer_test.cpp stats_test.cpp motion_stats_test.cpp)
if(TARGET wbwam::json)
  wbwam_add_test(test_stats_json SOURCES stats_json_test.cpp LIBS wbwam::json)
endif()
