# SPDX-License-Identifier: BSD-3-Clause
# The deployment loop (docs/deploy.md): the motion bridge, hand safety, the tracker, the 500 Hz
# command writer with its LowCmd payload, the SPSC hand-off and the chunk scheduler.
wbwam_add_test(test_deploy_bridge SOURCES motion_bridge_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_hands SOURCES hand_safety_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_tracker SOURCES tracking_controller_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_writer SOURCES command_writer_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_realtime SOURCES realtime_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_scheduler SOURCES chunk_scheduler_test.cpp LIBS wbwam_test_alloc_counter)

# `wbwam bridge` end to end (runs the built tool).
if(TARGET wbwam_cli AND TARGET wbwam::json)
  wbwam_add_test(test_deploy_bridge_cli SOURCES bridge_cli_test.cpp LIBS wbwam::json)
  add_dependencies(test_deploy_bridge_cli wbwam_cli)
  target_compile_definitions(test_deploy_bridge_cli PRIVATE WBWAM_CLI_PATH="$<TARGET_FILE:wbwam_cli>")
endif()

# The closed loop on a simulated G1 (Debian's libmujoco-dev 2.2.2), when MuJoCo is installed.
find_path(WBWAM_MUJOCO_INCLUDE mujoco/mujoco.h)
find_library(WBWAM_MUJOCO_LIBRARY mujoco)
if(WBWAM_MUJOCO_INCLUDE AND WBWAM_MUJOCO_LIBRARY)
  wbwam_sources_use_data(mujoco_closed_loop_test.cpp)
  wbwam_add_test(test_deploy_mujoco SOURCES mujoco_closed_loop_test.cpp LIBS ${WBWAM_MUJOCO_LIBRARY})
  target_include_directories(test_deploy_mujoco SYSTEM PRIVATE ${WBWAM_MUJOCO_INCLUDE})
else()
  message(STATUS "wbwam: MuJoCo not found; the simulated-G1 closed-loop test is not built")
endif()

# The reference application on the simulated G1, 2 s (examples/g1_deploy_sim): must end with
# `report: PATH` and exits 0 only without a MuJoCo warning.
if(TARGET g1_deploy_sim)
  add_test(NAME g1_deploy_sim_example
           COMMAND g1_deploy_sim --seconds 2 --out ${CMAKE_CURRENT_BINARY_DIR}/g1_deploy_sim_report.json)
  set_tests_properties(g1_deploy_sim_example PROPERTIES LABELS example)
endif()
wbwam_add_test(test_deploy_inpainting SOURCES chunk_inpainting_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_guidance SOURCES chunk_guidance_test.cpp LIBS wbwam_test_alloc_counter)
# The MoT as a differentiable field for the guidance (a model TU: 1-3 min to compile).
wbwam_add_test(test_deploy_mot_field SOURCES mot_action_field_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_deploy_predictor_source SOURCES predictor_source_test.cpp LIBS wbwam_test_alloc_counter)
# Two tasks one after the other (--task twice, 2 s each): the report has per-task success entries.
if(TARGET g1_deploy_sim)
  add_test(NAME g1_deploy_sim_tasks
           COMMAND g1_deploy_sim --seconds 2 --task "wave the right hand" --task "squat"
                   --out ${CMAKE_CURRENT_BINARY_DIR}/g1_deploy_sim_tasks.json)
  set_tests_properties(g1_deploy_sim_tasks PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "task success [0-9]+/[1-9][0-9]*.*MuJoCo warnings 0\nreport: ")
  add_test(NAME g1_deploy_sim_bad_spin COMMAND g1_deploy_sim --seconds 1 --spin-us abc)
  set_tests_properties(g1_deploy_sim_bad_spin PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--spin-us: Value abc not in range")
  add_test(NAME g1_deploy_sim_bad_checkpoint
           COMMAND g1_deploy_sim --seconds 1 --checkpoint ${CMAKE_CURRENT_BINARY_DIR}/no_such_checkpoint.safetensors)
  set_tests_properties(g1_deploy_sim_bad_checkpoint PROPERTIES LABELS example WILL_FAIL TRUE)
endif()
# The application on a checkpoint the trainer wrote (the wbwam_train_smoke fixture of tests/train).
if(TARGET g1_deploy_sim AND TARGET wbwam_train)
  add_test(NAME g1_deploy_sim_checkpoint
           COMMAND g1_deploy_sim --seconds 2 --task "walk forward"
                   --checkpoint ${PROJECT_BINARY_DIR}/tests/train/wbwam_train_smoke/checkpoint_00000002.safetensors
                   --out ${CMAKE_CURRENT_BINARY_DIR}/g1_deploy_sim_checkpoint.json)
  set_tests_properties(g1_deploy_sim_checkpoint PROPERTIES LABELS example FIXTURES_REQUIRED wbwam_train_run
                       PASS_REGULAR_EXPRESSION "task success [0-9]+/[0-9]+.*MuJoCo warnings 0\nreport: ")
  add_test(NAME g1_deploy_sim_checkpoint_guided
           COMMAND g1_deploy_sim --seconds 2 --guidance
                   --checkpoint ${PROJECT_BINARY_DIR}/tests/train/wbwam_train_smoke/checkpoint_00000002.safetensors
                   --out ${CMAKE_CURRENT_BINARY_DIR}/g1_deploy_sim_checkpoint_guided.json)
  set_tests_properties(g1_deploy_sim_checkpoint_guided PROPERTIES LABELS example FIXTURES_REQUIRED wbwam_train_run
                       PASS_REGULAR_EXPRESSION "task success [0-9]+/[0-9]+.*MuJoCo warnings 0\nreport: ")
  add_test(NAME g1_deploy_sim_guidance_needs_checkpoint COMMAND g1_deploy_sim --seconds 1 --guidance)
  set_tests_properties(g1_deploy_sim_guidance_needs_checkpoint PROPERTIES LABELS example WILL_FAIL TRUE)
  # --samples K: every chunk the mean of K draws (train::policy_options::samples), recorded in the report.
  add_test(NAME g1_deploy_sim_checkpoint_samples
           COMMAND g1_deploy_sim --seconds 2 --samples 4
                   --checkpoint ${PROJECT_BINARY_DIR}/tests/train/wbwam_train_smoke/checkpoint_00000002.safetensors
                   --out ${CMAKE_CURRENT_BINARY_DIR}/g1_deploy_sim_checkpoint_samples.json)
  set_tests_properties(g1_deploy_sim_checkpoint_samples PROPERTIES LABELS example FIXTURES_REQUIRED wbwam_train_run
                       PASS_REGULAR_EXPRESSION "task success [0-9]+/[0-9]+.*MuJoCo warnings 0\nreport: ")
  add_test(NAME g1_deploy_sim_samples_needs_checkpoint COMMAND g1_deploy_sim --seconds 1 --samples 2)
  set_tests_properties(g1_deploy_sim_samples_needs_checkpoint PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--samples needs --checkpoint and no --guidance")
  add_test(NAME g1_deploy_sim_bad_samples COMMAND g1_deploy_sim --seconds 1 --samples 0)
  set_tests_properties(g1_deploy_sim_bad_samples PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--samples: Value 0 not in range")
endif()
wbwam_add_test(test_deploy_precise_clock SOURCES precise_clock_test.cpp)
# The whole loop (deploy/closed_loop.hpp) on plants with a known answer; runs about 11 s of real time.
wbwam_add_test(test_deploy_closed_loop SOURCES closed_loop_test.cpp LIBS wbwam_test_alloc_counter)
