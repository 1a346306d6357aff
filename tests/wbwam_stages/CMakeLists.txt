# SPDX-License-Identifier: BSD-3-Clause
# The main job (examples/wbwam_stages): a --quick run must exit 0, print "evaluation: PATH" as its
# last line, and PATH must be a JSON file (parsed here by CMake's own JSON reader, independently of
# the library's) with the documented keys (docs/eval.md "evaluation.json"); --help lists the options.
if(TARGET wbwam_stages)
  add_test(NAME wbwam_stages_quick
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:wbwam_stages> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/quick_out
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_quick.cmake)
  set_tests_properties(wbwam_stages_quick PROPERTIES LABELS example TIMEOUT 600 FIXTURES_SETUP wbwam_stages_quick_run)
  # Stage III alone from the quick run's Stage II checkpoint, and the evaluation of its Stage III
  # checkpoint on the training and the validation demonstrations (--evaluate --eval-set), without training.
  set(_quick ${CMAKE_CURRENT_BINARY_DIR}/quick_out)
  add_test(NAME wbwam_stages_stage3_from_checkpoint
           COMMAND $<TARGET_FILE:wbwam_stages> --quick --first-stage 3 --init ${_quick}/stage2/checkpoint_00000006.safetensors
                   --threads 1 --out ${CMAKE_CURRENT_BINARY_DIR}/stage3_out)
  set_tests_properties(wbwam_stages_stage3_from_checkpoint PROPERTIES LABELS example FIXTURES_REQUIRED wbwam_stages_quick_run
                       PASS_REGULAR_EXPRESSION "time: Stage III [^\n]*\\(6 steps\\).*evaluation: ")
  add_test(NAME wbwam_stages_evaluate_fit_check
           COMMAND $<TARGET_FILE:wbwam_stages> --quick --evaluate ${_quick}/stage3/checkpoint_00000006.safetensors --eval-set training
                   --out ${CMAKE_CURRENT_BINARY_DIR}/fit_out)
  set_tests_properties(wbwam_stages_evaluate_fit_check PROPERTIES LABELS example FIXTURES_REQUIRED wbwam_stages_quick_run
                       PASS_REGULAR_EXPRESSION "the training robot demonstrations \\(a fit check.*evaluation: ")
  add_test(NAME wbwam_stages_evaluate_validation
           COMMAND $<TARGET_FILE:wbwam_stages> --quick --evaluate ${_quick}/stage3/checkpoint_00000006.safetensors --eval-set validation
                   --out ${CMAKE_CURRENT_BINARY_DIR}/validation_out)
  set_tests_properties(wbwam_stages_evaluate_validation PROPERTIES LABELS example FIXTURES_REQUIRED wbwam_stages_quick_run
                       PASS_REGULAR_EXPRESSION "validation robot demonstrations of the task suite \\(seeds 3000000\\+.*evaluation: ")
  add_test(NAME wbwam_stages_bad_init
           COMMAND $<TARGET_FILE:wbwam_stages> --quick --first-stage 3 --init ${CMAKE_CURRENT_BINARY_DIR}/no_such.safetensors
                   --out ${CMAKE_CURRENT_BINARY_DIR}/bad_init_out)
  set_tests_properties(wbwam_stages_bad_init PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "wbwam_stages: .*no_such.safetensors")
  add_test(NAME wbwam_stages_help COMMAND $<TARGET_FILE:wbwam_stages> --help)
  set_tests_properties(wbwam_stages_help PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--quick.*--stage3-steps.*--set3.*--eval-stride")
  add_test(NAME wbwam_stages_bad_data COMMAND $<TARGET_FILE:wbwam_stages> --quick --data /nonexistent)
  set_tests_properties(wbwam_stages_bad_data PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "wbwam_stages: .*/nonexistent/clips.csv")
endif()
