# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::json)
  wbwam_add_fuzzer(fuzz_episode_store SOURCES fuzz_episode_store.cpp LIBS wbwam::json
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
endif()
