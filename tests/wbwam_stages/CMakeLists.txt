# SPDX-License-Identifier: BSD-3-Clause
# The main job (examples/wbwam_stages): a --quick run must exit 0, print "evaluation: PATH" as its
# last line, and PATH must be a JSON file (parsed here by CMake's own JSON reader, independently of
# the library's) with the documented keys (docs/eval.md "evaluation.json"); --help lists the options.
if(TARGET wbwam_stages)
  add_test(NAME wbwam_stages_quick
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:wbwam_stages> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/quick_out
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_quick.cmake)
  set_tests_properties(wbwam_stages_quick PROPERTIES LABELS example TIMEOUT 600)
  add_test(NAME wbwam_stages_help COMMAND $<TARGET_FILE:wbwam_stages> --help)
  set_tests_properties(wbwam_stages_help PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--quick.*--stage3-steps.*--set3.*--eval-stride")
  add_test(NAME wbwam_stages_bad_data COMMAND $<TARGET_FILE:wbwam_stages> --quick --data /nonexistent)
  set_tests_properties(wbwam_stages_bad_data PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "wbwam_stages: .*/nonexistent/clips.csv")
endif()
