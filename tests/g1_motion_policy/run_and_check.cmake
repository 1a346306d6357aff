# SPDX-License-Identifier: BSD-3-Clause
# Runs EXE with ARGS ('|'-separated) and checks its exit code (EXPECT_RC) and that stdout + stderr
# match every regex of EXPECT ('|'-separated is not possible in a regex, so use EXPECT_1, EXPECT_2, ...)
# and not EXPECT_NOT.
string(REPLACE "|" ";" args "${ARGS}")
execute_process(COMMAND ${EXE} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
if(NOT rc STREQUAL "${EXPECT_RC}")
  message(FATAL_ERROR "${EXE} ${args}: expected exit code ${EXPECT_RC}, got ${rc}\n${all}")
endif()
foreach(i RANGE 1 9)
  if(DEFINED EXPECT_${i} AND NOT all MATCHES "${EXPECT_${i}}")
    message(FATAL_ERROR "${EXE} ${args}: expected the output to match '${EXPECT_${i}}'\n${all}")
  endif()
endforeach()
if(DEFINED EXPECT_NOT AND all MATCHES "${EXPECT_NOT}")
  message(FATAL_ERROR "${EXE} ${args}: expected the output NOT to match '${EXPECT_NOT}'\n${all}")
endif()
message(STATUS "${all}")
