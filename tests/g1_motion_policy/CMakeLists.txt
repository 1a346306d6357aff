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
  # Issue 17: repeated options are refused; an --out that cannot be created fails BEFORE training
  # (no "training:" line); clips.csv paths must stay inside the data folder.
  add_test(NAME g1_motion_policy_repeated_option
           COMMAND ${_run} "-DARGS=--steps|1|--steps|2" -DEXPECT_RC=2
                   "-DEXPECT_1=option --steps given twice" ${_script})
  add_test(NAME g1_motion_policy_repeated_flag
           COMMAND ${_run} "-DARGS=--quick|--quick" -DEXPECT_RC=2 "-DEXPECT_1=option --quick given twice" ${_script})
  add_test(NAME g1_motion_policy_out_not_creatable
           COMMAND ${_run} "-DARGS=--quick|--out|/dev/null/wbwam_out" -DEXPECT_RC=1
                   "-DEXPECT_1=--out '/dev/null/wbwam_out': cannot create the folder" "-DEXPECT_NOT=training:" ${_script})
  add_test(NAME g1_motion_policy_clip_path_escape
           COMMAND ${_run} "-DARGS=--quick|--data|${CMAKE_CURRENT_SOURCE_DIR}/data_escape" -DEXPECT_RC=1
                   "-DEXPECT_1=clips.csv: line 2, column 'file': expected a relative path inside the data folder"
                   "-DEXPECT_NOT=training:" ${_script})
  add_test(NAME g1_motion_policy_data_is_a_directory
           COMMAND ${_run} "-DARGS=--quick|--data|${CMAKE_CURRENT_SOURCE_DIR}/data_clips_is_dir" -DEXPECT_RC=1
                   "-DEXPECT_1=motion index '.*/clips.csv': expected a regular file, got a directory" ${_script})
  set_tests_properties(g1_motion_policy_repeated_option g1_motion_policy_repeated_flag
                       g1_motion_policy_out_not_creatable g1_motion_policy_clip_path_escape
                       g1_motion_policy_data_is_a_directory PROPERTIES LABELS example TIMEOUT 60)
  set_tests_properties(g1_motion_policy_bad_number g1_motion_policy_out_of_range g1_motion_policy_unknown_option
                       g1_motion_policy_missing_value g1_motion_policy_bad_data_dir PROPERTIES LABELS example)
endif()
