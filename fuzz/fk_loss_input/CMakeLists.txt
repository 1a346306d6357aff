# SPDX-License-Identifier: BSD-3-Clause
# The input parser of `wbwam fk-loss` lives with the tool (tools/wbwam/fk_loss_input.hpp).
if(TARGET wbwam::json)
  wbwam_add_fuzzer(fuzz_fk_loss_input SOURCES fuzz_fk_loss_input.cpp LIBS wbwam::json
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
  target_include_directories(fuzz_fk_loss_input PRIVATE ${PROJECT_SOURCE_DIR}/tools/wbwam)
  # -O0 (after the fuzzers' -O1): instrumented at -O1, the fully unrolled G1 FK-loss kernel took about
  # 40 minutes to compile on 2 cores; at -O0 it compiles like the sanitizer stage's kinematics tests.
  target_compile_options(fuzz_fk_loss_input PRIVATE -O0)
endif()
