# SPDX-License-Identifier: BSD-3-Clause
# The trainer's configuration and logging (include/wbwam/train/, docs/trainer.md).
if(TARGET wbwam::yaml)
  wbwam_add_test(train_config_test SOURCES config_test.cpp LIBS wbwam::yaml)
  target_compile_definitions(train_config_test PRIVATE WBWAM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()
wbwam_add_test(train_log_test SOURCES log_test.cpp)
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  wbwam_add_test(train_trainer_test SOURCES trainer_test.cpp LIBS wbwam::yaml wbwam::json)
endif()
