# SPDX-License-Identifier: BSD-3-Clause
# The end-to-end example: a --quick run must exit 0 and print the evaluation table; bad options must
# fail with exit code 2 and say what was wrong.
if(TARGET g1_motion_policy)
  set(_run ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:g1_motion_policy>)
  set(_script -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_check.cmake)
  add_test(NAME g1_motion_policy_quick
           COMMAND ${_run} -DARGS=--quick -DEXPECT_RC=0
                   "-DEXPECT_1=\\| held out: MoT \\(this run\\) +\\| +[0-9.]+ \\| +[0-9.]+ \\| +[0-9.]+ \\|"
                   "-DEXPECT_2=\\| held out: hold chunk-start pose +\\| +[0-9.]+ \\| +[0-9.]+ \\| +[0-9.]+ \\|"
                   "-DEXPECT_3=max \\|padded/invalid dim\\| = 0[^.0-9]"
                   "-DEXPECT_4=loss_action +loss_fk" ${_script})
  set_tests_properties(g1_motion_policy_quick PROPERTIES LABELS example TIMEOUT 600)
  add_test(NAME g1_motion_policy_bad_number
           COMMAND ${_run} "-DARGS=--steps|12x" -DEXPECT_RC=2
                   "-DEXPECT_1=option --steps: expected an integer, got '12x' \\(see --help\\)" ${_script})
  add_test(NAME g1_motion_policy_out_of_range
           COMMAND ${_run} "-DARGS=--eval-fraction|0.95" -DEXPECT_RC=2
                   "-DEXPECT_1=option --eval-fraction: expected a number in \\(0" ${_script})
  add_test(NAME g1_motion_policy_unknown_option
           COMMAND ${_run} -DARGS=--stpes=5 -DEXPECT_RC=2 "-DEXPECT_1=unknown option '--stpes'" ${_script})
  add_test(NAME g1_motion_policy_missing_value
           COMMAND ${_run} -DARGS=--batch -DEXPECT_RC=2 "-DEXPECT_1=option --batch: expected a value" ${_script})
  add_test(NAME g1_motion_policy_bad_data_dir
           COMMAND ${_run} "-DARGS=--data|/nonexistent" -DEXPECT_RC=1
                   "-DEXPECT_1=cannot open '/nonexistent/clips.csv'" ${_script})
  set_tests_properties(g1_motion_policy_bad_number g1_motion_policy_out_of_range g1_motion_policy_unknown_option
                       g1_motion_policy_missing_value g1_motion_policy_bad_data_dir PROPERTIES LABELS example)
endif()
