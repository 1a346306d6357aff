wbwam_add_test(test_layout SOURCES layout_test.cpp joint_order_test.cpp)
# The layout as the model's and the checkpoints' policy (compiles the MoT: its own TU).
if(TARGET wbwam::json)
  wbwam_add_test(test_layout_checkpoint SOURCES checkpoint_layout_test.cpp LIBS wbwam::json)
endif()
