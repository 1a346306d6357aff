# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::json)
  wbwam_sources_use_data(episode_store_test.cpp)
  wbwam_add_test(data_episode_store_test SOURCES episode_store_test.cpp LIBS wbwam::json)
endif()
wbwam_add_test(data_windows_test SOURCES windows_test.cpp LIBS wbwam_test_alloc_counter)
if(TARGET wbwam::json)
  wbwam_add_test(data_mixture_sampler_test SOURCES mixture_sampler_test.cpp LIBS wbwam::json wbwam_test_alloc_counter)
endif()
