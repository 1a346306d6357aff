# SPDX-License-Identifier: BSD-3-Clause
# Damped least-squares IK, minimum jerk and the reach-task generator (docs/vision.md).
wbwam_add_test(test_vision SOURCES ik_test.cpp reach_task_test.cpp)

# examples/vision_reach refuses a malformed argument, naming the option (no silent 0).
if(TARGET vision_reach)
  add_test(NAME vision_reach_bad_value COMMAND $<TARGET_FILE:vision_reach> ${CMAKE_CURRENT_BINARY_DIR}/vr_bad --post abc)
  set_tests_properties(vision_reach_bad_value PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--post: Value abc could not be converted|--post.*abc")
  add_test(NAME vision_reach_bad_video COMMAND $<TARGET_FILE:vision_reach> ${CMAKE_CURRENT_BINARY_DIR}/vr_bad --video yes)
  set_tests_properties(vision_reach_bad_video PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--video.*yes")
endif()
