# SPDX-License-Identifier: BSD-3-Clause
if(WBWAM_EXAMPLES_UNDER_TEST_ONLY)  # no ctest runs it
  return()
endif()
add_executable(video_rollout main.cpp)
target_link_libraries(video_rollout PRIVATE wbwam::wbwam)
wbwam_target_defaults(video_rollout)
