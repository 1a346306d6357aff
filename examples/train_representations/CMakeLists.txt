# SPDX-License-Identifier: BSD-3-Clause
# wbwam_train_representations: absolute vs relative actions vs proprio in the action tokens on the
# shipped G1 clips (docs/trainer.md "Action representations and proprio: measured").
if(WBWAM_EXAMPLES_UNDER_TEST_ONLY)  # no ctest runs it (a measurement program)
  return()
endif()
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  add_executable(wbwam_train_representations main.cpp)
  target_link_libraries(wbwam_train_representations PRIVATE wbwam::wbwam wbwam::yaml wbwam::json)
  wbwam_target_defaults(wbwam_train_representations)
  wbwam_sources_use_data(main.cpp)
endif()
