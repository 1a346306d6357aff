# SPDX-License-Identifier: BSD-3-Clause
# vision_reach: train on the rendered reach tasks (optional Stage I mixture, then the reach post-training stage) and
# evaluate first_frame / no_video / idm beside blind baselines.
if(WBWAM_EXAMPLES_UNDER_TEST_ONLY)  # its ctests only check the argument parsing
  return()
endif()
find_package(CLI11 CONFIG QUIET)
if(CLI11_FOUND AND TARGET wbwam::yaml AND TARGET wbwam::json)
  add_executable(vision_reach main.cpp)
  target_link_libraries(vision_reach PRIVATE wbwam::wbwam wbwam::yaml wbwam::json CLI11::CLI11)
  wbwam_target_defaults(vision_reach)
  wbwam_sources_use_data(main.cpp)
endif()
