# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::json)
  wbwam_sources_use_data(episode_store_test.cpp)
  wbwam_add_test(data_episode_store_test SOURCES episode_store_test.cpp LIBS wbwam::json)
endif()
