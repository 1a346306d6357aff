# SPDX-License-Identifier: BSD-3-Clause
# Damped least-squares IK, minimum jerk and the reach-task generator (docs/vision.md).
wbwam_add_test(test_vision SOURCES ik_test.cpp reach_task_test.cpp)
