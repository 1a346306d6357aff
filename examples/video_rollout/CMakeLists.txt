# SPDX-License-Identifier: BSD-3-Clause
add_executable(video_rollout main.cpp)
target_link_libraries(video_rollout PRIVATE wbwam::wbwam)
wbwam_target_defaults(video_rollout)
