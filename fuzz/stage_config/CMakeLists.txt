# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::yaml)
  wbwam_add_fuzzer(fuzz_stage_config SOURCES fuzz_stage_config.cpp LIBS wbwam::yaml
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
endif()
