# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_test(test_model_mot SOURCES mot_test.cpp)
wbwam_add_test(test_model_training SOURCES training_test.cpp)
wbwam_add_test(test_model_no_alloc SOURCES no_alloc_test.cpp)
if(TARGET wbwam::json)
  wbwam_add_test(test_model_transfer SOURCES transfer_test.cpp LIBS wbwam::json)
endif()
wbwam_add_test(test_model_training_step_fk SOURCES training_step_fk_test.cpp)
