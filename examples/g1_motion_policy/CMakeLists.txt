# SPDX-License-Identifier: BSD-3-Clause
# The end-to-end example (the main job): train a tiny MoT on the shipped G1 motion clips and deploy it.
add_executable(g1_motion_policy main.cpp)
target_link_libraries(g1_motion_policy PRIVATE wbwam::wbwam)
if(TARGET wbwam::json)
  target_link_libraries(g1_motion_policy PRIVATE wbwam::json)  # --out: safetensors checkpoint + stats JSON
endif()
wbwam_target_defaults(g1_motion_policy)
wbwam_sources_use_data(main.cpp)
