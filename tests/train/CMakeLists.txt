# SPDX-License-Identifier: BSD-3-Clause
# The trainer's configuration and logging (include/wbwam/train/, docs/trainer.md).
if(TARGET wbwam::yaml)
  wbwam_add_test(train_config_test SOURCES config_test.cpp LIBS wbwam::yaml)
  target_compile_definitions(train_config_test PRIVATE WBWAM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()
wbwam_add_test(train_log_test SOURCES log_test.cpp)
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  wbwam_add_test(train_trainer_test SOURCES trainer_test.cpp LIBS wbwam::yaml wbwam::json)
  wbwam_add_test(train_policy_test SOURCES policy_test.cpp LIBS wbwam::yaml wbwam::json wbwam_test_alloc_counter)
endif()
# The command (examples/wbwam_train): a few steps on the shipped clips, a resume to the end, --help.
if(TARGET wbwam_train)
  set(_out ${CMAKE_CURRENT_BINARY_DIR}/wbwam_train_smoke)
  add_test(NAME wbwam_train_smoke
           COMMAND $<TARGET_FILE:wbwam_train> --config ${PROJECT_SOURCE_DIR}/configs/stage3_posttrain.yaml --out ${_out}
                   --set steps=4 --set batch_size=2 --set checkpoint_interval=2 --action-dim 16 --steps 2)
  set_tests_properties(wbwam_train_smoke PROPERTIES FIXTURES_SETUP wbwam_train_run LABELS example
                       PASS_REGULAR_EXPRESSION "done at step 2")
  add_test(NAME wbwam_train_smoke_resume
           COMMAND $<TARGET_FILE:wbwam_train> --resume ${_out}/checkpoint_00000002.safetensors --out ${_out})
  set_tests_properties(wbwam_train_smoke_resume PROPERTIES FIXTURES_REQUIRED wbwam_train_run LABELS example
                       PASS_REGULAR_EXPRESSION "done at step 4; checkpoints, train.csv, loss.svg")
  add_test(NAME wbwam_train_help COMMAND $<TARGET_FILE:wbwam_train> --help)
  set_tests_properties(wbwam_train_help PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--resume.*--set.*--action-dim INT[^=]*=64.*optimizer.lr")
endif()
