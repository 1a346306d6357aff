# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::json)
  wbwam_add_fuzzer(fuzz_stats_json SOURCES stats_json_fuzz.cpp LIBS wbwam::json
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
endif()
